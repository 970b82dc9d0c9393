"""Body of the ``eval@<variant>-<seed>`` stage.

Every episode runs through the executor (``eval.executor.run_episode``) on
``eval.workers`` workers of ``eval.backend`` (``eval.pool``: local processes or Ray
actors; the bytes do not depend on either).  The output folder holds only what is a
function of params and data (``eval.records``): ``episodes.csv``,
``metrics.json`` (``eval.metrics``), ``config.json`` (the resolved settings) and
``rollouts/<task>_{success,failure}/`` of the first successful and the first
failed episode of each task.  Wall and phase times go to ``runs/timing/``.
Every input is checked before the first episode (``eval.checks``).
"""

from __future__ import annotations

import logging
import shutil
from collections.abc import Sequence
from pathlib import Path

from hypertasr.config.params import Params
from hypertasr.devices import describe, resolve_device
from hypertasr.eval.checks import check_eval_inputs, with_eval_overrides
from hypertasr.eval.metrics import summarise
from hypertasr.eval.policy_adapter import TrainedPolicyFactory
from hypertasr.eval.pool import run_jobs
from hypertasr.eval.records import (
    EPISODE_COLUMNS,
    episode_rows,
    result_settings,
    write_csv,
    write_rollouts,
    write_timing,
)
from hypertasr.eval.seeds import eval_jobs
from hypertasr.io.jsonfile import write_json

log = logging.getLogger(__name__)


def run_eval(params: Params, variant: str, seed: int, run_dir: str | Path, out_dir: str | Path,
             timing_path: str | Path, *, language_dir: str | Path = "data/language",
             encoders_root: str | Path = "data/encoders", tasks: Sequence[str] | None = None,
             **eval_overrides) -> dict:
    """Evaluate the trained run ``run_dir`` of ``variant`` (train seed ``seed``); returns metrics.

    ``tasks`` (a subset of params ``tasks``) and ``eval_overrides`` (``seeds``,
    ``episodes_per_task``, ``max_keyposes``, ``workers``, ``backend``) are for experiments from Python.
    """
    params = with_eval_overrides(params, **eval_overrides)
    tasks = check_eval_inputs(params, run_dir, language_dir, encoders_root, tasks)
    ev = params.eval
    factory = TrainedPolicyFactory(params, variant, str(run_dir), str(encoders_root), str(language_dir))
    jobs = eval_jobs(ev, tasks)
    log.info("eval %s-%d: %d tasks x %d seeds x %d episodes on %d %s workers", variant, seed, len(tasks),
             len(ev.seeds), ev.episodes_per_task, ev.workers, ev.backend)
    results = run_jobs(jobs, factory, ev.workers, ev.backend)

    out_dir = Path(out_dir)
    if out_dir.exists():
        shutil.rmtree(out_dir)
    out_dir.mkdir(parents=True)
    rows = episode_rows(results, variant, seed)
    write_csv(out_dir / "episodes.csv", EPISODE_COLUMNS, rows)
    write_timing(timing_path, results, variant, seed)
    metrics = {"variant": variant, "train_seed": int(seed), "profile": params.profile,
               "eval_seeds": list(ev.seeds), "episodes_per_task": ev.episodes_per_task,
               **summarise(rows, tasks, list(ev.seeds))}
    write_json(out_dir / "metrics.json", metrics)
    write_json(out_dir / "config.json", {"variant": variant, "train_seed": int(seed), "profile": params.profile,
                                         "tasks": tasks, "eval": result_settings(ev), "run_dir": str(run_dir),
                                         "device": describe(resolve_device(params.device)),
                                         "checkpoint_fingerprint": (Path(run_dir) / "fingerprint.txt").read_text().strip(),
                                         "image_size": params.keyposes.image_size})
    write_rollouts(out_dir / "rollouts", results, tasks)
    return metrics
