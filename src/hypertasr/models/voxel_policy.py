"""GNFactor-style voxel policy (PerAct action head on a learned 3D volume).

    RGB-D -> world points -> voxel grid (B, 10, V, V, V)
          -> 3D UNet encoder -> z_t (B, Cz, V, V, V)
          -> task awareness (identity | HyperTASR 3D adapter) -> z*_t
          -> Perceiver: latents cross-attend to voxel patch tokens (+ proprio, progress)
             and language tokens, self-attention, voxel tokens read back
          -> translation heatmap over V^3 (cross-entropy against the target's trilinear
             split over the 8 voxel centres around it, not PerAct's one-hot voxel) and
             the target's offset inside its voxel (L1),
             rotation 3 x 72 bins, gripper open and ignore-collision (2-way each)
    predict: the position is a local soft-argmax, the heatmap-weighted mean of voxel
             centres plus offsets in a (2r + 1)^3 window around the argmax voxel
             (``DECODE_RADIUS``), not the argmax voxel alone as in PerAct.  The
             trilinear target trains what this decode reads: the softmax whose mean is
             the target (docs/experiments.md, 2026-12-21).
    optional: volumetric renderer distilling RGB + frozen 2D features from z*_t.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from hypertasr.config.model import ModelConfig
from hypertasr.models.layers import MLP, TransformerLayer
from hypertasr.models.policy import PROPRIO_DIM, FrozenBackbone, Policy, ProgressEmbedding, proprio
from hypertasr.models.renderer import VolumeRenderer
from hypertasr.models.rotation import (
    discrete_euler_to_quat,
    num_rotation_bins,
    quat_to_discrete_euler,
)
from hypertasr.models.voxelize import (
    VOXEL_CHANNELS,
    bounds_tensor,
    flat_voxel_index,
    trilinear_voxel_target,
    unflatten_voxel_index,
    voxel_to_world,
    voxelize,
    world_to_voxel,
)

__all__ = ["DECODE_RADIUS", "VoxelEncoder", "VoxelPerceiver", "VoxelPolicy", "local_soft_argmax"]

DECODE_RADIUS = 2
"""Chebyshev radius, in voxels, of ``predict``'s local soft-argmax window; 0 decodes the argmax
voxel alone (PerAct).  On the default profile's held-out validation demos, 2 raised gnfactor's
offline hit rate from 28.5% to 45.0% and gnfactor_hypertasr's from 34.6% to 51.5% (means over 3
training runs; 1: 41.5% and 50.7%, 3: 45.7% and 51.1%, the whole grid: 37.4% and 46.0%;
docs/experiments.md, 2026-12-20 (night)).  The argmax voxel is right in 27-33% of those samples
and a neighbour in 44-47%, so the probability the heatmap puts on the neighbours carries the
sub-voxel position that the per-voxel offsets do not learn."""


def local_soft_argmax(heat: Tensor, positions: Tensor, voxel_size: int, radius: int) -> Tensor:
    """The softmax-weighted mean of ``positions`` over the voxels within Chebyshev ``radius`` of
    each row's argmax voxel (the window is cut at the grid's faces).

    heat (B, V^3) logits and positions (B, V^3, 3), both in ``flat_voxel_index`` order -> (B, 3).
    ``radius`` 0 returns the argmax voxel's position."""
    top = unflatten_voxel_index(heat.argmax(-1), voxel_size)  # (B, 3)
    r = torch.arange(-radius, radius + 1, device=heat.device)
    window = torch.stack(torch.meshgrid(r, r, r, indexing="ij"), dim=-1).reshape(-1, 3)  # (W, 3)
    idx = top[:, None] + window  # (B, W, 3)
    inside = ((idx >= 0) & (idx < voxel_size)).all(-1)
    flat = flat_voxel_index(idx.clamp(0, voxel_size - 1), voxel_size)  # (B, W)
    logits = heat.gather(1, flat).masked_fill(~inside, float("-inf"))
    weights = logits.softmax(-1)
    picked = positions.gather(1, flat[..., None].expand(-1, -1, 3))  # (B, W, 3)
    return torch.einsum("bw,bwc->bc", weights, picked)


class VoxelEncoder(nn.Module):
    """Lightweight 3D UNet trained from scratch (GNFactor's voxel encoder, scaled
    down): (B, 10, V, V, V) -> z_t (B, Cz, V, V, V), V divisible by 4.

    Most compute sits at V/2 and V/4; at full size there is one k3 conv on the 10
    input channels and a 1x1 output conv, because full-size k3 convs dominate
    CPU time."""

    def __init__(self, width: int, out_channels: int) -> None:
        super().__init__()
        w = width
        self.stem = nn.Conv3d(VOXEL_CHANNELS, w, 3, padding=1)
        self.down1 = nn.Conv3d(w, 2 * w, 3, stride=2, padding=1)
        self.down2 = nn.Conv3d(2 * w, 4 * w, 3, stride=2, padding=1)
        self.mid = nn.Conv3d(4 * w, 4 * w, 3, padding=1)
        self.up2 = nn.ConvTranspose3d(4 * w, 2 * w, 2, stride=2)
        self.up1 = nn.ConvTranspose3d(2 * w, w, 2, stride=2)
        self.out = nn.Conv3d(w, out_channels, 1)

    def forward(self, grid: Tensor) -> Tensor:
        act = F.leaky_relu
        s0 = act(self.stem(grid))
        s1 = act(self.down1(s0))
        s2 = act(self.down2(s1))
        h = act(self.mid(s2)) + s2
        h = act(self.up2(h)) + s1
        h = act(self.up1(h)) + s0
        return self.out(h)


class VoxelPerceiver(nn.Module):
    """PerceiverIO over voxel patches and language.

    forward(z (B, Cz, V, V, V), lang (B, L, Dl), lang_mask (B, L), prop (B, PROPRIO_DIM), progress (B,))
      -> voxel features (B, Cd, V, V, V), pooled latents (B, D)
    """

    def __init__(self, cfg: ModelConfig, in_channels: int, out_channels: int) -> None:
        super().__init__()
        d, p = cfg.perceiver_dim, cfg.voxel_patch
        n = (cfg.voxel_size // p) ** 3
        self.patch = nn.Conv3d(in_channels, d, p, stride=p)
        self.pos = nn.Parameter(torch.randn(1, n, d) * 0.02)
        self.lang = nn.Linear(cfg.lang_dim, d)
        self.prop = nn.Linear(PROPRIO_DIM, d)
        self.progress = ProgressEmbedding(cfg.progress_steps, d)
        self.latents = nn.Parameter(torch.randn(1, cfg.perceiver_latents, d) * 0.02)
        self.encode = TransformerLayer(d, cfg.perceiver_heads, cross=True)
        self.layers = nn.ModuleList(
            TransformerLayer(d, cfg.perceiver_heads) for _ in range(cfg.perceiver_layers)
        )
        self.decode = TransformerLayer(d, cfg.perceiver_heads, cross=True)
        self.unpatch = nn.ConvTranspose3d(d, out_channels, p, stride=p)

    def forward(
        self, z: Tensor, lang: Tensor, lang_mask: Tensor, prop: Tensor, progress: Tensor
    ) -> tuple[Tensor, Tensor]:
        b = z.shape[0]
        pz = self.patch(z)  # (B, D, v, v, v)
        grid_shape = pz.shape[2:]
        # (B, n, D) tokens; movedim + flatten is a view for the channels-last volume
        tok = pz.movedim(1, -1).flatten(1, -2) + self.pos + (self.prop(prop) + self.progress(progress))[:, None]
        ctx = torch.cat([tok, self.lang(lang)], dim=1)
        mask = torch.cat([torch.ones(tok.shape[:2], dtype=torch.bool, device=z.device),
                          lang_mask.bool()], dim=1)
        lat = self.encode(self.latents.expand(b, -1, -1), ctx, mask)
        for layer in self.layers:
            lat = layer(lat)
        tok = self.decode(tok, lat)
        vol = tok.unflatten(1, grid_shape).movedim(-1, 1)  # (B, D, v, v, v), channels-last
        return F.leaky_relu(self.unpatch(vol)), lat.mean(1)


class VoxelPolicy(Policy):
    """See the module docstring.  ``awareness`` maps z_t to z*_t (same shape);
    ``renderer`` (with ``backbone``) adds GNFactor's distillation loss.

    Every volume, from the voxel grid to the heads, is kept in the
    channels_last_3d memory format (``voxelize`` returns it, the convs keep it,
    and the reshapes between volumes and tokens are views of it), in the
    baseline and in HyperTASR alike: oneDNN's CPU convolutions are several times
    faster in that format, and the shapes and values are the same."""

    def __init__(
        self,
        cfg: ModelConfig,
        awareness: nn.Module,
        renderer: VolumeRenderer | None = None,
        backbone: FrozenBackbone | None = None,
        decode_radius: int = DECODE_RADIUS,
    ) -> None:
        super().__init__()
        if renderer is not None and backbone is None:
            raise ValueError("distillation needs the frozen 2D backbone for its targets")
        if decode_radius < 0:
            raise ValueError(f"decode_radius must be >= 0, got {decode_radius}")
        self.cfg = cfg
        self.decode_radius = decode_radius
        self.bins = num_rotation_bins(cfg.rotation_resolution_deg)
        cz, cd = cfg.voxel_feature_dim, cfg.voxel_encoder_width
        self.encoder = VoxelEncoder(cfg.voxel_encoder_width, cz)
        self.awareness = awareness
        self.perceiver = VoxelPerceiver(cfg, cz, cd)
        self.fuse = nn.Conv3d(cd + cz, cd, 1)
        self.heatmap = nn.Conv3d(cd, 1, 1)
        self.offset = nn.Conv3d(cd, 3, 1)  # where in its voxel the target lies, in voxel units
        self.head = MLP(2 * cd + cfg.perceiver_dim, cfg.head_hidden, 3 * self.bins + 2 + 2)
        self.renderer = renderer
        self.backbone = backbone

    # -- representation --------------------------------------------------------
    def _z(self, batch: dict[str, Tensor]) -> Tensor:
        grid = voxelize(batch["points"], batch["rgb"], batch["valid"], self.cfg.scene_bounds,
                        self.cfg.voxel_size)
        return self.encoder(grid)

    def representation(self, batch: dict[str, Tensor]) -> Tensor:
        """z*_t (B, Cz, V, V, V)."""
        return self.awareness(self._z(batch), batch)

    def _voxel_len(self, like: Tensor) -> Tensor:
        """(3,) metres: a voxel's side per axis."""
        lo, hi = bounds_tensor(self.cfg.scene_bounds, like)
        return (hi - lo) / self.cfg.voxel_size

    # -- heads -------------------------------------------------------------------
    def _heads(self, batch: dict[str, Tensor], zs: Tensor) -> dict[str, Tensor]:
        u, pooled = self.perceiver(zs, batch["lang_tokens"], batch["lang_mask"], proprio(batch),
                                     batch["progress"])
        u = F.leaky_relu(self.fuse(torch.cat([u, zs], dim=1)))
        heat = self.heatmap(u).flatten(1)  # (B, V^3), voxel order x, y, z
        offset = 0.5 * torch.tanh(self.offset(u)).flatten(2)  # (B, 3, V^3) in (-0.5, 0.5)
        feats = u.movedim(1, -1).flatten(1, -2)  # (B, V^3, Cd), a view of the channels-last u
        # PerAct: max-pooled features plus features pooled by the translation heatmap
        soft = torch.einsum("bnc,bn->bc", feats, heat.softmax(-1))
        out = self.head(torch.cat([feats.amax(1), soft, pooled], dim=-1))
        nb = self.bins
        return {
            "translation": heat,
            "offset": offset,
            "rotation": out[:, : 3 * nb].reshape(-1, 3, nb),
            "open": out[:, 3 * nb: 3 * nb + 2],
            "collision": out[:, 3 * nb + 2:],
        }

    def compute_loss(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        cfg = self.cfg
        zs = self.representation(batch)
        logits = self._heads(batch, zs)
        target_voxel = world_to_voxel(batch["target_pos"], cfg.scene_bounds, cfg.voxel_size)
        trans_t = flat_voxel_index(target_voxel, cfg.voxel_size)
        # the target's place inside its voxel, (-0.5, 0.5) per axis (clamped for targets outside)
        off_t = ((batch["target_pos"] - voxel_to_world(target_voxel, cfg.scene_bounds, cfg.voxel_size))
                 / self._voxel_len(batch["target_pos"])).clamp(-0.5, 0.5)
        off_p = logits["offset"].gather(2, trans_t[:, None, None].expand(-1, 3, 1))[:, :, 0]
        rot_t = quat_to_discrete_euler(batch["target_quat"], cfg.rotation_resolution_deg)
        losses = {
            "translation": F.cross_entropy(logits["translation"],
                                           trilinear_voxel_target(batch["target_pos"], cfg.scene_bounds,
                                                                  cfg.voxel_size)),
            "offset": F.l1_loss(off_p, off_t),
            "rotation": F.cross_entropy(logits["rotation"].flatten(0, 1), rot_t.flatten()) * 3,
            "open": F.cross_entropy(logits["open"], batch["target_open"][:, 0].round().long()),
            "collision": F.cross_entropy(
                logits["collision"], batch["target_ignore_collision"][:, 0].round().long()),
        }
        total = (cfg.translation_weight * losses["translation"]
                 + cfg.offset_weight * losses["offset"]
                 + cfg.rotation_ce_weight * losses["rotation"]
                 + cfg.open_weight * losses["open"]
                 + cfg.collision_weight * losses["collision"])
        if self.renderer is not None and self.backbone is not None:
            with torch.no_grad():  # targets only
                target = self.backbone.features(batch)
            render = self.renderer(zs, batch, target)
            losses.update(render)
            total = total + cfg.distill_weight * (render["render_rgb"] + render["render_feat"])
        losses["total"] = total
        return losses

    @torch.no_grad()
    def predict(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        cfg = self.cfg
        logits = self._heads(batch, self.representation(batch))
        v = cfg.voxel_size
        grid = unflatten_voxel_index(torch.arange(v ** 3, device=logits["translation"].device), v)
        centres = voxel_to_world(grid, cfg.scene_bounds, v)  # (V^3, 3)
        positions = centres + logits["offset"].transpose(1, 2) * self._voxel_len(centres)
        return {
            "position": local_soft_argmax(logits["translation"], positions, v, self.decode_radius),
            "quat": discrete_euler_to_quat(logits["rotation"].argmax(-1),
                                           cfg.rotation_resolution_deg),
            "open": logits["open"].argmax(-1, keepdim=True).float(),
            "ignore_collision": logits["collision"].argmax(-1, keepdim=True).float(),
        }
