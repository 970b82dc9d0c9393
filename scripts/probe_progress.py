"""How much a trained policy leans on its progress input (the keypose index, batch ``progress``):
the offline hit rate on the held-out validation samples with the true index, and with it shifted
by one (``+1``, ``-1``, clamped at 0) or set to 0 for every sample (``zero``).

In closed loop the index is the count of keyposes asked for since the reset.  It matches the
demos' only while the episode follows a demo's sequence: after a missed grasp or an extra move,
every later keypose sees an index one off.  A policy whose hit rate collapses under a shift cannot
recover from such a step.

A diagnostic beside the ``offline@`` stage, not a stage: it reads ``params.yaml``, the validation
keyposes, the frozen encoders and ``runs/train/<run>``; it prints one line per run.

    python scripts/probe_progress.py gnfactor-0 3dda-0 --change +1 -1 zero
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence

import numpy as np
import torch
from probe_common import ModifiedBatches, trained_policy, validation_setup
from torch import Tensor

from hypertasr.data.dataset import KeyposeDataset
from hypertasr.eval.offline import predict_samples, score

CHANGES: dict[str, Callable[[Tensor], Tensor]] = {
    "own": lambda p: p,
    "+1": lambda p: p + 1,
    "-1": lambda p: (p - 1).clamp(min=0),
    "zero": torch.zeros_like,
}


def changed_progress(dataset: KeyposeDataset, change: Callable[[Tensor], Tensor]) -> ModifiedBatches:
    """``dataset`` with every batch's ``progress`` passed through ``change``."""

    def modify(indices: Sequence[int], batch: dict[str, Tensor]) -> dict[str, Tensor]:
        batch["progress"] = change(batch["progress"])
        return batch

    return ModifiedBatches(dataset, modify)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", help="trained runs, <variant>-<seed> (runs/train/<run>)")
    parser.add_argument("--change", nargs="+", choices=sorted(set(CHANGES) - {"own"}), default=["+1", "-1", "zero"],
                        help="what to do to the index")
    args = parser.parse_args()

    params, backbone, dataset = validation_setup(parser, args.runs)
    for run in args.runs:
        policy = trained_policy(params, run, backbone)
        rates = {name: 100 * float(np.mean(score(predict_samples(policy, changed_progress(dataset, CHANGES[name]),
                                                                 progress=False), params.offline)["hit"]))
                 for name in ["own", *args.change]}
        print(f"{run}: hit rate " + ", ".join(f"{rate:.1f}% with index {name}" for name, rate in rates.items()),
              flush=True)


if __name__ == "__main__":
    main()
