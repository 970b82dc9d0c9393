"""Body of the ``oracle`` stage: every demo's ground-truth keyposes replayed through the executor."""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from pathlib import Path

from hypertasr.config.params import Params
from hypertasr.errors import InputError
from hypertasr.eval.checks import check_tasks, with_eval_overrides
from hypertasr.eval.metrics import summarise
from hypertasr.eval.oracle import OracleFactory, load_demo_keyposes, replay_demos
from hypertasr.eval.records import (
    EPISODE_COLUMNS,
    episode_rows,
    result_settings,
    write_csv,
    write_timing,
)
from hypertasr.io.jsonfile import write_json


def run_oracle(params: Params, out_dir: str | Path, timing_path: str | Path, *,
                     keyposes_root: str | Path = "data/keyposes", demos_root: str | Path = "data/demos",
                     tasks: Sequence[str] | None = None, episodes: int | None = None, **eval_overrides) -> dict:
    """Replay every demo (the first ``episodes`` per task, if given) on its own seed; writes
    ``out_dir`` (episodes.csv, metrics.json, config.json) and ``timing_path``; returns the metrics."""
    params = with_eval_overrides(params, **eval_overrides)
    tasks = check_tasks(params, tasks)
    demos = {}
    for t in tasks:
        for root in (keyposes_root, demos_root):
            if not (Path(root) / t).is_dir():
                raise InputError(f"task '{t}': {Path(root) / t} is missing (run the demos and keyposes stages)")
        demos[t] = load_demo_keyposes(Path(keyposes_root) / t, Path(demos_root) / t)[:episodes]
    ev = params.eval
    results = replay_demos(demos, OracleFactory.of(demos, params.keyposes.image_size), ev.max_keyposes, ev.workers,
                           ev.backend)

    out_dir = Path(out_dir)
    if out_dir.exists():
        shutil.rmtree(out_dir)
    out_dir.mkdir(parents=True)
    rows = episode_rows(results, "oracle", None)
    for r in rows:
        r["block"] = 0  # one "seed": all demos
    write_csv(out_dir / "episodes.csv", EPISODE_COLUMNS, rows)
    write_timing(timing_path, results, "oracle", None)
    summary = summarise(rows, tasks, [0])
    for t in tasks:
        summary["tasks"][t]["success_std"] = 0.0
        summary["tasks"][t]["demos_over_max_keyposes"] = sum(len(d["keyposes"]) > ev.max_keyposes for d in demos[t])
    metrics = {"variant": "oracle", "profile": params.profile, "max_keyposes": ev.max_keyposes, **summary}
    write_json(out_dir / "metrics.json", metrics)
    write_json(out_dir / "config.json", {"profile": params.profile, "tasks": tasks, "eval": result_settings(ev),
                                         "image_size": params.keyposes.image_size,
                                         "keypose_budget": "max(eval.max_keyposes, keyposes in the demo)"})
    return metrics
