"""Seeds from params to every random draw: named streams, the same on every machine and Python.

``step_seed(seed, step, stream)`` hashes its arguments (sha256), so each stream
("order", "augment", "global", "vae-init", ...) gets its own seed per step
without any state carried from step to step; that is what makes training
resumable bit for bit (``hypertasr.train.loop``).
"""

from __future__ import annotations

import contextlib
import hashlib
import random
from collections.abc import Iterator

import numpy as np
import torch


def step_seed(seed: int, step: int, stream: str) -> int:
    """A 63-bit seed from ``(seed, step, stream)``; the same on every machine and Python."""
    digest = hashlib.sha256(f"hypertasr:{stream}:{seed}:{step}".encode()).digest()
    return int.from_bytes(digest[:8], "little") & ((1 << 63) - 1)


def make_generator(seed: int, step: int, stream: str) -> torch.Generator:
    """A CPU ``torch.Generator`` seeded from ``(seed, step, stream)``."""
    g = torch.Generator()
    g.manual_seed(step_seed(seed, step, stream))
    return g


@contextlib.contextmanager
def seeded(seed: int, stream: str) -> Iterator[None]:
    """Run a block (e.g. building a model) under torch's RNG seeded from ``(seed, stream)``.

    The caller's global RNG state is restored afterwards.
    """
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(step_seed(seed, 0, stream))
        yield


def seed_globals(seed: int, step: int, stream: str = "global") -> None:
    """Reseed torch, numpy and Python global RNGs for step ``step`` (a data-parallel rank other
    than 0 passes its own ``stream``)."""
    s = step_seed(seed, step, stream)
    torch.manual_seed(s)
    np.random.seed(s % (1 << 32))
    random.seed(s)
