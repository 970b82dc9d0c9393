"""Resumable checkpoints of the training loop: model, optimiser, scheduler, RNG states, history.

A checkpoint is ``torch.save``d atomically (temporary file, fsync, rename), so a
kill during a write leaves the previous one intact; only the latest is kept.
"""

from __future__ import annotations

import random
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from hypertasr.io.atomic import atomic_write

CHECKPOINT_FORMAT = 1


def checkpoint_path(ckpt_dir: Path, step: int) -> Path:
    return ckpt_dir / f"step_{step:09d}.pt"


def save_checkpoint(path: Path, state: Mapping[str, Any]) -> None:
    """``torch.save`` ``state`` atomically (temp file + fsync + rename)."""
    atomic_write(path, lambda f: torch.save(dict(state), f))


def latest_checkpoint(ckpt_dir: Path) -> Path | None:
    """The checkpoint with the highest step in ``ckpt_dir`` (temporary files ignored)."""
    ckpt_dir = Path(ckpt_dir)
    if not ckpt_dir.is_dir():
        return None
    found = sorted(p for p in ckpt_dir.glob("step_*.pt") if p.name[5:-3].isdigit())
    return found[-1] if found else None


def rng_state() -> dict[str, Any]:
    kind, keys, pos, has_gauss, cached = np.random.get_state()
    return {"torch": torch.get_rng_state(), "numpy": (kind, torch.from_numpy(keys.astype(np.int64)), pos,
                                                       has_gauss, cached), "python": random.getstate()}


def set_rng_state(state: Mapping[str, Any]) -> None:
    torch.set_rng_state(state["torch"])
    kind, keys, pos, has_gauss, cached = state["numpy"]
    np.random.set_state((kind, keys.numpy().astype(np.uint32), pos, has_gauss, cached))
    py = state["python"]
    random.setstate((py[0], tuple(py[1]), py[2]))
