"""A tiny policy and dataset for testing the training loop (no dependency on hypertasr.models).

Run as a script it trains the dummy policy, which the SIGKILL test uses:
``python train_dummies.py OUT_DIR --steps 60 --sleep 0.02``.
"""

from __future__ import annotations

import argparse
import time

import torch
import torch.nn.functional as F
from torch import nn

from hypertasr.config import TrainConfig
from hypertasr.train.loop import train


class DummyPolicy(nn.Module):
    """x (B, 4) -> y (B, 3).  Uses dropout and torch.randn, so it depends on the global RNG,
    and has a frozen layer, like a policy with a frozen encoder."""

    def __init__(self, sleep: float = 0.0) -> None:
        super().__init__()
        self.frozen = nn.Linear(4, 4)
        self.frozen.requires_grad_(False)
        self.net = nn.Sequential(nn.Linear(4, 16), nn.ReLU(), nn.Dropout(0.1), nn.Linear(16, 3))
        self.register_buffer("calls", torch.zeros((), dtype=torch.int64))
        self.sleep = sleep

    def compute_loss(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        if self.sleep:
            time.sleep(self.sleep)
        self.calls += 1
        x = self.frozen(batch["x"]) + 0.01 * torch.randn_like(batch["x"])
        pred = self.net(x)
        mse = F.mse_loss(pred, batch["y"])
        l1 = F.l1_loss(pred, batch["y"])
        return {"total": mse + 0.1 * l1, "mse": mse, "l1": l1}

    @torch.no_grad()
    def predict(self, batch):
        return {"y": self.net(self.frozen(batch["x"]))}

    def representation(self, batch):
        return self.frozen(batch["x"])


class DummyDataset:
    """N samples of a fixed random linear map; ``__getitem__`` returns a dict of tensors."""

    def __init__(self, n: int = 37) -> None:
        g = torch.Generator().manual_seed(0)
        self.x = torch.randn(n, 4, generator=g)
        w = torch.randn(4, 3, generator=g)
        self.y = self.x @ w

    def __len__(self) -> int:
        return len(self.x)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        return {"x": self.x[i], "y": self.y[i]}


def jitter(batch: dict[str, torch.Tensor], generator: torch.Generator) -> dict[str, torch.Tensor]:
    """Augmentation drawing from the loop's per-step generator."""
    return {**batch, "x": batch["x"] + 0.05 * torch.randn(batch["x"].shape, generator=generator)}


def make_policy(seed: int = 0, sleep: float = 0.0) -> DummyPolicy:
    torch.manual_seed(seed)
    return DummyPolicy(sleep=sleep)


def small_cfg(**kw) -> TrainConfig:
    base = dict(steps=40, batch_size=8, optimizer="adam", lr=1e-2, schedule="cosine", warmup=5,
                grad_clip=1.0, checkpoint_every=10, log_every=5, num_threads=1)
    base.update(kw)
    return TrainConfig(**base)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("out_dir")
    ap.add_argument("--steps", type=int, default=60)
    ap.add_argument("--sleep", type=float, default=0.0)
    ap.add_argument("--optimizer", default="lamb")
    args = ap.parse_args()
    cfg = small_cfg(steps=args.steps, optimizer=args.optimizer, checkpoint_every=7, log_every=3)
    train(make_policy(sleep=args.sleep), DummyDataset(), cfg, args.out_dir, seed=3, augment=jitter, progress=False)


if __name__ == "__main__":
    main()
