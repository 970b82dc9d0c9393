"""Act3D's ghost points: a fixed grid of candidate positions over the workspace.

The point-cloud policy's pointer (``pc_position`` "ghost") chooses among the scene tokens and
these points.  Scene tokens exist only where the single view sees a surface; a keypose in the
air (a carry above a goal) or one the arm hides is 8-10 cm from the nearest token
(docs/experiments.md), and a grid cell's half-diagonal is the most a ghost point can be off.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor

__all__ = ["GHOST_PER_AXIS", "ghost_grid"]

GHOST_PER_AXIS = 12
"""Ghost points per axis: 1728 over the default 0.66 m workspace, 5.5 cm apart (at most 4.8 cm
from any point inside it, 2.8 cm on average); the pointer's offset covers the rest."""


def ghost_grid(bounds: Sequence[float], per_axis: int = GHOST_PER_AXIS) -> Tensor:
    """Cell centres of a ``per_axis``^3 grid over (x_min, y_min, z_min, x_max, y_max, z_max):
    (per_axis^3, 3) float32, x slowest."""
    lo, hi = torch.tensor(bounds[:3], dtype=torch.float64), torch.tensor(bounds[3:], dtype=torch.float64)
    t = (torch.arange(per_axis, dtype=torch.float64) + 0.5) / per_axis
    axes = [lo[i] + t * (hi[i] - lo[i]) for i in range(3)]
    return torch.stack(torch.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3).float()
