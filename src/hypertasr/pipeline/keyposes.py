"""Body of the ``keyposes@<task>`` stage."""

from __future__ import annotations

from pathlib import Path

from hypertasr.config.params import Params
from hypertasr.data.keyposes import extract_keyposes


def run_keyposes(params: Params, task: str, demos_dir: str | Path, out_dir: str | Path) -> None:
    """Keyframes, front-camera RGB-D and next-keypose samples of ``task``'s demos into ``out_dir``."""
    extract_keyposes(task, demos_dir, params.keyposes, out_dir, profile=params.profile)
