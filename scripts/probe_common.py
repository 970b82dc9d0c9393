"""What the probe scripts (probe_condition.py, probe_progress.py, probe_language.py,
probe_closed_loop.py, probe_rotation.py) share: the runs checked against ``params.yaml``, the frozen encoders and the
validation dataset, and a run's trained policy."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence

import torch
from torch import Tensor, nn

from hypertasr.config import load_params
from hypertasr.config.params import Params
from hypertasr.data.dataset import KeyposeDataset, build_dataset
from hypertasr.encoders.frozen import load_frozen_encoders
from hypertasr.eval.policy_adapter import load_trained_policy


def checked_params(parser: argparse.ArgumentParser, runs: Sequence[str]) -> Params:
    """``params.yaml``; a run not in ``train_runs.runs`` is a usage error, before anything loads."""
    params = load_params("params.yaml")
    unknown = [r for r in runs if r not in params.train_runs.runs]
    if unknown:
        parser.error(f"unknown runs {unknown}; train_runs.runs has: {', '.join(params.train_runs.runs)}")
    return params


def validation_setup(parser: argparse.ArgumentParser, runs: Sequence[str]) -> tuple[Params, nn.Module, KeyposeDataset]:
    """:func:`checked_params`, the frozen 2D backbone, and the validation samples with their psi."""
    params = checked_params(parser, runs)
    torch.set_num_threads(1)
    backbone, progress = load_frozen_encoders("data/encoders")
    return params, backbone, build_dataset(params, progress, "data/val/keyposes", "data/language")


def trained_policy(params: Params, run: str, backbone: nn.Module, runs_root: str = "runs/train") -> nn.Module:
    """``<runs_root>/<run>``'s policy on the CPU, in eval mode."""
    variant = params.train_runs.runs[run].variant
    return load_trained_policy(params, variant, f"{runs_root}/{run}", backbone, torch.device("cpu"))


class ModifiedBatches:
    """``dataset`` with each batch passed through ``modify(indices, batch) -> batch``."""

    def __init__(self, dataset: KeyposeDataset,
                 modify: Callable[[Sequence[int], dict[str, Tensor]], dict[str, Tensor]]) -> None:
        self.dataset, self.modify = dataset, modify

    def __len__(self) -> int:
        return len(self.dataset)

    def task_range(self, task: str) -> range:
        return self.dataset.task_range(task)

    def get_batch(self, indices: Sequence[int]) -> dict[str, Tensor]:
        return self.modify(indices, self.dataset.get_batch(indices))
