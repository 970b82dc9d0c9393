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
    args, params, name = stage.load_run(__doc__)
    with stage.timed(f"train@{name}"):
        # Imported once params are checked: bad input exits 2 before torch or the simulator loads.
        from hypertasr.pipeline.train import run_train

        run_train(params, args.variant, args.seed, f"runs/train/{name}", f"runs/timing/{name}.json")


if __name__ == "__main__":
    stage.run(main)
