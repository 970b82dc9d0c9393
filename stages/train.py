"""Stage train@<variant>-<seed>: train one policy variant with one seed.

Reads params `train`, `variants.<variant>`, `model`, `scene_bounds`, `tasks`,
`keyposes.image_size`, `progress_encoder.latent_dim`, `profile`; the keypose
samples, language embeddings and frozen encoders.  Writes runs/train/<variant>-<seed>/
(model.safetensors, fingerprint.txt, metrics.json, config.json, dvclive curves) and
runs/timing/<variant>-<seed>.json (seconds per 1k steps).  Resumable: a killed run
picks up from runs/checkpoints/<variant>-<seed>/.
"""

from hypertasr import stage


def main() -> None:
    p = stage.parser(__doc__)
    p.add_argument("--variant", required=True, help="variant name (see hypertasr.models.variants)")
    p.add_argument("--seed", type=int, required=True, help="training seed (one of train_runs.seeds)")
    args = p.parse_args()
    params = stage.load(args, variant=args.variant, seed=args.seed)
    # Imported once params are checked: bad input exits 2 before torch or the simulator loads.
    from hypertasr.pipeline.train import run_train

    name = f"{args.variant}-{args.seed}"
    run_train(params, args.variant, args.seed, f"runs/train/{name}", f"runs/timing/{name}.json")


if __name__ == "__main__":
    stage.run(main)
