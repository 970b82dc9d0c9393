"""Task-awareness modules: the slot between z_t and the policy.

All three map a representation to one of the same shape,
``forward(x (B, C, *S), batch) -> (B, C, *S)``; which one a variant uses is the
``awareness`` field of its spec.
"""

from __future__ import annotations

from collections.abc import Mapping

from torch import Tensor, nn

from hypertasr.models.hypertasr.adapter import HyperTASRAdapter
from hypertasr.models.hypertasr.condition import ConditionEncoder
from hypertasr.models.layers import Attention

__all__ = ["NoAwareness", "ConditionCrossAttention", "HyperTASRAdapter"]


class NoAwareness(nn.Module):
    """Baselines: the task-agnostic representation passes unchanged."""

    def forward(self, x: Tensor, batch: Mapping[str, Tensor] | None = None) -> Tensor:
        return x


class ConditionCrossAttention(nn.Module):
    """"Task-awareness by transformer" (paper Table 3): every location of the
    feature map cross-attends to the condition tokens (one per input of tau,
    psi) and adds the result, instead of generating weights.

    forward(x (B, C, *S), batch) -> (B, C, *S)
    """

    def __init__(self, channels: int, dim: int, heads: int, condition: ConditionEncoder) -> None:
        super().__init__()
        self.condition = condition
        self.norm = nn.LayerNorm(channels)
        self.q = nn.Linear(channels, dim)
        self.attn = Attention(dim, heads, kv_dim=condition.dim)
        self.out = nn.Linear(dim, channels)

    def forward(self, x: Tensor, batch: Mapping[str, Tensor]) -> Tensor:
        b, c = x.shape[:2]
        tokens = x.flatten(2).transpose(1, 2)  # (B, N, C)
        cond = self.condition.tokens(batch)  # (B, n_inputs, Dc)
        upd = self.out(self.attn(self.q(self.norm(tokens)), cond))
        return x + upd.transpose(1, 2).reshape(x.shape)
