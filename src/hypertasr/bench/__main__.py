"""`python -m hypertasr.bench [data|stages|solvers|models|eval|env|render|all]`.

It runs under the stage commands' pins (dvc.yaml `vars: pins`: thread counts, ISA caps,
llvmpipe's vector width), as the stages do: started without them, it restarts itself with them."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path


def _under_stage_pins() -> None:
    """Re-exec this benchmark with the stage pins unless they are already set."""
    from hypertasr.io.platform import PROJECT_ROOT, read_stage_pins

    pins = read_stage_pins(Path(PROJECT_ROOT) / "dvc.yaml")
    if any(os.environ.get(k) != v for k, v in pins.items()):
        print(f"[bench] restarting under the stage pins: {' '.join(f'{k}={v!r}' for k, v in pins.items())}",
              flush=True)
        os.execve(sys.executable, [sys.executable, "-m", "hypertasr.bench", *sys.argv[1:]], {**os.environ, **pins})


def main() -> None:
    p = argparse.ArgumentParser(prog="hypertasr.bench", description=__doc__)
    p.add_argument("what", nargs="?", default="data", choices=["data", "stages", "solvers", "models", "eval", "env", "render", "all"],
                   help="data: throughput and recording overhead; stages: timed dvc repro of the data "
                        "stages (toy and default) and the no-op repro; solvers: solver success over "
                        "50 seeds per task; models: seconds per 1k training steps, parameters and peak "
                        "memory of every trained variant at params.yaml's settings; eval: episodes/s of persistent "
                        "pools of 1 and 2 local workers and 2 Ray workers (a local 2-node cluster; under the "
                        "stage pins only) with a trained run (--run), the split of episode time, the default "
                        "evaluation budget, and oracle planning+simulation vs the bare solver; env: the eval env's "
                        "shortcuts against ManiSkill's own paths, side by side on the same episodes (oracle, or "
                        "--run with --env-policy); render: a rendering process's start with the stored BRDF table "
                        "and with the one svulkan2 generates, in fresh processes")
    p.add_argument("--repeats", type=int, default=None,
                   help="repeats for medians (default 3; models: 5 timed rounds)")
    p.add_argument("--threads", type=int, default=None,
                   help="models: torch threads (default params train.num_threads)")
    p.add_argument("--warmup", type=int, default=2, help="models: untimed warm-up rounds")
    p.add_argument("--params", default="params.yaml", help="models, eval: params file to read")
    p.add_argument("--run", default="3dda_hypertasr-0", metavar="VARIANT-SEED",
                   help="eval: the trained run under runs/train/ (one of train_runs.runs)")
    p.add_argument("--episodes", type=int, default=None,
                   help="eval: episodes per task in a round (default: an eval stage's, eval seeds x "
                        "episodes_per_task)")
    p.add_argument("--env-policy", action="store_true",
                   help="env: run the trained --run's policy, not the oracle")
    p.add_argument("--demos", type=int, default=4, help="env: demos (episodes) per task")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="models: override a params key for this benchmark only (repeatable), "
                        "e.g. --set model.voxel_size=20; the params file is not changed")
    args = p.parse_args()
    _under_stage_pins()

    # Each benchmark imports its own stack (simulator, models) only when it is asked for.
    if args.what in ("data", "solvers", "stages", "all"):
        from hypertasr.bench import data

        repeats = args.repeats or 3
        if args.what in ("data", "all"):
            data.bench_throughput(repeats)
        if args.what in ("solvers", "all"):
            data.bench_solver_rates()
        if args.what in ("stages", "all"):
            data.bench_stages(repeats)
    if args.what in ("models", "all"):
        from hypertasr.bench import models

        models.bench_models(repeats=args.repeats or 5, threads=args.threads, params_path=args.params,
                            overrides=args.overrides, warmup=args.warmup)
    if args.what in ("eval", "all"):
        from hypertasr.bench import eval as eval_bench

        eval_bench.bench_eval(repeats=args.repeats or 3, params_path=args.params, run=args.run,
                              episodes=args.episodes)
        eval_bench.bench_executor_vs_solver()
    if args.what in ("env", "all"):
        from hypertasr.bench import eval as eval_bench

        eval_bench.bench_env_shortcuts(demos=args.demos, repeats=args.repeats or 3, params_path=args.params,
                                       run=args.run if args.env_policy else None)
    if args.what in ("render", "all"):
        from hypertasr.bench import render

        render.bench_first_picture(repeats=args.repeats or 3)


if __name__ == "__main__":
    main()
