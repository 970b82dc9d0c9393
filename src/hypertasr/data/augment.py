"""Scene augmentation for training: the whole scene moves, and everything that sees it with it.

:func:`augment_scene` turns each sample's scene about the vertical axis through the workspace
centre (``augment_yaw``) and then shifts it (``augment_translation``), as PerAct and RVT do.
Points, the camera (extrinsics), the gripper's pose (proprio) and the target keypose move
together, so every pixel's ray, depth and colour stay consistent and nothing but the scene's
placement changes; rgb and psi are untouched.  The draws come from the loop's per-step
generator alone, so a seed fixes the result.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import Tensor

from hypertasr.data.bounds import DEFAULT_SCENE_BOUNDS, check_bounds, inside_bounds
from hypertasr.geometry import quat_canonical, quat_multiply


def augment_scene(batch: dict[str, Tensor], generator: torch.Generator, max_shift: float | Sequence[float],
                  max_yaw_deg: float = 0.0, scene_bounds: Sequence[float] = DEFAULT_SCENE_BOUNDS) -> dict[str, Tensor]:
    """A random turn (up to ``max_yaw_deg``; 0 draws nothing) then a random shift (up to
    ``max_shift``) of each sample's scene."""
    if max_yaw_deg:
        batch = augment_yaw(batch, generator, max_yaw_deg, scene_bounds)
    return augment_translation(batch, generator, max_shift, scene_bounds)


def _rot_z(theta: Tensor) -> Tensor:
    """(B,) radians -> (B, 3, 3) rotation about z."""
    c, s = torch.cos(theta), torch.sin(theta)
    z, o = torch.zeros_like(theta), torch.ones_like(theta)
    return torch.stack([torch.stack([c, -s, z], -1), torch.stack([s, c, z], -1), torch.stack([z, z, o], -1)], -2)


def augment_yaw(batch: dict[str, Tensor], generator: torch.Generator, max_yaw_deg: float,
                scene_bounds: Sequence[float] = DEFAULT_SCENE_BOUNDS) -> dict[str, Tensor]:
    """Turn each sample's scene by an angle drawn uniformly from ``[-max_yaw_deg, max_yaw_deg]``
    about the vertical axis through the centre of ``scene_bounds``.

    ``points``, ``gripper_pose`` and ``target_pos``/``target_quat`` turn with it (orientations
    are composed with the turn and canonicalised to w >= 0); the camera turns with the scene
    (``extrinsics`` becomes ``E @ A^-1`` for the scene's transform ``A``).  A sample whose
    target or gripper would leave the bounds is not turned; points that leave them become
    invalid.  Returns a new dict; the input tensors are not modified.
    """
    if not 0 <= max_yaw_deg <= 180:
        raise ValueError(f"max_yaw_deg must be in [0, 180], got {max_yaw_deg}")
    bounds = check_bounds(scene_bounds)
    pts = batch["points"]
    b, dev, dt = pts.shape[0], pts.device, pts.dtype
    u = torch.rand(b, generator=generator, dtype=torch.float32)
    theta = (2 * u - 1) * math.radians(max_yaw_deg)
    centre = torch.tensor([(bounds[0] + bounds[3]) / 2, (bounds[1] + bounds[4]) / 2, 0.0])

    def turn(p: Tensor, r: Tensor) -> Tensor:  # (B, 3) positions
        return torch.einsum("bij,bj->bi", r, p - centre) + centre

    target = batch["target_pos"].detach().float().cpu()
    grip_pos = batch["gripper_pose"][:, :3].detach().float().cpu()
    r = _rot_z(theta)
    lo, hi = torch.tensor(bounds[:3]), torch.tensor(bounds[3:])
    ok = torch.ones(b, dtype=torch.bool)
    for p in (turn(target, r), turn(grip_pos, r)):
        ok &= ((p >= lo) & (p <= hi)).all(-1)
    theta = torch.where(ok, theta, torch.zeros(()))
    r = _rot_z(theta)

    out = dict(batch)
    r_dev, c_dev = r.to(device=dev, dtype=dt), centre.to(device=dev, dtype=dt)
    moved = torch.einsum("bij,bjhw->bihw", r_dev, pts - c_dev.view(1, 3, 1, 1)) + c_dev.view(1, 3, 1, 1)
    valid = batch["valid"] & inside_bounds(moved, bounds)
    out["valid"] = valid
    out["points"] = torch.where(valid, moved, torch.zeros((), dtype=dt, device=dev))
    out["depth"] = torch.where(valid, batch["depth"], torch.zeros((), dtype=batch["depth"].dtype, device=dev))
    half = theta / 2
    q_turn = torch.stack([torch.cos(half), torch.zeros_like(half), torch.zeros_like(half), torch.sin(half)], -1)
    out["target_pos"] = turn(target, r).to(batch["target_pos"].dtype).to(dev)
    out["target_quat"] = quat_canonical(quat_multiply(q_turn.to(batch["target_quat"]), batch["target_quat"]),
                                        normalize=False)
    grip = batch["gripper_pose"].clone()
    grip[:, :3] = turn(grip_pos, r).to(grip.dtype).to(dev)
    grip[:, 3:] = quat_canonical(quat_multiply(q_turn.to(grip), batch["gripper_pose"][:, 3:]), normalize=False)
    out["gripper_pose"] = grip
    ext = batch["extrinsics"]
    inv = torch.eye(4, dtype=ext.dtype, device=dev).repeat(b, 1, 1)
    rt = r.transpose(1, 2).to(device=dev, dtype=ext.dtype)
    inv[:, :3, :3] = rt
    inv[:, :3, 3] = centre.to(device=dev, dtype=ext.dtype) - torch.einsum("bij,j->bi", rt, centre.to(rt))
    out["extrinsics"] = ext @ inv
    return out


def augment_translation(
    batch: dict[str, Tensor],
    generator: torch.Generator,
    max_shift: float | Sequence[float],
    scene_bounds: Sequence[float] = DEFAULT_SCENE_BOUNDS,
) -> dict[str, Tensor]:
    """Translate each sample's scene by a random offset (PerAct/GNFactor augmentation).

    A per-sample offset ``t`` (B, 3) is drawn uniformly from ``[-max_shift, max_shift]``
    per axis (a float, or one value per x, y, z; 0 switches an axis off), narrowed so
    that the target position stays inside ``scene_bounds`` (PerAct resamples until it
    does; on an axis where no offset can keep it inside, that axis is not shifted).
    ``points``, ``gripper_pose[:, :3]`` and ``target_pos`` move by ``t``; the camera
    moves with the scene (``extrinsics`` becomes ``E @ T(-t)``), so depth, rgb and
    every ray stay consistent.  Points pushed out of the bounds become invalid (their
    points and depth are zeroed).  Rotations, rgb and psi do not change.  The random
    draws come from ``generator`` alone (on the CPU), so a seed fixes the result.
    Returns a new dict; the input tensors are not modified.
    """
    bounds = check_bounds(scene_bounds)
    pts = batch["points"]
    b, dev, dt = pts.shape[0], pts.device, pts.dtype
    m = torch.as_tensor(max_shift, dtype=torch.float32).flatten()
    if m.numel() == 1:
        m = m.expand(3)
    if m.numel() != 3 or bool((m < 0).any()):
        raise ValueError(f"max_shift must be a non-negative float or 3 values (x, y, z), got {max_shift!r}")
    u = torch.rand(b, 3, generator=generator, dtype=torch.float32)
    lo = torch.tensor(bounds[:3], dtype=torch.float32)
    hi = torch.tensor(bounds[3:], dtype=torch.float32)
    target = batch["target_pos"].detach().float().cpu()
    a = torch.maximum(-m, lo - target)
    c = torch.minimum(m, hi - target)
    shift = torch.where(a <= c, a + u * (c - a), torch.zeros(()))  # (B, 3)
    shift = shift.to(device=dev, dtype=dt)

    out = dict(batch)
    moved = pts + shift[:, :, None, None]
    valid = batch["valid"] & inside_bounds(moved, bounds)
    out["valid"] = valid
    out["points"] = torch.where(valid, moved, torch.zeros((), dtype=dt, device=dev))
    out["depth"] = torch.where(valid, batch["depth"], torch.zeros((), dtype=batch["depth"].dtype, device=dev))
    out["target_pos"] = batch["target_pos"] + shift.to(batch["target_pos"].dtype)
    grip = batch["gripper_pose"].clone()
    grip[:, :3] = grip[:, :3] + shift.to(grip.dtype)
    out["gripper_pose"] = grip
    inv_t = torch.eye(4, dtype=batch["extrinsics"].dtype, device=dev).repeat(b, 1, 1)
    inv_t[:, :3, 3] = -shift.to(inv_t.dtype)
    out["extrinsics"] = batch["extrinsics"] @ inv_t
    return out
