"""The Policy contract (docs/contracts.md) and small helpers shared by policies."""

from __future__ import annotations

from abc import ABC, abstractmethod

import torch
from torch import Tensor, nn

from hypertasr.io.fingerprint import param_counts
from hypertasr.models.rotation import quat_to_rot6d

__all__ = ["PROPRIO_DIM", "FrozenBackbone", "Policy", "ProgressEmbedding", "count_parameters", "proprio"]


class Policy(nn.Module, ABC):
    """A keypose policy.

    compute_loss(batch) -> {"total": scalar, other named scalars}
    predict(batch) -> position (B, 3), quat (B, 4) wxyz, open (B, 1) and
        ignore_collision (B, 1) in {0, 1}
    representation(batch) -> z*_t (z_t for baselines), differentiable with
        respect to batch["rgb"] for saliency maps
    """

    @abstractmethod
    def compute_loss(self, batch: dict[str, Tensor]) -> dict[str, Tensor]: ...

    @abstractmethod
    def predict(self, batch: dict[str, Tensor]) -> dict[str, Tensor]: ...

    @abstractmethod
    def representation(self, batch: dict[str, Tensor]) -> Tensor: ...


def count_parameters(model: nn.Module, trainable_only: bool = False) -> int:
    """Number of parameter elements (shared tensors counted once)."""
    total, trainable = param_counts(model)
    return trainable if trainable_only else total


class FrozenBackbone(nn.Module):
    """Wraps an injected 2D backbone ``(B, 3, H, W) -> (B, C, H/stride, W/stride)``.

    Its parameters never train and it stays in eval mode even when the policy is
    put in train mode (so e.g. BatchNorm statistics never move), but it is not
    run under ``no_grad``: gradients still flow through it to the image, which
    the saliency maps need.  It is a registered submodule, so it moves with the
    policy and its (fixed) weights are saved in the checkpoint, making a
    checkpoint self-contained.
    """

    def __init__(self, net: nn.Module) -> None:
        super().__init__()
        for attr in ("out_channels", "stride"):
            if not isinstance(getattr(net, attr, None), int):
                raise TypeError(f"backbone must have an int attribute '{attr}'")
        self.net = net
        self.out_channels: int = net.out_channels
        self.stride: int = net.stride
        self.net.requires_grad_(False)
        self.net.eval()

    def train(self, mode: bool = True) -> FrozenBackbone:
        super().train(mode)
        self.net.eval()
        return self

    def forward(self, rgb: Tensor) -> Tensor:
        return self.net(rgb)

    def features(self, batch: dict[str, Tensor]) -> Tensor:
        """The batch's precomputed ``backbone_features`` when it has them (the training dataset
        caches them: the weights are frozen and augmentation leaves the image alone), else the
        backbone run on ``rgb`` (evaluation, and saliency, which needs gradients to the image)."""
        cached = batch.get("backbone_features")
        return self.net(batch["rgb"]) if cached is None else cached


PROPRIO_DIM = 10


def proprio(batch: dict[str, Tensor]) -> Tensor:
    """Current gripper state: xyz, the rotation as the first two matrix columns (continuous, where
    a quaternion near w = 0 flips sign under a tilt of a fraction of a degree), open. -> (B, 10)."""
    return torch.cat([batch["gripper_pose"][:, :3], quat_to_rot6d(batch["gripper_pose"][:, 3:]),
                      batch["gripper_open"]], dim=-1)


class ProgressEmbedding(nn.Module):
    """Which keypose of the episode the policy is predicting (batch ``progress``, the sample's
    ``keypose_index``): a learned vector per index, indices past the last sharing it."""

    def __init__(self, steps: int, dim: int) -> None:
        super().__init__()
        self.steps = steps
        self.emb = nn.Embedding(steps, dim)
        nn.init.normal_(self.emb.weight, std=0.02)

    def forward(self, progress: Tensor) -> Tensor:
        return self.emb(progress.long().clamp(0, self.steps - 1))
