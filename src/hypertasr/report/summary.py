"""A trained run's summary: the few small files of its outputs that the report reads, committed to git.

A run's outputs (``runs/train/<run>/`` with its weights, ``runs/eval/<run>/`` with every rollout)
live in the DVC cache, which a fresh clone does not have.  The ``summary@<run>`` stage copies,
byte for byte, what :func:`hypertasr.report.results.load_results` reads of them into
``runs/summary/<run>/``, a ``cache: false`` output committed with ``dvc.lock``:

- ``train/metrics.json`` and the dvclive curves ``train/live/plots/metrics/train/<name>.tsv``;
- ``eval/metrics.json`` and ``eval/episodes.csv``;
- ``offline/metrics.json`` (``runs/offline/<run>/metrics.json``, the offline keypose metric);
- ``eval/rollouts/<task>_{success,failure}/frames.npy``, for the one run whose rollout strips the
  report draws (``<report.rollout_variant>-<report.saliency_seed>``), read at every k-th pixel so that no
  side exceeds ``ROLLOUT_SIDE`` (the strips' resolution; the eval renders may be larger).

The run's training speed (``runs/timing/<run>.json``, wall clock) goes to ``runs/timing/train/<run>.json``
instead, beside the other timing records: its bytes change from run to run, and the summary's must not.

So the report stage reads git-tracked files only (the summaries, the oracle, the attention maps and
the stage times), and ``dvc repro --single-item report`` rebuilds every table and figure from a
commit without the cache.  The same lets a DAG longer than one working
session be run in parts on hosts that keep no cache: each part commits its runs' summaries.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from hypertasr.errors import InputError

CURVES = Path("live") / "plots" / "metrics" / "train"
"""Where a train run keeps its dvclive curves (relative to the run folder, in both places)."""
ROLLOUTS = "rollouts"
"""The eval folder's rollout episodes, ``<task>_{success,failure}/frames.npy``."""
ROLLOUT_SIDE = 128
"""The largest side of the rollout frames a summary keeps, in pixels."""


class SummaryError(InputError, ValueError):
    """An upstream output the summary copies is missing."""


def _require(src: Path) -> None:
    if not src.is_file():
        raise SummaryError(f"{src}: missing (its stage has not run, or failed)")


def _copy(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(src, dst)


def copy_timing(src: str | Path, dst: str | Path) -> Path:
    """Copy a run's timing record (``runs/timing/<run>.json``) to ``dst``, replacing it."""
    src, dst = Path(src), Path(dst)
    _require(src)
    tmp = dst.with_name(dst.name + ".tmp")
    _copy(src, tmp)
    tmp.replace(dst)
    return dst


def _copy_frames(src: Path, dst: Path) -> None:
    """frames.npy (K, H, W, 3) at the smallest integer stride that brings H and W to at most
    ``ROLLOUT_SIDE`` (the middle pixel of each block), as an .npy again."""
    frames = np.load(src, allow_pickle=False)
    k = -(-max(frames.shape[1:3]) // ROLLOUT_SIDE)
    dst.parent.mkdir(parents=True, exist_ok=True)
    if k == 1:
        shutil.copyfile(src, dst)
    else:
        np.save(dst, np.ascontiguousarray(frames[:, k // 2::k, k // 2::k]), allow_pickle=False)


def summarise_run(train_dir: str | Path, eval_dir: str | Path, offline_metrics: str | Path, out_dir: str | Path, *,
                  rollouts: bool) -> list[Path]:
    """Copy one run's report inputs into ``out_dir`` (replacing it; see the module text); returns
    the files written, sorted.  ``rollouts``: also copy the eval rollouts' frames (at most
    ``ROLLOUT_SIDE`` pixels a side)."""
    train_dir, eval_dir, out_dir = Path(train_dir), Path(eval_dir), Path(out_dir)
    for folder, stage in ((train_dir, "train"), (eval_dir, "eval")):
        if not folder.is_dir():
            raise SummaryError(f"{folder}: missing (run `dvc repro {stage}@{folder.name}`)")
    jobs = [(train_dir / "metrics.json", Path("train") / "metrics.json"),
            (eval_dir / "metrics.json", Path("eval") / "metrics.json"),
            (eval_dir / "episodes.csv", Path("eval") / "episodes.csv"),
            (Path(offline_metrics), Path("offline") / "metrics.json")]
    curves = sorted((train_dir / CURVES).glob("*.tsv"))
    if not curves:
        raise SummaryError(f"{train_dir / CURVES}: no training curves (*.tsv)")
    jobs += [(c, Path("train") / CURVES / c.name) for c in curves]
    frames = sorted((eval_dir / ROLLOUTS).glob("*/frames.npy")) if rollouts else []
    frame_jobs = [(f, Path("eval") / ROLLOUTS / f.parent.name / f.name) for f in frames]
    for src, _ in jobs:  # check everything before writing anything
        _require(src)
    # Written beside, then swapped in: a failure leaves the previous summary as it was.
    tmp = out_dir.with_name(out_dir.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    for src, rel in jobs:
        _copy(src, tmp / rel)
    for src, rel in frame_jobs:
        _copy_frames(src, tmp / rel)
    jobs += frame_jobs
    shutil.rmtree(out_dir, ignore_errors=True)
    tmp.rename(out_dir)
    return sorted(out_dir / rel for _, rel in jobs)
