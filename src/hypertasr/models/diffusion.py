"""DDPM noise schedules (training) and deterministic DDIM sampling steps.

Schedules as in diffusers, which 3D Diffuser Actor uses: ``scaled_linear``
(betas linear in sqrt from 1e-4 to 0.02) for the position and ``cosine``
(``squaredcos_cap_v2``, Nichol & Dhariwal) for the rotation.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

__all__ = ["make_betas", "NoiseSchedule", "ddim_timesteps"]


def make_betas(kind: str, timesteps: int) -> Tensor:
    """(T,) float64 betas of a named schedule."""
    if kind == "scaled_linear":
        return torch.linspace(1e-4**0.5, 0.02**0.5, timesteps, dtype=torch.float64) ** 2
    if kind == "cosine":
        def abar(t: float) -> float:
            return math.cos((t / timesteps + 0.008) / 1.008 * math.pi / 2) ** 2
        return torch.tensor([min(1 - abar(i + 1) / abar(i), 0.999) for i in range(timesteps)],
                            dtype=torch.float64)
    raise ValueError(f"unknown noise schedule '{kind}'; known: scaled_linear, cosine")


class NoiseSchedule(nn.Module):
    """Cumulative alphas of one schedule; ``add_noise`` for training and
    ``ddim_step`` (eta = 0) for sampling.  x has shape (B, D); t is (B,) long."""

    def __init__(self, kind: str, timesteps: int) -> None:
        super().__init__()
        abar = torch.cumprod(1 - make_betas(kind, timesteps), 0).float()
        self.register_buffer("abar", abar, persistent=False)
        self.timesteps = timesteps

    def add_noise(self, x0: Tensor, noise: Tensor, t: Tensor) -> Tensor:
        a = self.abar[t][:, None]
        return a.sqrt() * x0 + (1 - a).sqrt() * noise

    def ddim_step(self, x: Tensor, eps: Tensor, t: int, t_prev: int) -> Tensor:
        """One deterministic DDIM step from t to t_prev (t_prev < 0: to the data).
        The predicted sample is clipped to [-1, 1], the range of both the
        normalised position and the 6D rotation entries."""
        a = self.abar[t]
        a_prev = self.abar[t_prev] if t_prev >= 0 else torch.ones_like(a)
        x0 = ((x - (1 - a).sqrt() * eps) / a.sqrt()).clamp(-1.0, 1.0)
        eps = (x - a.sqrt() * x0) / (1 - a).sqrt()  # consistent with the clipped x0
        return a_prev.sqrt() * x0 + (1 - a_prev).sqrt() * eps


def ddim_timesteps(timesteps: int, steps: int) -> list[int]:
    """Evenly spaced, descending, "trailing" spacing (diffusers' ``trailing``):
    100, 10 -> [99, 89, ..., 9].  Trailing starts at the last training step,
    where the input really is pure noise, which matters with few steps."""
    return [round(timesteps - i * timesteps / steps) - 1 for i in range(steps)]
