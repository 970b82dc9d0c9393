"""Small timing helpers shared by the benchmarks."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def timed(fn: Callable[..., object], *args, **kwargs) -> float:
    """Wall seconds of ``fn(*args, **kwargs)``."""
    t = time.perf_counter()
    fn(*args, **kwargs)
    return time.perf_counter() - t


def median(xs: list[float]) -> float:
    return statistics.median(xs)


def fmt(xs: list[float]) -> str:
    return f"median {median(xs):.3f} s of {len(xs)} ({', '.join(f'{x:.3f}' for x in xs)})"
