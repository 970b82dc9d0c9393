"""Rotation conversions, pure torch, batched over any leading dims.

Conventions (see docs/contracts.md):
- quaternions are wxyz, unit norm, canonicalised to w >= 0;
- Euler angles are extrinsic xyz (scipy's ``"xyz"``, used by PerAct/GNFactor),
  i.e. ``R = Rz(c) @ Ry(b) @ Rx(a)``, in radians unless a name says degrees;
- the 6D representation (Zhou et al., CVPR 2019) is the first two columns of
  the rotation matrix, concatenated: ``(r00, r10, r20, r01, r11, r21)``.

Discretisation follows PerAct/GNFactor: each Euler angle in degrees is shifted
to [0, 360) and rounded to the nearest multiple of the resolution, so a round
trip moves each angle by at most half a bin.
"""

from __future__ import annotations

import torch
from torch import Tensor

from hypertasr.geometry import quat_canonical

__all__ = [
    "quat_to_matrix",
    "matrix_to_quat",
    "quat_to_euler",
    "euler_to_quat",
    "quat_to_discrete_euler",
    "discrete_euler_to_quat",
    "quat_to_rot6d",
    "rot6d_to_matrix",
    "rot6d_to_quat",
    "num_rotation_bins",
    "quat_angle",
]


def num_rotation_bins(resolution_deg: float = 5.0) -> int:
    """Bins per Euler angle: 72 for the PerAct/GNFactor resolution of 5 degrees."""
    bins = 360.0 / resolution_deg
    if abs(bins - round(bins)) > 1e-9:
        raise ValueError(f"360 must be a multiple of resolution_deg, got {resolution_deg}")
    return int(round(bins))


def quat_to_matrix(q: Tensor) -> Tensor:
    """(..., 4) wxyz -> (..., 3, 3)."""
    q = q / q.norm(dim=-1, keepdim=True).clamp_min(1e-12)
    w, x, y, z = q.unbind(-1)
    rows = [
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    ]
    return torch.stack(rows, dim=-1).reshape(*q.shape[:-1], 3, 3)


def matrix_to_quat(m: Tensor) -> Tensor:
    """(..., 3, 3) -> (..., 4) wxyz, canonical.

    Shepperd's method without branches: the four candidate quaternions are each
    computed from a different diagonal combination and the best conditioned one
    (largest |component|) is picked per element, so no Python branching.
    """
    m00, m01, m02 = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    m10, m11, m12 = m[..., 1, 0], m[..., 1, 1], m[..., 1, 2]
    m20, m21, m22 = m[..., 2, 0], m[..., 2, 1], m[..., 2, 2]
    # 4 * component^2 for w, x, y, z
    sq = torch.stack([
        1 + m00 + m11 + m22,
        1 + m00 - m11 - m22,
        1 - m00 + m11 - m22,
        1 - m00 - m11 + m22,
    ], dim=-1).clamp_min(1e-12)
    r = sq.sqrt()  # 2 * |component|
    cand = torch.stack([
        torch.stack([r[..., 0] ** 2, m21 - m12, m02 - m20, m10 - m01], -1) / (2 * r[..., 0:1]),
        torch.stack([m21 - m12, r[..., 1] ** 2, m10 + m01, m02 + m20], -1) / (2 * r[..., 1:2]),
        torch.stack([m02 - m20, m10 + m01, r[..., 2] ** 2, m12 + m21], -1) / (2 * r[..., 2:3]),
        torch.stack([m10 - m01, m20 + m02, m21 + m12, r[..., 3] ** 2], -1) / (2 * r[..., 3:4]),
    ], dim=-2)  # (..., 4 candidates, 4)
    best = sq.argmax(dim=-1)
    q = torch.gather(cand, -2, best[..., None, None].expand(*best.shape, 1, 4)).squeeze(-2)
    return quat_canonical(q)


def quat_to_euler(q: Tensor) -> Tensor:
    """(..., 4) wxyz -> (..., 3) extrinsic xyz Euler angles in radians, each in [-pi, pi]."""
    m = quat_to_matrix(q)
    b = torch.asin((-m[..., 2, 0]).clamp(-1.0, 1.0))
    a = torch.atan2(m[..., 2, 1], m[..., 2, 2])
    c = torch.atan2(m[..., 1, 0], m[..., 0, 0])
    return torch.stack([a, b, c], dim=-1)


def euler_to_quat(e: Tensor) -> Tensor:
    """(..., 3) extrinsic xyz Euler angles in radians -> (..., 4) wxyz canonical."""
    ha, hb, hc = (0.5 * e).unbind(-1)
    ca, sa = ha.cos(), ha.sin()
    cb, sb = hb.cos(), hb.sin()
    cc, sc = hc.cos(), hc.sin()
    # q = qz(c) * qy(b) * qx(a)
    w = cc * cb * ca + sc * sb * sa
    x = cc * cb * sa - sc * sb * ca
    y = cc * sb * ca + sc * cb * sa
    z = sc * cb * ca - cc * sb * sa
    return quat_canonical(torch.stack([w, x, y, z], dim=-1))


def quat_to_discrete_euler(q: Tensor, resolution_deg: float = 5.0) -> Tensor:
    """(..., 4) wxyz -> (..., 3) int64 bin indices in [0, 360 / resolution_deg)."""
    bins = num_rotation_bins(resolution_deg)
    deg = torch.rad2deg(quat_to_euler(q)) + 180.0
    idx = torch.round(deg / resolution_deg).long()
    return torch.remainder(idx, bins)  # 360 deg wraps to bin 0, as in PerAct


def discrete_euler_to_quat(idx: Tensor, resolution_deg: float = 5.0) -> Tensor:
    """(..., 3) int bin indices -> (..., 4) wxyz canonical (bin centres)."""
    deg = idx.to(torch.get_default_dtype()) * resolution_deg - 180.0
    return euler_to_quat(torch.deg2rad(deg))


def quat_to_rot6d(q: Tensor) -> Tensor:
    """(..., 4) wxyz -> (..., 6): first two columns of the rotation matrix."""
    m = quat_to_matrix(q)
    return torch.cat([m[..., :, 0], m[..., :, 1]], dim=-1)


def rot6d_to_matrix(d6: Tensor) -> Tensor:
    """(..., 6) -> (..., 3, 3) by Gram-Schmidt; works for any non-degenerate input."""
    a1, a2 = d6[..., :3], d6[..., 3:]
    b1 = a1 / a1.norm(dim=-1, keepdim=True).clamp_min(1e-8)
    a2 = a2 - (b1 * a2).sum(-1, keepdim=True) * b1
    b2 = a2 / a2.norm(dim=-1, keepdim=True).clamp_min(1e-8)
    b3 = torch.cross(b1, b2, dim=-1)
    return torch.stack([b1, b2, b3], dim=-1)


def rot6d_to_quat(d6: Tensor) -> Tensor:
    """(..., 6) -> (..., 4) wxyz canonical."""
    return matrix_to_quat(rot6d_to_matrix(d6))


def quat_angle(q1: Tensor, q2: Tensor) -> Tensor:
    """Geodesic angle in radians between two quaternions. (..., 4), (..., 4) -> (...)."""
    dot = (quat_canonical(q1) * quat_canonical(q2)).sum(-1).abs().clamp(max=1.0)
    return 2 * torch.acos(dot)

