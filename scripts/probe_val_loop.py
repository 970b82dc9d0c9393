"""A closed-loop A/B on validation-range seeds: arms of trained runs, the same episodes for every
run, and the difference between arms with 95% intervals two ways.

Offline gains in this project have often not shown in closed loop, and the closed loops that
said so were 60-80 episodes per run, whose binomial SE is 5-6 points. This probe runs as many
episodes as asked on seeds no demo and no eval uses, and reports:

- per run: successes per task and the failure reasons;
- per arm: the mean success over its runs, with the t interval over runs (the run is the unit of
  replication, as in the report's claims);
- per arm against the first arm: the Welch interval over runs, and the paired interval over
  episodes. An episode is (task, seed); every run plays the same ones, so each arm's success rate
  on an episode (the mean over its runs) pairs with the first arm's. The two answer different
  questions: the Welch interval is over training seeds on this fixed set of episodes, the paired
  one over episodes for these runs (with many runs per arm it narrows to the episodes' share).

Seeds: episode ``e`` of every task is the environment seed ``val.seed_start + 1000 + e``. The
validation demos use ``[val.seed_start, val.seed_start + demos.max_attempts)``, the training demos
their own range and the evaluation seeds stay below 1e6, so the probe replays none of them.

A run is a ``train_runs.runs`` name, read from ``<--runs-root>/<run>``, or ``VARIANT:DIR`` for a
development run outside DVC. A suffix ``@N`` plays a point-cloud run with N DDIM sampling steps
instead of ``model.sampling_steps`` (the trained weights are the same; only ``predict`` changes), so
the cost and effect of the step count can be measured without retraining: ``3dda-0@10``. With
``--out``, per-episode results are written as JSON; runs already in that file are not played again
(delete it after retraining a run).

    python scripts/probe_val_loop.py --episodes 15 --arm base=3dda-0,3dda-1 \\
        --arm new=3dda:/tmp/dev/a/train,3dda:/tmp/dev/b/train --out /tmp/val_loop.json
    python scripts/probe_val_loop.py --arm steps2=3dda-0,3dda-1 --arm steps10=3dda-0@10,3dda-1@10
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hypertasr.config import load_params
from hypertasr.config.params import Params
from hypertasr.eval.policy_adapter import TrainedPolicyFactory
from hypertasr.eval.pool import run_jobs
from hypertasr.eval.runner import EpisodeSpec, Job
from hypertasr.models.variants import get_variant
from hypertasr.report.power import mean_halfwidth, t_halfwidth

SEED_OFFSET = 1000
"""Episode ``e`` plays seed ``val.seed_start + SEED_OFFSET + e``: above every validation demo seed."""


@dataclass(frozen=True)
class RunSpec:
    label: str
    variant: str
    run_dir: str
    sampling_steps: int | None = None
    """DDIM steps for ``predict`` (``@N``); None keeps ``model.sampling_steps``."""


def loop_seeds(params: Params, episodes: int) -> list[int]:
    """The environment seeds of the probe's ``episodes`` episodes per task."""
    start = params.val.seed_start + SEED_OFFSET
    if params.demos.max_attempts > SEED_OFFSET:
        raise ValueError(f"demos.max_attempts ({params.demos.max_attempts}) reaches into the probe's seeds "
                         f"(val.seed_start + {SEED_OFFSET})")
    hi = params.demos.seed_start + params.demos.max_attempts
    if params.demos.seed_start < start + episodes and start < hi:
        raise ValueError(f"the probe's seeds [{start}, {start + episodes}) overlap the training demos' "
                         f"[{params.demos.seed_start}, {hi})")
    return [start + e for e in range(episodes)]


def parse_run(params: Params, text: str, runs_root: str) -> RunSpec:
    """``<run>`` of train_runs.runs, or ``VARIANT:DIR``, either with an optional ``@N`` (DDIM steps);
    an unknown name or variant, or steps the run cannot take, is a ValueError."""
    label, steps = text, None
    if "@" in text and "/" not in text.rpartition("@")[2]:  # a folder may hold "@"; a step count no "/"
        text, _, n = text.rpartition("@")
        if not n.isdigit() or not 1 <= int(n) <= params.model.diffusion_timesteps:
            raise ValueError(f"{label!r}: @N must be DDIM steps in [1, {params.model.diffusion_timesteps}] "
                             f"(model.diffusion_timesteps)")
        steps = int(n)
    if ":" in text:
        variant, run_dir = text.split(":", 1)
    elif text in params.train_runs.runs:
        variant, run_dir = params.train_runs.runs[text].variant, f"{runs_root}/{text}"
    else:
        raise ValueError(f"unknown run {text!r}; train_runs.runs has: {', '.join(params.train_runs.runs)}, "
                         f"or give VARIANT:DIR")
    paradigm = get_variant(variant).paradigm  # raises, naming the known variants
    if steps is not None and paradigm != "pointcloud":
        raise ValueError(f"{label!r}: @N sets DDIM steps, and {variant} (the {paradigm} paradigm) samples "
                         f"no diffusion")
    return RunSpec(label, variant, run_dir, steps)


def with_steps(params: Params, run: RunSpec) -> Params:
    """``params`` with the run's DDIM steps, if it sets them."""
    if run.sampling_steps is None:
        return params
    return dataclasses.replace(params, model=dataclasses.replace(params.model, sampling_steps=run.sampling_steps))


def play(params: Params, run: RunSpec, seeds: Sequence[int], workers: int) -> dict:
    """Every task's episodes on ``seeds`` through the evaluation pool -> per task: successes (0/1 per
    seed) and failure reasons."""
    jobs = [Job(task=t, block=0, episodes=tuple(EpisodeSpec(e, s, params.eval.max_keyposes)
                                                for e, s in enumerate(seeds)))
            for t in params.tasks]
    factory = TrainedPolicyFactory(with_steps(params, run), run.variant, run.run_dir, "data/encoders",
                                   "data/language")
    out = {}
    for jr in run_jobs(jobs, factory, workers, params.eval.backend):
        out[jr.job.task] = {"success": [int(r.success) for r in jr.results],
                            "reasons": [r.failure_reason or "success" for r in jr.results],
                            "policy_s": round(sum(r.times.get("policy", 0.0) for r in jr.results), 3),
                            "keyposes": sum(r.keyposes_used for r in jr.results)}
    return out


def episode_matrix(results: dict, tasks: Sequence[str]) -> np.ndarray:
    """A run's results -> (episodes,) 0/1 in task-major order."""
    return np.concatenate([np.asarray(results[t]["success"], dtype=float) for t in tasks])


def run_rates(runs: Sequence[np.ndarray]) -> np.ndarray:
    """Each run's success rate in points."""
    return np.array([r.mean() * 100 for r in runs])


def arm_summary(runs: Sequence[np.ndarray]) -> dict:
    """Mean success over the runs of an arm (in points), and the t half-width over runs."""
    rates = run_rates(runs)
    return {"n": len(rates), "mean": float(rates.mean()), "half_width": mean_halfwidth(rates),
            "runs": [float(x) for x in rates]}


def compare(arm: Sequence[np.ndarray], base: Sequence[np.ndarray]) -> dict:
    """arm - base in points: Welch over runs, and paired over episodes (each arm's mean per episode)."""
    ra, rb = run_rates(arm), run_rates(base)
    welch = t_halfwidth(ra.var(ddof=1) if len(ra) > 1 else math.nan, len(ra),
                        rb.var(ddof=1) if len(rb) > 1 else math.nan, len(rb))
    d = (np.mean(arm, axis=0) - np.mean(base, axis=0)) * 100
    return {"diff": float(ra.mean() - rb.mean()), "welch_half_width": welch,
            "paired_half_width": mean_halfwidth(d), "episodes": int(len(d))}


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    parser.add_argument("--arm", action="append", required=True, metavar="NAME=RUN[,RUN...]",
                        help="an arm and its runs (give it several times; the first is the base)")
    parser.add_argument("--episodes", type=int, default=15, help="episodes per task and run (default 15)")
    parser.add_argument("--runs-root", default="runs/train", help="where train_runs runs live")
    parser.add_argument("--workers", type=int, default=None, help="simulators (default: eval.workers)")
    parser.add_argument("--out", type=Path, default=None, help="per-episode results as JSON (and their cache)")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    params = load_params("params.yaml")
    try:
        seeds = loop_seeds(params, args.episodes)
        arms = {}
        for text in args.arm:
            name, _, runs = text.partition("=")
            if not name or not runs:
                raise ValueError(f"--arm {text!r}: expected NAME=RUN[,RUN...]")
            arms[name] = [parse_run(params, r, args.runs_root) for r in runs.split(",")]
    except ValueError as e:
        parser.error(str(e))

    cache = json.loads(args.out.read_text()) if args.out and args.out.exists() else {}
    key = f"{args.episodes}"
    played = cache.setdefault(key, {})
    for runs in arms.values():
        for run in runs:
            if run.label not in played:
                played[run.label] = play(params, run, seeds, args.workers or params.eval.workers)
                if args.out:
                    args.out.write_text(json.dumps(cache, indent=1, sort_keys=True))

    n = len(params.tasks) * args.episodes
    mats = {name: [episode_matrix(played[r.label], params.tasks) for r in runs] for name, runs in arms.items()}
    for name, runs in arms.items():
        for run, m in zip(runs, mats[name], strict=True):
            per_task = {t: sum(played[run.label][t]["success"]) for t in params.tasks}
            reasons = Counter(x for t in params.tasks for x in played[run.label][t]["reasons"])
            kp = sum(played[run.label][t].get("keyposes", 0) for t in params.tasks)
            pol = sum(played[run.label][t].get("policy_s", 0.0) for t in params.tasks)
            cost = f"  policy {1000 * pol / kp:.0f} ms/keypose over {kp}" if kp else ""
            print(f"{name:>10} {run.label}: {int(m.sum())}/{n}  {per_task}  {dict(reasons)}{cost}")
    base = next(iter(mats))
    for name, runs in mats.items():
        s = arm_summary(runs)
        line = f"{name:>10}: {s['mean']:.1f} +- {s['half_width']:.1f} over {s['n']} runs"
        if name != base:
            c = compare(runs, mats[base])
            line += (f";  vs {base}: {c['diff']:+.1f} (Welch +- {c['welch_half_width']:.1f}, "
                     f"paired over {c['episodes']} episodes +- {c['paired_half_width']:.1f})")
        print(line)


if __name__ == "__main__":
    main()
