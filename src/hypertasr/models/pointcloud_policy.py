"""3D-Diffuser-Actor-style point-cloud policy.

    rgb -> frozen 2D backbone -> z_t (B, C, h, w)
        -> task awareness (identity | HyperTASR 2D adapter | condition
           cross-attention), before lifting -> z*_t (B, C, h, w)
        -> lift: one token per feature pixel, at the mean world xyz of the valid
           points under it -> scene tokens (B, h*w, D) + a gripper token
        -> scene layers: self-attention with 3D rotary relative positions and
           cross-attention to the language tokens
        -> denoiser over one action token [position relative to the current gripper
           (ModelConfig.pc_position; scaled so the workspace spans 2), 6D rotation],
           conditioned on the timestep, the current gripper pose and the keypose
           index (progress), attending to the scene (relative positions,
           the query sits at the noisy position) and the language
        -> noise prediction (epsilon, as 3DDA) or clean-action prediction
           ("sample", ModelConfig.diffusion_prediction) for position and
           rotation, L1 losses weighted 30:20 (paper Table 7); gripper open and ignore-collision
           from a separate head (a learned query at the gripper), BCE.
        -> pc_position "pointer": the clean position is the attention-weighted mean of
           the scene tokens' positions (the gripper's among them; with pointer_radius, of those
           near the top-scoring token only) plus a regressed offset,
           and a cross-entropy pulls the weights towards the tokens nearest the target
           (Act3D's choice among points, as one soft step): positions are found where the
           scene is, not regressed across the workspace.
        -> pc_token_pool k > 1, coarse to fine: the feature map and the lifted points are
           average-pooled by k before the scene layers, so the self-attention and the denoiser
           see k^2 times fewer tokens; the pointer chooses among the full-resolution tokens
           (each its projected feature plus its coarse token's output), and the refine query,
           which reads the offset and the rotation, attends to them from the anchor.
        -> pc_position "ghost": the pointer's candidates are the scene tokens and Act3D's ghost
           points, a fixed grid over the workspace whose features come from relative attention to
           the scene tokens (and the language): a target in the air, or one the view hides under
           the arm, has a candidate within half a grid cell, not only the surface 8-10 cm away.

``predict`` runs ``cfg.sampling_steps`` deterministic DDIM steps from noise
drawn with torch's global generator, so it is reproducible given the seed.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from hypertasr.config.model import POINTERS, ModelConfig
from hypertasr.models.diffusion import NoiseSchedule, ddim_timesteps
from hypertasr.models.ghost import ghost_grid
from hypertasr.models.layers import MLP, TransformerLayer, sinusoidal_embedding
from hypertasr.models.policy import FrozenBackbone, Policy, ProgressEmbedding
from hypertasr.models.rotation import quat_to_rot6d, rot6d_to_quat
from hypertasr.models.voxelize import bounds_tensor

__all__ = ["PointCloudPolicy", "lift_points"]

ACTION_DIM = 9  # position 3 + rotation 6


def lift_points(points: Tensor, valid: Tensor, size: tuple[int, int]) -> tuple[Tensor, Tensor]:
    """Points map (B, 3, H, W) + valid (B, 1, H, W) -> mean valid xyz per feature
    pixel (B, h*w, 3) and whether it has any valid point (B, h*w)."""
    v = valid.to(points.dtype)
    s = F.adaptive_avg_pool2d(points * v, size)
    n = F.adaptive_avg_pool2d(v, size)
    xyz = (s / n.clamp_min(1e-6)).flatten(2).transpose(1, 2)
    return xyz, n.flatten(1) > 0


class _CrossBlock(nn.Module):
    """Attention to a positioned context (rotary), then to language tokens."""

    def __init__(self, dim: int, heads: int, self_attention: bool) -> None:
        super().__init__()
        self.ctx = TransformerLayer(dim, heads, cross=not self_attention, ff=False)
        self.lang = TransformerLayer(dim, heads, cross=True)

    def forward(self, x: Tensor, x_pos: Tensor, ctx: Tensor | None, ctx_pos: Tensor | None,
                ctx_mask: Tensor, lang: Tensor, lang_mask: Tensor) -> Tensor:
        """ctx None: self-attention over x, with ctx_mask masking x's own keys."""
        x = self.ctx(x, ctx, ctx_mask, x_pos, ctx_pos)
        return self.lang(x, lang, lang_mask)


class PointCloudPolicy(Policy):
    """See the module docstring.  ``awareness`` maps the backbone feature map to
    one of the same shape."""

    def __init__(self, cfg: ModelConfig, backbone: FrozenBackbone, awareness: nn.Module) -> None:
        super().__init__()
        self.cfg = cfg
        d, h = cfg.pc_dim, cfg.pc_heads
        self.backbone = backbone
        self.awareness = awareness
        self.feat_proj = nn.Linear(backbone.out_channels, d)
        self.lang_proj = nn.Linear(cfg.lang_dim, d)
        self.prop_emb = MLP(3 + 6 + 1, d, d)
        self.progress_emb = ProgressEmbedding(cfg.progress_steps, d)
        self.scene_layers = nn.ModuleList(
            _CrossBlock(d, h, self_attention=True) for _ in range(cfg.pc_scene_layers))
        self.time_emb = MLP(d, d, d)
        self.action_in = MLP(ACTION_DIM, d, d)
        self.denoise_layers = nn.ModuleList(
            _CrossBlock(d, h, self_attention=False) for _ in range(cfg.pc_denoise_layers))
        self.pos_head = MLP(d, d, 3)
        if cfg.pc_position in POINTERS:
            self.point_query = nn.Linear(d, d)
            self.point_key = nn.Linear(d, d)
            self.refine_block = _CrossBlock(d, h, self_attention=False)
        self.rot_head = MLP(d, d, 6)
        self.state_query = nn.Parameter(torch.randn(1, 1, d) * 0.02)
        self.state_block = _CrossBlock(d, h, self_attention=False)
        self.state_head = MLP(d, d, 2)  # logits: open, ignore-collision
        self.pos_noise = NoiseSchedule(cfg.position_schedule, cfg.diffusion_timesteps)
        self.rot_noise = NoiseSchedule(cfg.rotation_schedule, cfg.diffusion_timesteps)
        if cfg.pc_position == "ghost":  # created last: the other choices' initial weights stay as they were
            self.ghost_query = nn.Parameter(torch.randn(1, 1, d) * 0.02)
            self.ghost_block = _CrossBlock(d, h, self_attention=False)
            self.register_buffer("ghost_pos", ghost_grid(cfg.scene_bounds), persistent=False)

    # -- coordinates -------------------------------------------------------------
    def _norm_pos(self, p: Tensor) -> Tensor:
        lo, hi = bounds_tensor(self.cfg.scene_bounds, p)
        return 2 * (p - lo) / (hi - lo) - 1

    def _denorm_pos(self, p: Tensor) -> Tensor:
        lo, hi = bounds_tensor(self.cfg.scene_bounds, p)
        return lo + (p + 1) * (hi - lo) / 2

    def _action_pos(self, target: Tensor, grip: Tensor) -> Tensor:
        """World position (B, 3) -> the action's position: relative to the gripper (the default;
        the attention is relative too) or absolute, scaled so the workspace spans 2."""
        if self.cfg.pc_position == "absolute":
            return self._norm_pos(target)
        lo, hi = bounds_tensor(self.cfg.scene_bounds, target)
        return 2 * (target - grip) / (hi - lo)

    def _world_pos(self, a: Tensor, grip: Tensor) -> Tensor:
        """Inverse of :meth:`_action_pos`; ``a`` (B, ..., 3), ``grip`` broadcastable to it."""
        if self.cfg.pc_position == "absolute":
            return self._denorm_pos(a)
        lo, hi = bounds_tensor(self.cfg.scene_bounds, a)
        return grip + a * (hi - lo) / 2

    # -- encoding ----------------------------------------------------------------
    def representation(self, batch: dict[str, Tensor]) -> Tensor:
        """z*_t (B, C, h, w): backbone features after task awareness."""
        return self.awareness(self.backbone.features(batch), batch)

    def _context(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        fine = self.representation(batch)
        k = self.cfg.pc_token_pool
        feat = fine if k == 1 else F.avg_pool2d(fine, k)
        b = feat.shape[0]
        xyz, ok = lift_points(batch["points"], batch["valid"], tuple(feat.shape[2:]))
        # a view with no valid pixel keeps all tokens rather than attending to nothing
        ok = ok | ~ok.any(-1, keepdim=True)
        tok = self.feat_proj(feat.flatten(2).transpose(1, 2))
        grip = batch["gripper_pose"]
        prop = self.prop_emb(torch.cat([self._norm_pos(grip[:, :3]), quat_to_rot6d(grip[:, 3:]),
                                        batch["gripper_open"]], dim=-1))
        prop = (prop + self.progress_emb(batch["progress"]))[:, None]  # (B, 1, D)
        ctx = torch.cat([tok, prop], dim=1)
        pos = torch.cat([xyz, grip[:, None, :3]], dim=1)
        mask = torch.cat([ok, torch.ones(b, 1, dtype=torch.bool, device=ok.device)], dim=1)
        lang = self.lang_proj(batch["lang_tokens"])
        lang_mask = batch["lang_mask"].bool()
        for layer in self.scene_layers:
            ctx = layer(ctx, pos, None, None, mask, lang, lang_mask)
        c = {"ctx": ctx, "pos": pos, "mask": mask, "lang": lang, "lang_mask": lang_mask,
             "prop": prop, "grip_pos": grip[:, None, :3], "cand": ctx, "cand_pos": pos, "cand_mask": mask}
        if k > 1:
            c.update(self._fine(fine, batch, c))
        if self.cfg.pc_position == "ghost":
            c.update(self._ghosts(c))
        return c

    def _fine(self, fine: Tensor, batch: dict[str, Tensor], c: dict[str, Tensor]) -> dict[str, Tensor]:
        """The pointer's candidates at full resolution (coarse to fine): each feature pixel, at its
        lifted xyz, is its projected feature plus the scene layers' output of the coarse token
        over it (nearest upsampling); the gripper token stays a candidate."""
        k = self.cfg.pc_token_pool
        b, _, h, w = fine.shape
        xyz, ok = lift_points(batch["points"], batch["valid"], (h, w))
        ok = ok | ~ok.any(-1, keepdim=True)
        coarse = c["ctx"][:, :-1].transpose(1, 2).reshape(b, -1, h // k, w // k)
        up = F.interpolate(coarse, scale_factor=k, mode="nearest").flatten(2).transpose(1, 2)
        q = self.feat_proj(fine.flatten(2).transpose(1, 2)) + up
        return {"cand": torch.cat([q, c["ctx"][:, -1:]], 1), "cand_pos": torch.cat([xyz, c["pos"][:, -1:]], 1),
                "cand_mask": torch.cat([ok, c["mask"][:, -1:]], 1)}

    def _ghosts(self, c: dict[str, Tensor]) -> dict[str, Tensor]:
        """The pointer's candidates with the ghost points after them: each is a learned query at its
        grid position that attends to the scene tokens (relative positions) and the language."""
        b, d = c["ctx"].shape[0], self.cfg.pc_dim
        g_pos = self.ghost_pos.to(c["pos"].dtype)[None].expand(b, -1, -1)
        g = self.ghost_block(self.ghost_query.expand(b, g_pos.shape[1], d), g_pos, c["ctx"], c["pos"],
                             c["mask"], c["lang"], c["lang_mask"])
        ones = torch.ones(g.shape[:2], dtype=torch.bool, device=g.device)
        return {"cand": torch.cat([c["cand"], g], 1), "cand_pos": torch.cat([c["cand_pos"], g_pos], 1),
                "cand_mask": torch.cat([c["cand_mask"], ones], 1)}

    def _denoise(self, x: Tensor, t: Tensor, c: dict[str, Tensor]) -> tuple[Tensor, Tensor | None]:
        """Noisy action (B, 9) at timesteps (B,) -> the prediction (B, 9) (noise or clean action)
        and, for the pointer, its logits over the candidates (B, N): the context tokens, and with
        "ghost" the ghost points after them."""
        temb = self.time_emb(sinusoidal_embedding(t, self.cfg.pc_dim))
        q = (self.action_in(x) + temb)[:, None] + c["prop"]
        q_pos = self._world_pos(x[:, None, :3], c["grip_pos"])  # the query sits at its noisy position
        for layer in self.denoise_layers:
            q = layer(q, q_pos, c["ctx"], c["pos"], c["mask"], c["lang"], c["lang_mask"])
        q = q[:, 0]
        pos, logits, rot_q = self.pos_head(q), None, q
        if self.cfg.pc_position in POINTERS:
            logits = self._pointer_logits(q, c)
            anchor = (self._anchor_weights(logits, c)[..., None] * c["cand_pos"]).sum(1, keepdim=True)  # (B, 1, 3)
            # the offset is read by a query that sits at the chosen point: its attention sees the
            # scene relative to the anchor, as a coarse-to-fine step does
            if self.cfg.pc_token_pool > 1:  # coarse to fine: it reads the fine tokens, and the rotation
                r = self.refine_block(q[:, None], anchor, c["cand"], c["cand_pos"], c["cand_mask"], c["lang"],
                                      c["lang_mask"])
                rot_q = r[:, 0]
            else:
                r = self.refine_block(q[:, None], anchor, c["ctx"], c["pos"], c["mask"], c["lang"], c["lang_mask"])
            lo, hi = bounds_tensor(self.cfg.scene_bounds, anchor)
            pos = self._action_pos(anchor[:, 0] + self.pos_head(r[:, 0]) * (hi - lo) / 2, c["grip_pos"][:, 0])
        return torch.cat([pos, self.rot_head(rot_q)], dim=-1), logits

    def _pointer_logits(self, q: Tensor, c: dict[str, Tensor]) -> Tensor:
        """Query (B, D) -> logits (B, N) over the candidates; masked ones get -inf."""
        k = self.point_key(c["cand"])
        logits = (k @ self.point_query(q)[:, :, None])[..., 0] / k.shape[-1] ** 0.5
        return logits.masked_fill(~c["cand_mask"], float("-inf"))

    def _anchor_weights(self, logits: Tensor, c: dict[str, Tensor]) -> Tensor:
        """The pointer's weights (B, N) over the candidates: the softmax of ``logits``, or with
        ``cfg.pointer_radius`` > 0 the softmax over the candidates near the top-scoring one."""
        if self.cfg.pointer_radius <= 0:
            return logits.softmax(-1)
        top = logits.argmax(-1)[:, None, None].expand(-1, 1, 3)
        near = (c["cand_pos"] - c["cand_pos"].gather(1, top)).norm(dim=-1) <= self.cfg.pointer_radius
        return logits.masked_fill(~near, float("-inf")).softmax(-1)

    def _pointer_loss(self, logits: Tensor, c: dict[str, Tensor], target: Tensor) -> Tensor:
        """Cross-entropy from the pointer's logits to a Gaussian over each token's distance to the
        world ``target`` (B, 3): the nearest candidates carry the most weight.  The height
        difference counts at ``pointer_vertical_weight``."""
        d2 = (c["cand_pos"] - target[:, None]).square()
        if self.cfg.pointer_vertical_weight != 1.0:
            d2 = d2 * d2.new_tensor([1.0, 1.0, self.cfg.pointer_vertical_weight])
        d2 = d2.sum(-1)
        aim = (-d2 / (2 * self.cfg.pointer_sigma ** 2)).masked_fill(~c["cand_mask"], float("-inf")).softmax(-1)
        logp = logits.log_softmax(-1).masked_fill(~c["cand_mask"], 0.0)
        return -(aim * logp).sum(-1).mean()

    def _state_logits(self, c: dict[str, Tensor]) -> Tensor:
        q = self.state_query + c["prop"]
        q = self.state_block(q, c["grip_pos"], c["ctx"], c["pos"], c["mask"], c["lang"],
                             c["lang_mask"])
        return self.state_head(q[:, 0])  # (B, 2)

    # -- contract ----------------------------------------------------------------
    def compute_loss(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        cfg = self.cfg
        c = self._context(batch)
        b = c["ctx"].shape[0]
        x0 = torch.cat([self._action_pos(batch["target_pos"], batch["gripper_pose"][:, :3]),
                        quat_to_rot6d(batch["target_quat"])], dim=-1)
        t = torch.randint(0, cfg.diffusion_timesteps, (b,), device=x0.device)
        noise = torch.randn_like(x0)
        xt = torch.cat([self.pos_noise.add_noise(x0[:, :3], noise[:, :3], t),
                        self.rot_noise.add_noise(x0[:, 3:], noise[:, 3:], t)], dim=-1)
        out, logits = self._denoise(xt, t, c)
        target = x0 if cfg.diffusion_prediction == "sample" else noise
        state = self._state_logits(c)
        target_state = torch.cat([batch["target_open"], batch["target_ignore_collision"]], dim=-1)
        losses = {
            "position": F.l1_loss(out[:, :3], target[:, :3]),
            "rotation": F.l1_loss(out[:, 3:], target[:, 3:]),
            "open": F.binary_cross_entropy_with_logits(state[:, 0], target_state[:, 0]),
            "collision": F.binary_cross_entropy_with_logits(state[:, 1], target_state[:, 1]),
        }
        if logits is not None:
            losses["pointer"] = self._pointer_loss(logits, c, batch["target_pos"])
        losses["total"] = (cfg.position_l1_weight * losses["position"]
                           + cfg.rotation_l1_weight * losses["rotation"]
                           + cfg.open_weight * losses["open"]
                           + cfg.collision_weight * losses["collision"])
        if logits is not None:
            losses["total"] = losses["total"] + cfg.pointer_weight * losses["pointer"]
        return losses

    @torch.no_grad()
    def predict(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        cfg = self.cfg
        c = self._context(batch)
        b = c["ctx"].shape[0]
        x = torch.randn(b, ACTION_DIM, device=c["ctx"].device)
        ts = ddim_timesteps(cfg.diffusion_timesteps, cfg.sampling_steps)
        step = "ddim_step_from_sample" if cfg.diffusion_prediction == "sample" else "ddim_step"
        for t, t_prev in zip(ts, ts[1:] + [-1], strict=True):
            out, _ = self._denoise(x, torch.full((b,), t, dtype=torch.long, device=x.device), c)
            x = torch.cat([getattr(self.pos_noise, step)(x[:, :3], out[:, :3], t, t_prev),
                           getattr(self.rot_noise, step)(x[:, 3:], out[:, 3:], t, t_prev)], dim=-1)
        state = self._state_logits(c)
        lo, hi = bounds_tensor(cfg.scene_bounds, x)
        return {
            "position": torch.maximum(torch.minimum(self._world_pos(x[:, :3], c["grip_pos"][:, 0]), hi), lo),
            "quat": rot6d_to_quat(x[:, 3:]),
            "open": (state[:, :1] > 0).float(),
            "ignore_collision": (state[:, 1:] > 0).float(),
        }
