"""Stage saliency@<variant>: attention maps (gradient of the representation w.r.t. the image).

Reads runs/train/<variant>-<report.saliency_seed>/, the frozen encoders, the keypose samples and
language embeddings; params `report`, plus what rebuilds the policy (`model`, `scene_bounds`,
`tasks`, `keyposes.image_size`, `progress_encoder.latent_dim`).  Writes
runs/saliency/<variant>/<task>.npz for each task in `report.saliency_tasks`, and config.json.
"""

from hypertasr import stage
from hypertasr.config import ParamsError


def main() -> None:
    p = stage.parser(__doc__)
    p.add_argument("--variant", required=True, help="variant name (one of report.saliency_variants)")
    args = p.parse_args()
    params = stage.load(args)
    if args.variant not in params.report.saliency_variants:
        raise ParamsError(f"params key 'report.saliency_variants': variant '{args.variant}' is not listed")
    with stage.timed(f"saliency@{args.variant}"):
        # Imported once params are checked: bad input exits 2 before torch or the simulator loads.
        from hypertasr.pipeline.saliency import run_saliency

        run_saliency(params, args.variant, f"runs/saliency/{args.variant}")


if __name__ == "__main__":
    stage.run(main)
