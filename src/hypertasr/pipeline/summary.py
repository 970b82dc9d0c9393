"""Body of the ``summary@<variant>-<seed>`` stage: a run's report inputs, committed to git."""

from __future__ import annotations

import logging
from pathlib import Path

from hypertasr.config import ParamsError
from hypertasr.config.params import Params
from hypertasr.report.summary import copy_timing, summarise_run

log = logging.getLogger(__name__)


def run_summary(params: Params, variant: str, seed: int, out_dir: str | Path, timing_out: str | Path,
                runs_root: str | Path = "runs") -> list[Path]:
    """Copy run ``<variant>-<seed>``'s train metrics and curves, eval metrics and episodes and
    offline metric (and, for run ``<report.rollout_variant>-<report.saliency_seed>``, the rollout
    frames) from ``runs_root`` into ``out_dir``, and its train timing record to ``timing_out``; returns the
    files written."""
    name, root = f"{variant}-{seed}", Path(runs_root)
    rep = params.report  # the report's pictures, attention maps and rollout strips, come from one seed
    if (rep.rollout_variant, rep.saliency_seed) not in params.train_runs.pairs:
        raise ParamsError(f"params key 'report.saliency_seed': run '{rep.rollout_variant}-{rep.saliency_seed}' "
                          "(report.rollout_variant at this seed) is not in train_runs.runs")
    rollouts = (variant, seed) == (rep.rollout_variant, rep.saliency_seed)
    written = summarise_run(root / "train" / name, root / "eval" / name, root / "offline" / name / "metrics.json",
                            out_dir, rollouts=rollouts)
    written.append(copy_timing(root / "timing" / f"{name}.json", timing_out))
    log.info("summary %s: %d files%s -> %s", name, len(written), " (with rollouts)" if rollouts else "", out_dir)
    return written
