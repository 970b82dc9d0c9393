"""What the probe scripts (probe_condition.py, probe_progress.py, probe_language.py,
probe_closed_loop.py, probe_rotation.py) share: the runs checked against ``params.yaml``, the
frozen encoders and the validation dataset, a run's trained policy, and the validation demos'
seeds as closed-loop episodes."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterator, Sequence

import torch
from torch import Tensor, nn
from tqdm import tqdm

from hypertasr.config import load_params
from hypertasr.config.params import Params
from hypertasr.data.dataset import KeyposeDataset, build_dataset
from hypertasr.encoders.frozen import load_frozen_encoders
from hypertasr.eval.interface import EvalEnv
from hypertasr.eval.oracle import load_demo_keyposes
from hypertasr.eval.policy_adapter import TrainedPolicyFactory, load_trained_policy
from hypertasr.eval.runner import EpisodeSpec
from hypertasr.models.variants import get_variant


def checked_params(parser: argparse.ArgumentParser, runs: Sequence[str]) -> Params:
    """``params.yaml``; a run not in ``train_runs.runs`` is a usage error, before anything loads."""
    params = load_params("params.yaml")
    unknown = [r for r in runs if r not in params.train_runs.runs]
    if unknown:
        parser.error(f"unknown runs {unknown}; train_runs.runs has: {', '.join(params.train_runs.runs)}")
    return params


def runs_paradigm(parser: argparse.ArgumentParser, params: Params, runs: Sequence[str]) -> str:
    """The one paradigm of ``runs`` (each paradigm reads its own image size, so one dataset serves
    the runs of one paradigm only)."""
    paradigms = sorted({get_variant(params.train_runs.runs[r].variant).paradigm for r in runs})
    if len(paradigms) > 1:
        parser.error(f"the runs mix paradigms {paradigms}; probe one paradigm at a time")
    return paradigms[0]


def validation_setup(parser: argparse.ArgumentParser, runs: Sequence[str]) -> tuple[Params, nn.Module, KeyposeDataset]:
    """:func:`checked_params`, the frozen 2D backbone, and the validation samples with their psi,
    read at the image size of the runs' paradigm."""
    params = checked_params(parser, runs)
    torch.set_num_threads(1)
    backbone, progress = load_frozen_encoders("data/encoders")
    return params, backbone, build_dataset(params, progress, "data/val/keyposes", "data/language",
                                           paradigm=runs_paradigm(parser, params, runs))


def trained_policy(params: Params, run: str, backbone: nn.Module, runs_root: str = "runs/train") -> nn.Module:
    """``<runs_root>/<run>``'s policy on the CPU, in eval mode."""
    variant = params.train_runs.runs[run].variant
    return load_trained_policy(params, variant, f"{runs_root}/{run}", backbone, torch.device("cpu"))


def policy_factory(params: Params, run: str, runs_root: str = "runs/train") -> TrainedPolicyFactory:
    """The evaluation's factory (environments, and the policy of an episode) for ``<runs_root>/<run>``."""
    variant = params.train_runs.runs[run].variant
    return TrainedPolicyFactory(params, variant, f"{runs_root}/{run}", "data/encoders", "data/language")


def demo_episodes(params: Params, factory: TrainedPolicyFactory, tasks: Sequence[str],
                  label: str) -> Iterator[tuple[str, dict, EvalEnv, EpisodeSpec]]:
    """(task, demo, env, spec) for every validation demo of ``tasks``, each task's environment built
    by ``factory`` and closed after its last demo; ``spec`` runs the demo's own seed."""
    for task in tasks:
        demos = load_demo_keyposes(f"data/val/keyposes/{task}", f"data/val/demos/{task}")
        env = factory.make_env(task)
        try:
            for demo in tqdm(demos, desc=f"{label} {task}", unit="episode", leave=False):
                yield task, demo, env, EpisodeSpec(demo["episode"], demo["seed"], params.eval.max_keyposes)
        finally:
            env.close()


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
