"""Shared helpers of the model tests and the step-time benchmark: a tiny frozen
backbone and a synthetic batch with consistent camera geometry."""

from __future__ import annotations

import torch
from torch import Tensor, nn

from hypertasr.config.model import ModelConfig


class TinyBackbone(nn.Module):
    """Stand-in for the frozen 2D backbone: (B, 3, H, W) -> (B, C, H/stride, W/stride)."""

    def __init__(self, out_channels: int = 16, stride: int = 4) -> None:
        super().__init__()
        self.out_channels, self.stride = out_channels, stride
        layers: list[nn.Module] = []
        c, s = 3, stride
        while s > 1:
            layers += [nn.Conv2d(c, out_channels, 3, stride=2, padding=1), nn.ReLU()]
            c, s = out_channels, s // 2
        layers.append(nn.Conv2d(c, out_channels, 1))
        self.net = nn.Sequential(*layers)

    def forward(self, x: Tensor) -> Tensor:
        return self.net(x)


def look_at(eye: Tensor, target: Tensor) -> Tensor:
    """World -> camera 4x4 (OpenCV: x right, y down, z forward)."""
    z = target - eye
    z = z / z.norm()
    up = torch.tensor([0.0, 0.0, 1.0])
    x = torch.linalg.cross(z, up)
    x = x / x.norm()
    y = torch.linalg.cross(z, x)
    rot = torch.stack([x, y, z])  # rows: camera axes in world
    ext = torch.eye(4)
    ext[:3, :3] = rot
    ext[:3, 3] = -rot @ eye
    return ext


def synthetic_batch(cfg: ModelConfig, batch_size: int, seed: int = 0, lang_len: int = 6,
                    image_size: int | None = None) -> dict[str, Tensor]:
    """A batch with the contract's keys: a front camera looking at a table plane
    (z = 0.05) with a random box, so depth, points and camera agree."""
    g = torch.Generator().manual_seed(seed)
    b, hw = batch_size, image_size or cfg.image_size
    lo = torch.tensor(cfg.scene_bounds[:3])
    hi = torch.tensor(cfg.scene_bounds[3:])
    centre = (lo + hi) / 2
    eye = centre + torch.tensor([1.0, 0.0, 0.5])
    ext = look_at(eye, centre - torch.tensor([0.0, 0.0, 0.3]))
    f = float(hw)
    k = torch.tensor([[f, 0.0, hw / 2], [0.0, f, hw / 2], [0.0, 0.0, 1.0]])
    # unproject every pixel ray onto the plane z = 0.05 (+ a box bump)
    v, u = torch.meshgrid(torch.arange(hw) + 0.5, torch.arange(hw) + 0.5, indexing="ij")
    d_cam = torch.stack([u, v, torch.ones_like(u)], -1) @ torch.linalg.inv(k).T
    rot_c2w = ext[:3, :3].T
    d = d_cam @ rot_c2w.T  # (H, W, 3) world directions, unit camera-z
    t = (0.05 - eye[2]) / d[..., 2]
    depth = t.expand(b, hw, hw).clone()
    box = torch.rand(b, 2, generator=g) * 0.5 + 0.25
    r0, c0 = (box * hw).long().unbind(-1)
    for i in range(b):  # building test data only
        depth[i, r0[i] - hw // 10: r0[i] + hw // 10, c0[i] - hw // 10: c0[i] + hw // 10] *= 0.95
    pts = eye + depth[..., None] * d  # (B, H, W, 3)
    valid = ((pts >= lo) & (pts <= hi)).all(-1) & (depth > 0)
    pts = torch.where(valid[..., None], pts, torch.zeros(()))
    depth = torch.where(valid, depth, torch.zeros(()))
    quat = torch.randn(b, 4, generator=g)
    quat = quat / quat.norm(dim=-1, keepdim=True)
    quat = torch.where(quat[:, :1] < 0, -quat, quat)
    gq = torch.randn(b, 4, generator=g)
    gq = gq / gq.norm(dim=-1, keepdim=True)
    gq = torch.where(gq[:, :1] < 0, -gq, gq)
    lang_mask = torch.ones(b, lang_len, dtype=torch.bool)
    lang_mask[:, lang_len // 2 + 1:] = torch.rand(b, 1, generator=g) > 0.5
    return {
        "rgb": torch.rand(b, 3, hw, hw, generator=g),
        "depth": depth[:, None],
        "points": pts.permute(0, 3, 1, 2).contiguous(),
        "valid": valid[:, None],
        "intrinsics": k.expand(b, 3, 3).clone(),
        "extrinsics": ext.expand(b, 4, 4).clone(),
        "gripper_pose": torch.cat([lo + (hi - lo) * torch.rand(b, 3, generator=g), gq], -1),
        "gripper_open": (torch.rand(b, 1, generator=g) > 0.5).float(),
        "lang_tokens": torch.randn(b, lang_len, cfg.lang_dim, generator=g),
        "lang_mask": lang_mask,
        "lang_emb": torch.nn.functional.normalize(torch.randn(b, cfg.lang_dim, generator=g), dim=-1),
        "psi": torch.randn(b, cfg.psi_dim, generator=g),
        "target_pos": lo + (hi - lo) * torch.rand(b, 3, generator=g),
        "target_quat": quat,
        "target_open": (torch.rand(b, 1, generator=g) > 0.5).float(),
        "target_ignore_collision": (torch.rand(b, 1, generator=g) > 0.5).float(),
        "task_index": torch.randint(0, 10, (b,), generator=g),
        "progress": torch.randint(0, 40, (b,), generator=g),
    }
