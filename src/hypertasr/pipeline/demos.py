"""Body of the ``demos@<task>`` stage."""

from __future__ import annotations

from pathlib import Path

from hypertasr.config.params import Params
from hypertasr.data.demos import generate_demos


def run_demos(params: Params, task: str, out_dir: str | Path) -> None:
    """Record ``demos.per_task`` successful motion-planning demos of ``task`` into ``out_dir``."""
    generate_demos(task, params.demos, out_dir, profile=params.profile)
