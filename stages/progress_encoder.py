"""Stage progress_encoder: pretrain, then freeze, the VAE whose latent is psi_t.

Stands in for the paper's frozen Stable Diffusion VAE encoder.  Reads params
`progress_encoder`, `seed`, `tasks`, `profile` and every task's keyframe RGB
under data/keyposes/; writes data/encoders/progress_encoder/.
"""

from hypertasr import stage


def main() -> None:
    p = stage.parser(__doc__)
    p.add_argument("--keyposes", default="data/keyposes", help="keyposes root folder")
    p.add_argument("--out", default="data/encoders/progress_encoder", help="output folder")
    args = p.parse_args()
    params = stage.load(args)
    with stage.timed("progress_encoder"):
        # Imported once params are checked: bad input exits 2 before torch or the simulator loads.
        from hypertasr.pipeline.progress_encoder import run_progress_encoder

        run_progress_encoder(params, args.keyposes, args.out)


if __name__ == "__main__":
    stage.run(main)
