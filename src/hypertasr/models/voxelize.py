"""World-frame point cloud -> dense voxel grid (PerAct/GNFactor input), and index helpers.

Layout: a grid is ``(B, C, V, V, V)`` indexed ``[b, c, i, j, k]`` with ``i`` along
world x, ``j`` along y and ``k`` along z.  Voxel ``(i, j, k)`` covers
``[min + i * size, min + (i + 1) * size)`` per axis, with ``size = (max - min) / V``
(anisotropic when the bounds are not a cube).  Points outside the bounds are
dropped; a point exactly on the upper bound goes to the last voxel.

The 10 channels (as PerAct's ``VoxelGrid``):
  0-2  mean RGB of the points in the voxel (0 when empty)
  3-5  mean world xyz of the points in the voxel, metres (0 when empty)
  6    occupancy (1 if any point)
  7-9  normalised voxel index ``i / (V - 1)`` etc., present in every voxel, so
       convolutions know where they are.

RGB stays differentiable (``index_add`` backward is a gather), which the
saliency maps need: the gradient of the representation with respect to the image.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor

__all__ = [
    "VOXEL_CHANNELS",
    "bounds_tensor",
    "world_to_voxel",
    "voxel_to_world",
    "flat_voxel_index",
    "unflatten_voxel_index",
    "trilinear_voxel_target",
    "voxelize",
]

VOXEL_CHANNELS = 10


def bounds_tensor(bounds: Sequence[float], like: Tensor) -> tuple[Tensor, Tensor]:
    """Scene bounds ``(x_min, y_min, z_min, x_max, y_max, z_max)`` -> (lo (3,), hi (3,))."""
    b = torch.as_tensor(tuple(bounds), dtype=like.dtype, device=like.device)
    return b[:3], b[3:]


def world_to_voxel(pos: Tensor, bounds: Sequence[float], voxel_size: int) -> Tensor:
    """(..., 3) metres -> (..., 3) int64 voxel index, clamped into the grid.

    Clamping (rather than rejecting) is what translation targets need: a target a
    hair outside the workspace still gets the nearest voxel as its label.
    """
    lo, hi = bounds_tensor(bounds, pos)
    idx = torch.floor((pos - lo) / (hi - lo) * voxel_size).long()
    return idx.clamp(0, voxel_size - 1)


def voxel_to_world(idx: Tensor, bounds: Sequence[float], voxel_size: int) -> Tensor:
    """(..., 3) int voxel index -> (..., 3) metres of the voxel centre."""
    lo, hi = bounds_tensor(bounds, torch.empty(0))
    lo, hi = lo.to(idx.device), hi.to(idx.device)
    return lo + (idx.to(lo.dtype) + 0.5) * (hi - lo) / voxel_size


def flat_voxel_index(idx: Tensor, voxel_size: int) -> Tensor:
    """(..., 3) -> (...) index into a flattened ``V^3`` grid (row-major i, j, k)."""
    v = voxel_size
    return (idx[..., 0] * v + idx[..., 1]) * v + idx[..., 2]


def unflatten_voxel_index(flat: Tensor, voxel_size: int) -> Tensor:
    """(...) -> (..., 3), inverse of :func:`flat_voxel_index`."""
    v = voxel_size
    return torch.stack([flat // (v * v), (flat // v) % v, flat % v], dim=-1)


def trilinear_voxel_target(pos: Tensor, bounds: Sequence[float], voxel_size: int) -> Tensor:
    """(B, 3) metres -> (B, V^3) weights of the 8 voxel centres around each position (trilinear,
    summing to 1, in :func:`flat_voxel_index` order), so that the weighted mean of the voxel
    centres is the position itself.  A position beyond the outermost centres on an axis is
    clamped to them there (all of that axis's weight on the last voxel)."""
    v = voxel_size
    if v < 2:
        raise ValueError(f"a trilinear target needs voxel_size >= 2, got {v}")
    lo, hi = bounds_tensor(bounds, pos)
    c = ((pos - lo) / (hi - lo) * v - 0.5).clamp(0, v - 1)  # voxel centres at integer coordinates
    i0 = torch.floor(c).long().clamp(max=v - 2)
    frac = c - i0
    corners = torch.tensor([[dx, dy, dz] for dx in (0, 1) for dy in (0, 1) for dz in (0, 1)],
                           device=pos.device)  # (8, 3)
    weights = torch.where(corners.bool(), frac[:, None], 1 - frac[:, None]).prod(-1)  # (B, 8)
    out = pos.new_zeros(pos.shape[0], v ** 3)
    return out.scatter_add_(1, flat_voxel_index(i0[:, None] + corners, v), weights)


def voxelize(
    points: Tensor,
    rgb: Tensor,
    valid: Tensor,
    bounds: Sequence[float],
    voxel_size: int,
) -> Tensor:
    """Scatter a point cloud into a ``(B, 10, V, V, V)`` grid.

    Args:
        points: (B, 3, H, W) or (B, 3, N) world xyz.
        rgb: same shape as ``points``, colours in [0, 1].
        valid: (B, 1, H, W) or (B, 1, N) bool; invalid points are ignored.
        bounds: scene bounds (x_min, y_min, z_min, x_max, y_max, z_max).
        voxel_size: V.

    Returns:
        (B, 10, V, V, V) float grid (channels in the module docstring).
    """
    b = points.shape[0]
    v = voxel_size
    pts = points.reshape(b, 3, -1).transpose(1, 2)  # (B, N, 3)
    col = rgb.reshape(b, 3, -1).transpose(1, 2)
    ok = valid.reshape(b, -1).bool()
    lo, hi = bounds_tensor(bounds, pts)
    inside = ((pts >= lo) & (pts <= hi)).all(-1) & ok  # (B, N)
    idx = world_to_voxel(pts.detach(), bounds, v)
    batch_off = torch.arange(b, device=pts.device)[:, None] * v**3
    flat = (flat_voxel_index(idx, v) + batch_off).reshape(-1)  # (B*N,)
    w = inside.to(pts.dtype)[..., None]  # (B, N, 1)
    # Zero weight (not boolean indexing) keeps the shapes static; invalid
    # points may hold any value, so zero them before multiplying to avoid NaN.
    src = torch.cat([col * w, torch.where(w > 0, pts, 0.0) * w, w], dim=-1).reshape(-1, 7)
    # index_add_ over dim 0 accumulates in a fixed order on CPU: deterministic.
    acc = torch.zeros(b * v**3, 7, dtype=pts.dtype, device=pts.device).index_add(0, flat, src)
    acc = acc.reshape(b, v, v, v, 7)
    count = acc[..., 6:7]
    mean = acc[..., :6] / count.clamp_min(1.0)
    occ = (count > 0).to(pts.dtype)
    ar = torch.arange(v, dtype=pts.dtype, device=pts.device) / max(v - 1, 1)
    gi, gj, gk = torch.meshgrid(ar, ar, ar, indexing="ij")
    coords = torch.stack([gi, gj, gk], dim=-1).expand(b, v, v, v, 3)
    grid = torch.cat([mean, occ, coords], dim=-1)  # (B, V, V, V, 10)
    # (B, 10, V, V, V) in channels_last_3d memory format: the permute is a view of
    # the channels-innermost buffer built above.  oneDNN's 3D convolutions ran 1.1
    # to 6x faster in that format on the 2-core CPU (fwd + bwd of this model's conv
    # shapes, measured once by hand), and every conv keeps the format of its input.
    return grid.permute(0, 4, 1, 2, 3).contiguous(memory_format=torch.channels_last_3d)
