"""Body of the ``dataset`` stage."""

from __future__ import annotations

from pathlib import Path

from hypertasr.config.params import Params
from hypertasr.report.composition import TaskVariations, write_dataset_table
from hypertasr.sim.registry import env_class


def run_dataset(params: Params, keyposes_root: str | Path, out_dir: str | Path) -> None:
    """The dataset-composition table (paper Table 4) of every task, into ``out_dir``."""
    variations = {}
    for t in params.tasks:
        cls = env_class(t)
        variations[t] = TaskVariations(cls.VARIATION_TYPE, tuple(v.instruction for v in cls.variations()))
    write_dataset_table(params.tasks, keyposes_root, variations, out_dir, profile=params.profile)
