"""Stage offline@<variant>-<seed>: the offline keypose metric of one trained policy.

Predicts the next keypose of every held-out validation sample (data/val/keyposes/*) and scores
it against the demo's (position and rotation error, gripper state, hit, no-op; open-loop demo
success per task).  Reads params `offline`, `tasks`, `profile`, and what rebuilds the policy
(`model`, `scene_bounds`, `keyposes.image_size`, `progress_encoder.latent_dim`); the trained run
runs/train/<variant>-<seed>, the language table and the frozen encoders.  Writes
runs/offline/<variant>-<seed>/ (samples.csv, metrics.json, config.json).  No simulator runs.
"""

from hypertasr import stage


def main() -> None:
    args, params, name = stage.load_run(__doc__)
    with stage.timed(f"offline@{name}"):
        # Imported once params are checked: bad input exits 2 before torch or the simulator loads.
        from hypertasr.pipeline.offline import run_offline

        run_offline(params, args.variant, args.seed, f"runs/train/{name}", f"runs/offline/{name}")


if __name__ == "__main__":
    stage.run(main)
