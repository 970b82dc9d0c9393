"""The files an evaluation writes, by the eval stage's own code, as {relative path: bytes}."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from hypertasr.eval.metrics import summarise
from hypertasr.eval.records import EPISODE_COLUMNS, episode_rows, write_csv, write_rollouts
from hypertasr.eval.runner import JobResult
from hypertasr.io.jsonfile import write_json


def result_files(results: Sequence[JobResult], out: Path, tasks: Sequence[str], seeds: Sequence[int]) -> dict[str, bytes]:
    """episodes.csv, metrics.json and rollouts/ of ``results`` written under ``out``."""
    rows = episode_rows(results, "fake", 0)
    write_csv(out / "episodes.csv", EPISODE_COLUMNS, rows)
    write_json(out / "metrics.json", summarise(rows, tasks, list(seeds)))
    write_rollouts(out / "rollouts", results, tasks)
    return {p.relative_to(out).as_posix(): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}
