"""Stage train@<variant>-<seed>: train one policy variant with one seed.

Reads params `train`, `variants.<variant>`, `model`, `scene_bounds`, `tasks`,
`keyposes.image_size`, `progress_encoder.latent_dim`, `profile`; the keypose
samples, language embeddings and frozen encoders.  Writes runs/train/<variant>-<seed>/
(model.safetensors, fingerprint.txt, metrics.json, config.json, dvclive curves) and
runs/timing/<variant>-<seed>.json (seconds per 1k steps).  Resumable: a killed run
picks up from runs/checkpoints/<variant>-<seed>/.  At `train.world_size` N > 1 it reruns
itself through `torchrun --standalone --nproc_per_node N` (data-parallel, DDP) and waits.
Runs on params `device` (cpu, cuda, or auto).
"""

import os
import subprocess
import sys

from hypertasr import stage


def main() -> None:
    args, params, name = stage.load_run(__doc__)
    world_size = params.train_config(args.variant).world_size
    if "LOCAL_RANK" in os.environ:  # one rank of the torchrun group started below
        _train(params, args, name)
        return
    with stage.timed(f"train@{name}"):
        if world_size == 1:
            _train(params, args, name)
            return
        # Imported once params are checked: bad input exits 2 before torch or the simulator loads.
        from hypertasr.train.distributed import torchrun_command

        rc = subprocess.run(torchrun_command(world_size, [os.path.abspath(__file__), *sys.argv[1:]])).returncode
        if rc:
            raise SystemExit(f"train@{name}: torchrun exited with status {rc}")


def _train(params, args, name: str) -> None:
    from hypertasr.pipeline.train import run_train

    run_train(params, args.variant, args.seed, f"runs/train/{name}", f"runs/timing/{name}.json")


if __name__ == "__main__":
    stage.run(main)
