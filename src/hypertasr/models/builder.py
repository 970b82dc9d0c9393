"""build_policy: compose a policy from a variant's fields.

Nothing here (or anywhere in ``models/``) branches on a variant's name; each
field picks one component:
  paradigm      -> VoxelPolicy | PointCloudPolicy
  awareness     -> NoAwareness | HyperTASRAdapter (dim 3 or 2) | ConditionCrossAttention
  condition     -> the inputs of the ConditionEncoder
  generate_decoder -> HyperTASRAdapter(generate_decoder=...)
  distillation  -> VolumeRenderer (voxel)
"""

from __future__ import annotations

from torch import nn

from hypertasr.config.model import ModelConfig
from hypertasr.models.awareness import ConditionCrossAttention, NoAwareness
from hypertasr.models.hypertasr.adapter import HyperTASRAdapter
from hypertasr.models.hypertasr.condition import ConditionEncoder
from hypertasr.models.hypertasr.unet import MIN_SIZE
from hypertasr.models.pointcloud_policy import PointCloudPolicy
from hypertasr.models.policy import FrozenBackbone, Policy
from hypertasr.models.renderer import VolumeRenderer
from hypertasr.models.variants import VariantSpec
from hypertasr.models.voxel_policy import VoxelPolicy

__all__ = ["build_policy", "build_awareness"]


def build_awareness(spec: VariantSpec, cfg: ModelConfig, channels: int, dim: int) -> nn.Module:
    """The module between z_t (B, channels, *S) and the policy, S of ``dim`` axes."""
    if spec.awareness == "none":
        return NoAwareness()
    condition = ConditionEncoder(spec.condition, {"tau": cfg.lang_dim, "psi": cfg.psi_dim},
                                 cfg.cond_dim)
    if spec.awareness == "cross_attention":
        return ConditionCrossAttention(channels, cfg.pc_dim, cfg.pc_heads, condition)
    width = cfg.voxel_adapter_width if dim == 3 else cfg.pc_adapter_width
    return HyperTASRAdapter(
        channels, dim, width, condition, generate_decoder=spec.generate_decoder,
        steps=cfg.hypernet_steps, rank=cfg.hypernet_rank,
        hidden=cfg.hypernet_hidden, step_init=cfg.hypernet_step_init,
    )


def build_policy(spec: VariantSpec, cfg: ModelConfig, backbone: nn.Module | None = None) -> Policy:
    """A fresh, randomly initialised policy (seed torch first for reproducibility).

    ``backbone`` is the frozen 2D feature extractor (attributes ``out_channels``,
    ``stride``); the point-cloud paradigm and distillation need it, other
    variants ignore it.  ``cfg`` is validated first (a ParamsError names the ``model`` key).
    """
    cfg.validate("model")
    needs_backbone = spec.uses_backbone
    if needs_backbone and backbone is None:
        raise ValueError(f"variant '{spec.name}' needs a 2D backbone")
    frozen = FrozenBackbone(backbone) if needs_backbone and backbone is not None else None

    if spec.paradigm == "voxel":
        awareness = build_awareness(spec, cfg, cfg.voxel_feature_dim, dim=3)
        renderer = None
        if spec.distillation and frozen is not None:
            renderer = VolumeRenderer(cfg.voxel_feature_dim, frozen.out_channels, cfg.scene_bounds,
                                      n_rays=cfg.render_rays, n_samples=cfg.render_samples,
                                      hidden=cfg.render_hidden)
        return VoxelPolicy(cfg, awareness, renderer=renderer, backbone=frozen)

    assert frozen is not None
    feat = cfg.image_size // frozen.stride
    if spec.awareness == "hypernet" and feat < MIN_SIZE:
        raise ValueError(f"the 2D adapter needs feature maps of at least {MIN_SIZE} per side; image_size "
                         f"{cfg.image_size} / backbone stride {frozen.stride} = {feat}")
    awareness = build_awareness(spec, cfg, frozen.out_channels, dim=2)
    return PointCloudPolicy(cfg, frozen, awareness)
