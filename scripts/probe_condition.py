"""How much a trained policy uses one of its condition inputs: the offline hit rate on the held-out
validation samples with the sample's own input, and with the input taken from another validation
sample: of the same task (``--scope task``: one fixed permutation per task) or of any task
(``--scope all``), drawn from ``--seed``.

A diagnostic beside the ``offline@`` stage, not a stage: it reads ``params.yaml``, the validation
keyposes, the frozen encoders, ``runs/train/<run>`` and, for the hit rate with the sample's own
input, the ``offline@<run>`` stage's ``runs/offline/<run>/samples.csv``; it prints one line per run.

    python scripts/probe_condition.py 3dda_hypertasr-0 gnfactor_hypertasr-0 --input psi
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from probe_common import ModifiedBatches, trained_policy, validation_setup
from torch import Tensor

from hypertasr.data.dataset import KeyposeDataset
from hypertasr.eval.offline import predict_samples, score
from hypertasr.models.hypertasr.condition import CONDITION_KEYS


def swapped_input(dataset: KeyposeDataset, key: str, perm: np.ndarray) -> ModifiedBatches:
    """``dataset`` with batch key ``key`` of sample i read from sample ``perm[i]``."""

    def swap(indices: Sequence[int], batch: dict[str, Tensor]) -> dict[str, Tensor]:
        batch[key] = dataset.get_batch([int(perm[i]) for i in indices])[key]
        return batch

    return ModifiedBatches(dataset, swap)


def permutation(dataset: KeyposeDataset, tasks: Sequence[str], scope: str, seed: int) -> np.ndarray:
    """Sample i reads its input from sample ``perm[i]``: of the same task, or of any task."""
    rng = np.random.default_rng(seed)
    if scope == "all":
        return rng.permutation(len(dataset))
    perm = np.arange(len(dataset))
    for task in tasks:
        idx = np.asarray(dataset.task_range(task))
        perm[idx] = rng.permutation(idx)
    return perm


def own_hit_rate(run: str) -> float:
    """The ``offline@<run>`` stage's hit rate over all validation samples, in percent."""
    path = Path("runs/offline") / run / "samples.csv"
    if not path.exists():
        sys.exit(f"error: {path} is missing; run `dvc repro offline@{run}` first")
    with path.open() as f:
        hits = [int(row["hit"]) for row in csv.DictReader(f)]
    return 100 * sum(hits) / len(hits)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", help="trained runs, <variant>-<seed> (runs/train/<run>)")
    parser.add_argument("--input", choices=sorted(CONDITION_KEYS), default="psi", help="condition input to swap")
    parser.add_argument("--scope", choices=("task", "all"), default="task",
                        help="take the input from a sample of the same task, or of any task")
    parser.add_argument("--seed", type=int, default=0, help="seed of the permutation")
    args = parser.parse_args()

    params, backbone, dataset = validation_setup(parser, args.runs)
    swapped = swapped_input(dataset, CONDITION_KEYS[args.input],
                           permutation(dataset, params.tasks, args.scope, args.seed))
    for run in args.runs:
        own = own_hit_rate(run)
        policy = trained_policy(params, run, backbone)
        hits = score(predict_samples(policy, swapped, progress=False), params.offline)["hit"]
        other = 100 * float(np.mean(hits))
        print(f"{run}: hit rate {own:.1f}% with its own {args.input}, {other:.1f}% with another "
              f"sample's, scope {args.scope} ({other - own:+.1f} points)", flush=True)


if __name__ == "__main__":
    main()
