"""GNFactor-style feature distillation: a small volumetric renderer that
reconstructs, from the voxel volume, the camera's RGB and the frozen 2D
backbone's features at a random subset of pixels.

For each chosen pixel the camera ray is clipped to the scene box (slab test),
``render_samples`` points are placed at the centres of equal segments between
entry and exit, the volume is read there by trilinear ``grid_sample``, and an
MLP of (feature, positional code of the point) gives density, RGB and a
feature vector, alpha-composited front to back (NeRF).  Pixels are drawn only
where the depth is valid, so every ray crosses the box and has a surface.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from hypertasr.models.layers import MLP
from hypertasr.models.voxelize import bounds_tensor

__all__ = ["VolumeRenderer"]

_PE_FREQS = 4


def _positional_code(x: Tensor) -> Tensor:
    """(..., 3) in [-1, 1] -> (..., 3 * 2 * _PE_FREQS) sin/cos features."""
    freqs = 2.0 ** torch.arange(_PE_FREQS, dtype=x.dtype, device=x.device) * torch.pi
    ang = x[..., None] * freqs
    return torch.cat([ang.sin(), ang.cos()], dim=-1).flatten(-2)


class VolumeRenderer(nn.Module):
    """forward(volume (B, C, V, V, V), batch, target_features (B, Cf, h, w))
    -> {"render_rgb": MSE, "render_feat": MSE}."""

    def __init__(
        self,
        volume_channels: int,
        feature_channels: int,
        bounds: Sequence[float],
        n_rays: int = 64,
        n_samples: int = 24,
        hidden: int = 64,
    ) -> None:
        super().__init__()
        self.bounds = tuple(bounds)
        self.n_rays, self.n_samples = n_rays, n_samples
        self.feature_channels = feature_channels
        self.mlp = MLP(volume_channels + 6 * _PE_FREQS, hidden, 1 + 3 + feature_channels, layers=3)

    def _pick_pixels(self, valid: Tensor) -> Tensor:
        """(B, 1, H, W) bool -> (B, n_rays) flat pixel indices, drawn from the
        global torch generator (so a seeded run draws the same pixels)."""
        w = valid.flatten(1).float() + 1e-6  # never all-zero
        return torch.multinomial(w, self.n_rays, replacement=True)

    def rays(self, batch: dict[str, Tensor], pix: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """Flat pixel indices (B, R) -> origin (B, 1, 3), direction (B, R, 3) in world
        with unit camera-z, entry t0 (B, R) and exit t1 (B, R) of the scene box."""
        wdt = batch["rgb"].shape[-1]
        u = (pix % wdt).to(batch["rgb"].dtype) + 0.5
        v = torch.div(pix, wdt, rounding_mode="floor").to(u.dtype) + 0.5
        pix_h = torch.stack([u, v, torch.ones_like(u)], dim=-1)  # (B, R, 3)
        d_cam = pix_h @ torch.linalg.inv(batch["intrinsics"]).transpose(1, 2)
        cam2world = torch.linalg.inv(batch["extrinsics"])
        rot, origin = cam2world[:, :3, :3], cam2world[:, None, :3, 3]
        d = d_cam @ rot.transpose(1, 2)
        lo, hi = bounds_tensor(self.bounds, d)
        safe = torch.where(d.abs() < 1e-9, torch.full_like(d, 1e-9), d)
        ta, tb = (lo - origin) / safe, (hi - origin) / safe
        t0 = torch.minimum(ta, tb).amax(-1).clamp_min(0.0)
        t1 = torch.maximum(ta, tb).amin(-1)
        return origin, d, t0, torch.maximum(t1, t0)

    def forward(
        self, volume: Tensor, batch: dict[str, Tensor], target_features: Tensor
    ) -> dict[str, Tensor]:
        b = volume.shape[0]
        s = self.n_samples
        pix = self._pick_pixels(batch["valid"])
        origin, d, t0, t1 = self.rays(batch, pix)
        frac = (torch.arange(s, dtype=d.dtype, device=d.device) + 0.5) / s
        t = t0[..., None] + (t1 - t0)[..., None] * frac  # (B, R, S)
        pts = origin[:, :, None] + t[..., None] * d[:, :, None]  # (B, R, S, 3)
        lo, hi = bounds_tensor(self.bounds, pts)
        g = 2.0 * (pts - lo) / (hi - lo) - 1.0
        # volume is (B, C, X, Y, Z); grid_sample reads grid[..., 0] along the last
        # axis (Z), so the coordinates go in reversed order.  align_corners=False:
        # -1 and 1 are the outer faces of the box, voxel centres at (i + 0.5) / V.
        feat = F.grid_sample(volume, g.flip(-1)[:, :, :, None], mode="bilinear",
                             padding_mode="zeros", align_corners=False)[..., 0]  # (B, C, R, S)
        feat = feat.permute(0, 2, 3, 1)
        raw = self.mlp(torch.cat([feat, _positional_code(g)], dim=-1))
        sigma = F.softplus(raw[..., 0])
        rgb = torch.sigmoid(raw[..., 1:4])
        f = raw[..., 4:]
        delta = (t1 - t0)[..., None] / s * d.norm(dim=-1, keepdim=True)  # metres per sample
        alpha = 1.0 - torch.exp(-sigma * delta)
        trans = torch.cumprod(torch.cat([torch.ones_like(alpha[..., :1]), 1.0 - alpha[..., :-1] + 1e-10],
                                        dim=-1), dim=-1)
        wts = (alpha * trans)[..., None]  # (B, R, S, 1)
        rgb_hat = (wts * rgb).sum(2)  # (B, R, 3)
        feat_hat = (wts * f).sum(2)  # (B, R, Cf)

        rgb_gt = batch["rgb"].flatten(2).gather(2, pix[:, None].expand(b, 3, -1)).transpose(1, 2)
        hgt, wdt = batch["rgb"].shape[-2:]
        u = (pix % wdt).to(d.dtype) + 0.5
        v = torch.div(pix, wdt, rounding_mode="floor").to(d.dtype) + 0.5
        uv = torch.stack([2 * u / wdt - 1, 2 * v / hgt - 1], dim=-1)[:, :, None]  # (B, R, 1, 2)
        feat_gt = F.grid_sample(target_features, uv, mode="bilinear", align_corners=False)
        feat_gt = feat_gt[..., 0].transpose(1, 2)  # (B, R, Cf)
        return {
            "render_rgb": F.mse_loss(rgb_hat, rgb_gt),
            "render_feat": F.mse_loss(feat_hat, feat_gt),
        }
