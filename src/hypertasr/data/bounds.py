"""The workspace box: checking it and testing points against it."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor

DEFAULT_SCENE_BOUNDS: tuple[float, ...] = (-0.7, -0.5, 0.0, 0.3, 0.5, 1.0)
"""Same as ``ModelConfig.scene_bounds`` (a test keeps them equal); kept here so
that ``data`` does not import ``models``."""


def check_bounds(scene_bounds: Sequence[float]) -> tuple[float, ...]:
    """``scene_bounds`` as 6 floats (x_min, y_min, z_min, x_max, y_max, z_max) with min < max."""
    b = tuple(float(x) for x in scene_bounds)
    if len(b) != 6 or not all(b[i] < b[i + 3] for i in range(3)):
        raise ValueError(f"scene_bounds must be (x_min, y_min, z_min, x_max, y_max, z_max) with min < max, "
                         f"got {tuple(scene_bounds)}")
    return b


def inside_bounds(points: Tensor, scene_bounds: Sequence[float]) -> Tensor:
    """points (B, 3, H, W) -> (B, 1, H, W) bool: inside the bounds, inclusive."""
    b = torch.as_tensor(scene_bounds, dtype=points.dtype, device=points.device)
    lo, hi = b[:3].view(1, 3, 1, 1), b[3:].view(1, 3, 1, 1)
    return ((points >= lo) & (points <= hi)).all(dim=1, keepdim=True)
