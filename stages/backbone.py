"""Stage backbone: pretrain (self-supervised), then freeze, the 2D feature backbone.

Stands in for 3D Diffuser Actor's frozen CLIP ResNet-50.  Reads params
`backbone`, `seed`, `tasks`, `profile` and every task's keyframe RGB under
data/keyposes/; writes data/encoders/backbone/.
"""

from hypertasr import stage


def main() -> None:
    p = stage.parser(__doc__)
    p.add_argument("--keyposes", default="data/keyposes", help="keyposes root folder")
    p.add_argument("--out", default="data/encoders/backbone", help="output folder")
    args = p.parse_args()
    params = stage.load(args)
    with stage.timed("backbone"):
        # Imported once params are checked: bad input exits 2 before torch or the simulator loads.
        from hypertasr.pipeline.backbone import run_backbone

        run_backbone(params, args.keyposes, args.out)


if __name__ == "__main__":
    stage.run(main)
