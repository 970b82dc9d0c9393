"""Pose and camera geometry (numpy; quaternion canonicalisation also for torch).

Quaternion convention: **wxyz** (SAPIEN / ManiSkill), unit norm, canonicalised
to w >= 0 so that q and -q (the same rotation) map to one label.
"""

from __future__ import annotations

from typing import TypeVar

import numpy as np
import torch

Q = TypeVar("Q", np.ndarray, torch.Tensor)


def quat_canonical(q: Q, normalize: bool = True) -> Q:
    """(..., 4) wxyz -> w >= 0 (q and -q are the same rotation), unit norm if ``normalize``.

    The one canonicalisation of the project, for numpy (computed in float64) and torch
    (in the tensor's dtype, norm clamped at 1e-12) alike.
    """
    if isinstance(q, torch.Tensor):
        if normalize:
            q = q / q.norm(dim=-1, keepdim=True).clamp_min(1e-12)
        return torch.where(q[..., :1] < 0, -q, q)
    q = np.asarray(q, dtype=np.float64)
    if normalize:
        q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(..., 4) wxyz -> (..., 3, 3) rotation matrix."""
    w, x, y, z = np.moveaxis(quat_canonical(q), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrix -> (..., 4) wxyz with w >= 0 (Shepperd's method)."""
    m = np.asarray(m, dtype=np.float64)
    batch = m.shape[:-2]
    m = m.reshape(-1, 3, 3)
    out = np.empty((m.shape[0], 4))
    for i, r in enumerate(m):
        tr = np.trace(r)
        if tr > 0:
            s = 2.0 * np.sqrt(tr + 1.0)
            out[i] = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
        else:
            k = int(np.argmax(np.diag(r)))
            a, b, c = k, (k + 1) % 3, (k + 2) % 3
            s = 2.0 * np.sqrt(1.0 + r[a, a] - r[b, b] - r[c, c])
            q = np.empty(4)
            q[0] = (r[c, b] - r[b, c]) / s
            q[1 + a] = 0.25 * s
            q[1 + b] = (r[b, a] + r[a, b]) / s
            q[1 + c] = (r[c, a] + r[a, c]) / s
            out[i] = q
    return quat_canonical(out).reshape(*batch, 4)


def quat_multiply(a: Q, b: Q) -> Q:
    """Hamilton product a * b of (..., 4) wxyz quaternions: numpy (in float64) or torch (in the
    tensors' dtype)."""
    if isinstance(a, torch.Tensor):
        aw, ax, ay, az = a.unbind(-1)
        bw, bx, by, bz = b.unbind(-1)
        stack = torch.stack
    else:
        aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=np.float64), -1, 0)
        bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=np.float64), -1, 0)
        stack = np.stack
    return stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        -1,
    )


def quat_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle (radians) between two (..., 4) quaternions."""
    d = np.abs(np.sum(quat_canonical(a) * quat_canonical(b), axis=-1))
    return 2.0 * np.arccos(np.clip(d, -1.0, 1.0))


def pose_to_matrix(pose: np.ndarray) -> np.ndarray:
    """(..., 7) xyz + wxyz -> (..., 4, 4) homogeneous transform."""
    pose = np.asarray(pose, dtype=np.float64)
    out = np.zeros((*pose.shape[:-1], 4, 4))
    out[..., :3, :3] = quat_to_matrix(pose[..., 3:])
    out[..., :3, 3] = pose[..., :3]
    out[..., 3, 3] = 1.0
    return out


def matrix_to_pose(m: np.ndarray) -> np.ndarray:
    """(..., 4, 4) -> (..., 7) xyz + wxyz."""
    m = np.asarray(m, dtype=np.float64)
    return np.concatenate([m[..., :3, 3], matrix_to_quat(m[..., :3, :3])], -1)


def depth_to_world(depth: np.ndarray, intrinsics: np.ndarray, extrinsics: np.ndarray) -> np.ndarray:
    """Back-project a depth map to world-frame points.

    depth: (H, W) metres (0 = invalid); intrinsics: (3, 3) OpenCV K; extrinsics:
    (3, 4) or (4, 4) world -> camera (OpenCV: x right, y down, z forward).
    Pixel (u, v) covers [u, u+1) x [v, v+1) and its centre is (u + 0.5, v + 0.5), as in
    SAPIEN's ``intrinsic_cv`` (cx = W / 2); checked against SAPIEN's rendered positions.
    Returns (H, W, 3) float32, zeros where depth is invalid.
    """
    h, w = depth.shape
    v, u = np.meshgrid(np.arange(h, dtype=np.float64), np.arange(w, dtype=np.float64), indexing="ij")
    z = depth.astype(np.float64)
    x = (u + 0.5 - intrinsics[0, 2]) * z / intrinsics[0, 0]
    y = (v + 0.5 - intrinsics[1, 2]) * z / intrinsics[1, 1]
    cam = np.stack([x, y, z], -1)
    ext = np.eye(4)
    ext[: extrinsics.shape[0], :] = extrinsics
    cam2world = np.linalg.inv(ext)
    world = cam @ cam2world[:3, :3].T + cam2world[:3, 3]
    world[z <= 0] = 0.0
    return world.astype(np.float32)


def project(points: np.ndarray, intrinsics: np.ndarray, extrinsics: np.ndarray) -> np.ndarray:
    """World points (N, 3) -> continuous image coordinates (N, 2) as (u, v); pixel = floor."""
    ext = np.eye(4)
    ext[: extrinsics.shape[0], :] = extrinsics
    cam = points @ ext[:3, :3].T + ext[:3, 3]
    uv = cam[:, :2] / cam[:, 2:3]
    return uv * np.diag(intrinsics)[:2] + intrinsics[:2, 2]
