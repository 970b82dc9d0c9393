"""Per-episode rows -> per-task metrics (the metrics.json the report and ``dvc metrics`` read).

Per task: success of each eval seed (mean over its episodes); their mean and
sample standard deviation (ddof = 1; 0 with a single seed), as the paper's
"mean +/- std over 5 seeds"; mean episode length (keyposes used) over all
episodes and over the successful ones; failure counts by reason.  The run's
``success`` and ``length`` are the means of the per-task values.  Floats are
rounded to 6 decimals so the file's bytes do not carry summation-order noise.
"""

from __future__ import annotations

import statistics
from collections.abc import Sequence

DIGITS = 6


def _r(x: float) -> float:
    return round(float(x), DIGITS)


def task_metrics(rows: Sequence[dict], seeds: Sequence) -> dict:
    """Metrics of one task from its rows (dicts with ``success``, ``keyposes_used``,
    ``failure_reason`` and ``block``, the eval seed or, for the oracle, one block for all)."""
    if not rows:
        raise ValueError("no episodes")
    per_seed = []
    for s in seeds:
        mine = [r for r in rows if r["block"] == s]
        if not mine:
            raise ValueError(f"eval seed {s} has no episodes")
        per_seed.append(sum(bool(r["success"]) for r in mine) / len(mine))
    lengths = [int(r["keyposes_used"]) for r in rows]
    ok_lengths = [int(r["keyposes_used"]) for r in rows if r["success"]]
    failures: dict[str, int] = {}
    for r in rows:
        if r["failure_reason"]:
            failures[r["failure_reason"]] = failures.get(r["failure_reason"], 0) + 1
    return {
        "success_mean": _r(statistics.fmean(per_seed)),
        "success_std": _r(statistics.stdev(per_seed)) if len(per_seed) > 1 else 0.0,
        "success_per_seed": [_r(x) for x in per_seed],
        "length_mean": _r(statistics.fmean(lengths)),
        "length_success_mean": _r(statistics.fmean(ok_lengths)) if ok_lengths else None,
        "episodes": len(rows),
        "failures": dict(sorted(failures.items())),
    }


def summarise(rows: Sequence[dict], tasks: Sequence[str], seeds: Sequence) -> dict:
    """``{"success", "length", "tasks": {task: task_metrics}}`` over ``tasks`` in that order."""
    per_task = {t: task_metrics([r for r in rows if r["task"] == t], seeds) for t in tasks}
    return {
        "success": _r(statistics.fmean(m["success_mean"] for m in per_task.values())),
        "length": _r(statistics.fmean(m["length_mean"] for m in per_task.values())),
        "tasks": per_task,
    }
