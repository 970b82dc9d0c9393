"""Body of the ``summary@<variant>-<seed>`` stage: a run's report inputs, committed to git."""

from __future__ import annotations

import logging
from pathlib import Path

from hypertasr.config.params import Params
from hypertasr.report.summary import copy_timing, summarise_run

log = logging.getLogger(__name__)


def run_summary(params: Params, variant: str, seed: int, out_dir: str | Path, timing_out: str | Path,
                runs_root: str | Path = "runs") -> list[Path]:
    """Copy run ``<variant>-<seed>``'s train metrics and curves, eval metrics and episodes and
    offline metric (and, for run ``<report.rollout_variant>-<report.rollout_seed>``, the rollout frames) from
    ``runs_root`` into ``out_dir``, and its train timing record to ``timing_out``; returns the
    files written."""
    name, root = f"{variant}-{seed}", Path(runs_root)
    rollouts = (variant, seed) == (params.report.rollout_variant, params.report.rollout_seed)
    written = summarise_run(root / "train" / name, root / "eval" / name, root / "offline" / name / "metrics.json",
                            out_dir, rollouts=rollouts)
    written.append(copy_timing(root / "timing" / f"{name}.json", timing_out))
    log.info("summary %s: %d files%s -> %s", name, len(written), " (with rollouts)" if rollouts else "", out_dir)
    return written
