"""DDPM noise schedules (training) and deterministic DDIM sampling steps.

Schedules as in diffusers, which 3D Diffuser Actor uses: ``scaled_linear``
(betas linear in sqrt) for the position and ``cosine`` (``squaredcos_cap_v2``,
Nichol & Dhariwal) for the rotation.

One deliberate difference: diffusers' scaled_linear betas (1e-4 to 0.02) are
tuned for 1000 steps.  With 100 steps, as 3DDA and the paper train, they end at
alpha_bar_T = 0.48, so the last training step is still mostly signal while
sampling starts from pure noise.  We scale the beta range by 1000 / T, which
gives the 1000-step schedule's end point (alpha_bar_T ~ 0) at any T.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

__all__ = ["make_betas", "NoiseSchedule", "ddim_timesteps"]


def make_betas(kind: str, timesteps: int) -> Tensor:
    """(T,) float64 betas of a named schedule."""
    if kind == "scaled_linear":
        k = 1000.0 / timesteps
        betas = torch.linspace((1e-4 * k) ** 0.5, (0.02 * k) ** 0.5, timesteps,
                               dtype=torch.float64) ** 2
        return betas.clamp(max=0.999)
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
        """One deterministic DDIM step from t to t_prev (t_prev < 0: to the data),
        given the predicted noise."""
        a = self.abar[t]
        return self.ddim_step_from_sample(x, (x - (1 - a).sqrt() * eps) / a.sqrt(), t, t_prev)

    def ddim_step_from_sample(self, x: Tensor, x0: Tensor, t: int, t_prev: int) -> Tensor:
        """The same step given the predicted clean sample x0.  x0 is clipped to
        [-1, 1], the range of both the normalised position and the 6D rotation
        entries, and the noise is recomputed to be consistent with it."""
        a = self.abar[t]
        a_prev = self.abar[t_prev] if t_prev >= 0 else torch.ones_like(a)
        x0 = x0.clamp(-1.0, 1.0)
        eps = (x - a.sqrt() * x0) / (1 - a).sqrt()
        return a_prev.sqrt() * x0 + (1 - a_prev).sqrt() * eps


def ddim_timesteps(timesteps: int, steps: int) -> list[int]:
    """Evenly spaced, descending, "trailing" spacing (diffusers' ``trailing``):
    100, 10 -> [99, 89, ..., 9].  Trailing starts at the last training step,
    where the input really is pure noise, which matters with few steps."""
    return [round(timesteps - i * timesteps / steps) - 1 for i in range(steps)]
