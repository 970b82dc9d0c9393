"""The Policy contract (docs/contracts.md) and small helpers shared by policies."""

from __future__ import annotations

from abc import ABC, abstractmethod

import torch
from torch import Tensor, nn

from hypertasr.io.fingerprint import param_counts

__all__ = ["Policy", "count_parameters", "FrozenBackbone", "proprio"]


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


def proprio(batch: dict[str, Tensor]) -> Tensor:
    """Current gripper state: xyz, quat wxyz, open. -> (B, 8)."""
    return torch.cat([batch["gripper_pose"], batch["gripper_open"]], dim=-1)
