"""Training configuration: one frozen dataclass shared by every variant and encoder stage.

It sits at ``train`` in params, inside ``progress_encoder`` and ``backbone`` as
their ``train``, and is merged with ``variants.<name>`` overrides; ``validate(key)``
names whichever of those keys holds the bad value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hypertasr.config.schema import checker

OPTIMIZERS = ("adam", "adamw", "lamb")
SCHEDULES = ("constant", "cosine")
SAMPLINGS = ("uniform", "task_balanced")


@dataclass(frozen=True)
class TrainConfig:
    steps: int = 1000
    """Number of optimiser steps (the paper: 200k for GNFactor, 800k for 3DDA)."""
    batch_size: int = 8
    """Samples per step (the paper: 1 for GNFactor, 240 for 3DDA)."""
    optimizer: str = "adam"
    """One of adam, adamw, lamb (the paper: LAMB for GNFactor, Adam for 3DDA)."""
    lr: float = 1e-4
    """Peak learning rate (the paper: 5e-4 with LAMB, 1e-4 with Adam)."""
    weight_decay: float = 0.0
    """L2 penalty (adam), decoupled decay (adamw) or the LAMB decay term."""
    schedule: str = "constant"
    """LR schedule after warmup: constant, or cosine decay to 0 at the last step."""
    warmup: int = 0
    """Linear warmup steps (the LR ramps from lr/warmup to lr)."""
    grad_clip: float = 0.0
    """Max global gradient L2 norm; 0 disables clipping."""
    checkpoint_every: int = 1000
    """Write a resumable checkpoint every this many steps (and always at the end)."""
    log_every: int = 50
    """Log the mean of each loss component over this many steps to dvclive."""
    num_threads: int = 1
    """torch.set_num_threads during training; results change with it, so it is pinned."""
    world_size: int = 1
    """Data-parallel processes (torchrun, DDP: gloo on CPU, NCCL on CUDA); each takes
    batch_size / world_size samples of every step's batch.  It changes the bytes (reduction order)."""
    sampling: str = "uniform"
    """uniform: every sample once per epoch; task_balanced: every task as often as every other
    (the batch slots cycle through the tasks), so long tasks do not take most of the updates."""

    def validate(self, key: str = "train") -> None:
        _check = checker(key)
        for name in ("steps", "batch_size", "warmup", "checkpoint_every", "log_every", "num_threads",
                     "world_size"):
            v = getattr(self, name)
            _check(isinstance(v, int) and not isinstance(v, bool), name, f"must be an integer, got {v!r}")
        for name in ("lr", "weight_decay", "grad_clip"):
            v = getattr(self, name)
            _check(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v), name,
                   f"must be a finite number, got {v!r}")
        _check(self.steps >= 1, "steps", f"must be >= 1, got {self.steps}")
        _check(self.batch_size >= 1, "batch_size", f"must be >= 1, got {self.batch_size}")
        _check(self.optimizer in OPTIMIZERS, "optimizer",
               f"unknown optimizer '{self.optimizer}'; known: {', '.join(OPTIMIZERS)}")
        _check(0 < self.lr <= 1, "lr", f"must be in (0, 1], got {self.lr}")
        _check(self.weight_decay >= 0, "weight_decay", f"must be >= 0, got {self.weight_decay}")
        _check(self.schedule in SCHEDULES, "schedule",
               f"unknown schedule '{self.schedule}'; known: {', '.join(SCHEDULES)}")
        _check(0 <= self.warmup < self.steps, "warmup", f"must be in [0, steps={self.steps}), got {self.warmup}")
        _check(self.grad_clip >= 0, "grad_clip", f"must be >= 0 (0 disables), got {self.grad_clip}")
        _check(self.checkpoint_every >= 1, "checkpoint_every", f"must be >= 1, got {self.checkpoint_every}")
        _check(self.log_every >= 1, "log_every", f"must be >= 1, got {self.log_every}")
        _check(1 <= self.num_threads <= 64, "num_threads", f"must be in [1, 64], got {self.num_threads}")
        _check(1 <= self.world_size <= 64, "world_size", f"must be in [1, 64], got {self.world_size}")
        _check(self.batch_size % self.world_size == 0, "batch_size",
               f"must be a multiple of world_size={self.world_size}, got {self.batch_size}")
        _check(self.sampling in SAMPLINGS, "sampling",
               f"unknown sampling '{self.sampling}'; known: {', '.join(SAMPLINGS)}")
