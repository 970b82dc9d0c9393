"""Optimisers and learning-rate schedules built from a :class:`TrainConfig`.

torch has no LAMB, so :class:`Lamb` implements it (You et al., 2020, "Large
Batch Optimization for Deep Learning").  Defaults follow the LAMB that
PerAct/GNFactor train with (the cybertronai ``pytorch-lamb`` variant): no bias
correction, the weight norm clamped to 10, and a trust ratio of 1 where the
weight norm or the update norm is 0.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import torch
from torch.optim import Optimizer
from torch.optim.lr_scheduler import LambdaLR

from hypertasr.config.train import TrainConfig


class Lamb(Optimizer):
    """Layer-wise adaptive moments.  For each parameter tensor ``p`` with gradient ``g``::

        m = b1 m + (1 - b1) g;   v = b2 v + (1 - b2) g^2
        (bias_correction: m /= 1 - b1^t;  v /= 1 - b2^t)
        u = m / (sqrt(v) + eps) + weight_decay * p
        r = min(||p||, clamp) / ||u||   (1 if either norm is 0)
        p = p - lr * r * u
    """

    def __init__(
        self,
        params: Iterable[torch.Tensor] | Iterable[dict],
        lr: float = 1e-3,
        betas: tuple[float, float] = (0.9, 0.999),
        eps: float = 1e-6,
        weight_decay: float = 0.0,
        clamp_value: float = 10.0,
        bias_correction: bool = False,
    ) -> None:
        if lr <= 0:
            raise ValueError(f"Lamb: lr must be > 0, got {lr}")
        if not (0.0 <= betas[0] < 1.0 and 0.0 <= betas[1] < 1.0):
            raise ValueError(f"Lamb: betas must be in [0, 1), got {betas}")
        if eps <= 0 or weight_decay < 0 or clamp_value <= 0:
            raise ValueError("Lamb: eps and clamp_value must be > 0, weight_decay >= 0")
        defaults = dict(lr=lr, betas=betas, eps=eps, weight_decay=weight_decay,
                        clamp_value=clamp_value, bias_correction=bias_correction)
        super().__init__(params, defaults)

    @torch.no_grad()
    def step(self, closure=None):  # noqa: D401 - torch API
        """One LAMB step over every parameter with a gradient, as ``torch._foreach``
        ops on the group's tensor lists (one dispatch per op for the whole group,
        not a Python loop over tensors); the trust ratios of all tensors are
        computed together and read back once."""
        loss = None
        if closure is not None:
            with torch.enable_grad():
                loss = closure()
        for group in self.param_groups:
            params = [p for p in group["params"] if p.grad is not None]
            if not params:
                continue
            grads = [p.grad for p in params]
            if any(g.is_sparse for g in grads):
                raise RuntimeError("Lamb does not support sparse gradients")
            b1, b2 = group["betas"]
            states = [self.state[p] for p in params]
            for p, state in zip(params, states, strict=True):
                if len(state) == 0:
                    state["step"] = 0
                    state["exp_avg"] = torch.zeros_like(p, memory_format=torch.preserve_format)
                    state["exp_avg_sq"] = torch.zeros_like(p, memory_format=torch.preserve_format)
                state["step"] += 1
            m = [s["exp_avg"] for s in states]
            v = [s["exp_avg_sq"] for s in states]
            torch._foreach_mul_(m, b1)
            torch._foreach_add_(m, grads, alpha=1 - b1)
            torch._foreach_mul_(v, b2)
            torch._foreach_addcmul_(v, grads, grads, value=1 - b2)
            if group["bias_correction"]:
                m_hat = torch._foreach_div(m, [1 - b1 ** s["step"] for s in states])
                v_hat = torch._foreach_div(v, [1 - b2 ** s["step"] for s in states])
            else:
                m_hat, v_hat = m, v
            denom = torch._foreach_sqrt(v_hat)
            torch._foreach_add_(denom, group["eps"])
            update = torch._foreach_div(m_hat, denom)
            if group["weight_decay"] != 0:
                torch._foreach_add_(update, params, alpha=group["weight_decay"])
            w_norm = torch.stack(torch._foreach_norm(params)).clamp(max=group["clamp_value"])
            u_norm = torch.stack(torch._foreach_norm(update))
            trust = torch.where((w_norm == 0) | (u_norm == 0), torch.ones_like(w_norm), w_norm / u_norm)
            torch._foreach_mul_(update, [-group["lr"] * t for t in trust.tolist()])
            torch._foreach_add_(params, update)
        return loss


def build_optimizer(params: Iterable[torch.nn.Parameter], cfg: TrainConfig) -> Optimizer:
    """Adam / AdamW / LAMB over ``params`` with ``cfg.lr`` and ``cfg.weight_decay``.

    Adam and AdamW use torch's single-tensor (``foreach=False``) path: one code
    path on every machine, so results do not depend on foreach support.
    """
    params = list(params)
    if not params:
        raise ValueError("build_optimizer: no trainable parameters")
    if cfg.optimizer == "adam":
        return torch.optim.Adam(params, lr=cfg.lr, weight_decay=cfg.weight_decay, foreach=False)
    if cfg.optimizer == "adamw":
        return torch.optim.AdamW(params, lr=cfg.lr, weight_decay=cfg.weight_decay, foreach=False)
    if cfg.optimizer == "lamb":
        return Lamb(params, lr=cfg.lr, weight_decay=cfg.weight_decay)
    raise ValueError(f"unknown optimizer '{cfg.optimizer}'")  # TrainConfig already rejects this


class LRFactor:
    """Multiplier of the peak LR at a step: linear warmup, then constant or cosine to 0.

    A callable object (not a lambda) so ``LambdaLR.state_dict`` captures it.
    """

    def __init__(self, schedule: str, warmup: int, steps: int) -> None:
        self.schedule, self.warmup, self.steps = schedule, warmup, steps

    def __call__(self, step: int) -> float:
        if step < self.warmup:
            return (step + 1) / self.warmup
        if self.schedule == "constant":
            return 1.0
        span = max(1, self.steps - self.warmup)
        progress = min(1.0, (step - self.warmup) / span)
        return 0.5 * (1.0 + math.cos(math.pi * progress))


def build_scheduler(optimizer: Optimizer, cfg: TrainConfig) -> LambdaLR:
    """Per-step LR schedule; call ``.step()`` once after every optimiser step."""
    return LambdaLR(optimizer, LRFactor(cfg.schedule, cfg.warmup, cfg.steps))
