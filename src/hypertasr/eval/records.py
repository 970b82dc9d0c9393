"""What an evaluation writes: episode rows, their CSV, the timing CSV and the rollout folders.

Only ``episodes.csv``, ``metrics.json``, ``config.json`` and ``rollouts/`` are results
(functions of params and data); wall and phase times go to a separate CSV under
``runs/timing/``.  Rows are in canonical order (task as in ``tasks``, then eval seed,
then episode), whatever the workers' order.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hypertasr.config.schema import to_dict
from hypertasr.config.sections import EvalParams
from hypertasr.eval.runner import JobResult, iter_results
from hypertasr.io.atomic import atomic_write_text
from hypertasr.io.jsonfile import write_json

EPISODE_COLUMNS = ("variant", "train_seed", "eval_seed", "task", "episode", "seed", "variation", "instruction",
                   "success", "keyposes_used", "failure_reason", "detail")
TIMING_COLUMNS = ("variant", "train_seed", "eval_seed", "task", "episode", "seed", "keyposes_used", "wall_time",
                  "cpu_time", "render", "policy", "planning", "simulation", "planners")
KEYPOSE_COLUMNS = ["x", "y", "z", "qw", "qx", "qy", "qz", "open", "ignore_collision"]


def result_settings(ev: EvalParams) -> dict:
    """The eval settings results depend on: not ``workers`` or ``backend``, so that the output
    folder's bytes (and DVC hash) are the same for any number of workers on any backend."""
    return {k: v for k, v in to_dict(ev).items() if k not in ("workers", "backend")}


def episode_rows(results: Sequence[JobResult], variant: str, train_seed: int | None) -> list[dict]:
    """One row per episode (EPISODE_COLUMNS, plus ``block``); the oracle has no train or eval seed."""
    rows = []
    for job, ep, res in iter_results(results):
        rows.append({
            "variant": variant, "train_seed": "" if train_seed is None else int(train_seed),
            "eval_seed": "" if train_seed is None else job.block, "task": job.task, "episode": ep.episode,
            "seed": res.seed, "variation": res.variation, "instruction": res.instruction,
            "success": int(res.success), "keyposes_used": res.keyposes_used,
            "failure_reason": res.failure_reason, "detail": res.detail, "block": job.block,
        })
    return rows


def csv_text(columns: Sequence[str], rows: Sequence[dict]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def write_csv(path: str | Path, columns: Sequence[str], rows: Sequence[dict]) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, csv_text(columns, rows))


def write_timing(path: str | Path, results: Sequence[JobResult], variant: str, train_seed: int | None) -> None:
    """Wall, CPU and phase seconds of every episode (machine-dependent: not a result)."""
    rows = []
    cpu = [c for jr in results for c in jr.cpu_times]
    for (job, ep, res), c in zip(iter_results(results), cpu, strict=True):
        rows.append({"variant": variant, "train_seed": "" if train_seed is None else train_seed,
                     "eval_seed": "" if train_seed is None else job.block, "task": job.task,
                     "episode": ep.episode, "seed": res.seed, "keyposes_used": res.keyposes_used,
                     "wall_time": f"{res.wall_time:.4f}", "cpu_time": f"{c:.4f}", **{k: f"{v:.4f}" for k, v in res.times.items()},
                     "planners": ";".join(res.planners)})
    write_csv(path, TIMING_COLUMNS, rows)


def write_rollouts(root: Path, results: Sequence[JobResult], tasks: Sequence[str]) -> None:
    """The first successful and first failed episode of each task, in canonical order:
    ``<task>_{success,failure}/`` with frames.npy (K, H, W, 3) uint8 observed before each
    keypose, keyposes.npy (K, 9) and meta.json."""
    for task in tasks:
        for kind in ("success", "failure"):
            for jr in results:
                if jr.job.task != task:
                    continue
                hit = jr.first_success if kind == "success" else jr.first_failure
                if hit is None:
                    continue
                i, roll = hit
                ep, res = jr.job.episodes[i], jr.results[i]
                folder = root / f"{task}_{kind}"
                folder.mkdir(parents=True)
                np.save(folder / "frames.npy", roll.frames)
                np.save(folder / "keyposes.npy", roll.keyposes)
                write_json(folder / "meta.json", {
                    "task": task, "eval_seed": jr.job.block, "episode": ep.episode, "seed": res.seed,
                    "variation": res.variation, "instruction": res.instruction, "success": res.success,
                    "failure_reason": res.failure_reason, "keyposes_used": res.keyposes_used,
                    "planners": res.planners, "keypose_columns": KEYPOSE_COLUMNS})
                break
