"""Stage eval@<variant>-<seed>: closed-loop evaluation of one trained policy.

Every eval seed (`eval.seeds`) x every task (`tasks`) x `eval.episodes_per_task`
episodes, each up to `eval.max_keyposes` keyposes, on `eval.workers` workers of
`eval.backend` (local processes, or Ray actors at RAY_ADDRESS; results depend on neither).  Episode seeds come from
(eval seed, task, episode) and stay below 1e6, disjoint from the demo seeds.
Reads params `eval` (`eval.workers` and `eval.backend` change no result, so the stage does not
track them), `device`, `tasks`, `profile`, `model`, `scene_bounds`,
`keyposes.image_size`, `progress_encoder.latent_dim`, `demos.seed_start`; the trained run
runs/train/<variant>-<seed>, the language table and the frozen encoders.  Writes
runs/eval/<variant>-<seed>/ (episodes.csv, metrics.json, config.json, rollouts/) and
runs/timing/eval/<variant>-<seed>.csv (wall and phase times per episode).  A missing
checkpoint, an unknown task or bad eval seeds exit 2 before any episode runs.
"""

from hypertasr import stage


def main() -> None:
    args, params, name = stage.load_run(__doc__)
    with stage.timed(f"eval@{name}"):
        # Imported once params are checked: bad input exits 2 before torch or the simulator loads.
        from hypertasr.pipeline.eval import run_eval

        run_eval(params, args.variant, args.seed, f"runs/train/{name}", f"runs/eval/{name}",
                 f"runs/timing/eval/{name}.csv")


if __name__ == "__main__":
    stage.run(main)
