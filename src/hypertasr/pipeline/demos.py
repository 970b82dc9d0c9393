"""Body of the ``demos@<task>`` stage."""

from __future__ import annotations

from pathlib import Path

from hypertasr.config.params import Params
from hypertasr.data.demos import generate_demos


def run_demos(params: Params, task: str, out_dir: str | Path, split: str = "train") -> None:
    """Record the successful motion-planning demos of ``task`` of ``split`` (``train``:
    ``demos.per_task`` from ``demos.seed_start``; ``val``: ``val.per_task`` from ``val.seed_start``)
    into ``out_dir``."""
    generate_demos(task, params.demo_params(split), out_dir, profile=params.profile)
