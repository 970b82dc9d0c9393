"""Condition inputs of task awareness: tau (instruction) and psi (progress).

A variant names which of them it uses (``VariantSpec.condition``); this module
maps the names to batch keys and embeds them.
"""

from __future__ import annotations

from collections.abc import Mapping

import torch
from torch import Tensor, nn

__all__ = ["CONDITION_KEYS", "ConditionEncoder"]

CONDITION_KEYS: dict[str, str] = {"tau": "lang_emb", "psi": "psi"}
"""Condition name -> batch key (docs/contracts.md): tau is the frozen MiniLM
sentence embedding (B, 384), psi the frozen progress-encoder latent (B, P)."""


class ConditionEncoder(nn.Module):
    """Embeds the named condition inputs.

    tokens(batch) -> (B, n_inputs, dim): one token per input (LayerNorm + Linear),
    forward(batch) -> (B, dim): the tokens mixed by a small MLP, the hypernet's condition.
    """

    def __init__(self, inputs: tuple[str, ...], input_dims: Mapping[str, int], dim: int) -> None:
        super().__init__()
        if not inputs:
            raise ValueError("ConditionEncoder needs at least one input")
        unknown = [n for n in inputs if n not in CONDITION_KEYS]
        if unknown:
            raise ValueError(f"unknown condition inputs {unknown}; known: {list(CONDITION_KEYS)}")
        self.inputs = tuple(inputs)
        self.dim = dim
        # LayerNorm first: tau is unit-norm, psi a VAE latent of arbitrary scale.
        self.proj = nn.ModuleDict(
            {n: nn.Sequential(nn.LayerNorm(input_dims[n]), nn.Linear(input_dims[n], dim))
             for n in inputs}
        )
        self.mix = nn.Sequential(nn.GELU(), nn.Linear(len(inputs) * dim, dim))

    def tokens(self, batch: Mapping[str, Tensor]) -> Tensor:
        return torch.stack([self.proj[n](batch[CONDITION_KEYS[n]]) for n in self.inputs], dim=1)

    def forward(self, batch: Mapping[str, Tensor]) -> Tensor:
        return self.mix(self.tokens(batch).flatten(1))
