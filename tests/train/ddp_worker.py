"""One data-parallel training run of the dummy policies, for the DDP tests.

``python -m torch.distributed.run --standalone --nproc_per_node 2 ddp_worker.py OUT --world-size 2``
(or plain ``python ddp_worker.py OUT`` at world size 1).  Rank 0 writes the loop's outputs plus
``weights.pt`` (the final state dict).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn
from train_dummies import DummyDataset, jitter, make_policy, small_cfg

from hypertasr.train.distributed import destroy, init_process_group
from hypertasr.train.loop import train


class LinearPolicy(nn.Module):
    """A loss with no randomness of its own (a per-sample mean), so that a step at world size N
    equals the one-process step on the same global batch up to summation order."""

    def __init__(self) -> None:
        super().__init__()
        self.net = nn.Sequential(nn.Linear(4, 16), nn.Tanh(), nn.Linear(16, 3))

    def compute_loss(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        mse = F.mse_loss(self.net(batch["x"]), batch["y"])
        return {"total": mse, "mse": mse}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("out", type=Path)
    ap.add_argument("--world-size", type=int, default=1)
    ap.add_argument("--policy", choices=("linear", "dummy"), default="linear")
    ap.add_argument("--stop-at", type=int, default=None)
    ap.add_argument("--optimizer", default="adam")
    args = ap.parse_args()
    ctx = init_process_group(args.world_size, torch.device("cpu"))
    try:
        torch.manual_seed(0)
        policy = LinearPolicy() if args.policy == "linear" else make_policy()
        cfg = small_cfg(world_size=args.world_size, optimizer=args.optimizer)
        res = train(policy, DummyDataset(), cfg, args.out, seed=3, augment=jitter, stop_at=args.stop_at,
                    progress=False, dist=ctx)
        if ctx.is_main and res.finished:
            torch.save(policy.state_dict(), args.out / "weights.pt")
    finally:
        destroy(ctx)


if __name__ == "__main__":
    main()
