"""Weights on disk: a safetensors state dict beside a ``fingerprint.txt`` of its tensors.

``save_weights`` writes atomically and returns the fingerprint; ``load_weights``
reads a folder written that way into a module, and with ``verify`` refuses
tensors whose fingerprint differs from the recorded one.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

from safetensors.torch import load_file, save_file
from torch import Tensor, nn

from hypertasr.io.fingerprint import fingerprint

WEIGHTS = "model.safetensors"
FINGERPRINT = "fingerprint.txt"


def save_weights(module_or_state: nn.Module | Mapping[str, Tensor], path: str | Path) -> str:
    """Write a state dict as safetensors (atomically); returns its fingerprint."""
    state = module_or_state.state_dict() if isinstance(module_or_state, nn.Module) else module_or_state
    # Clone: safetensors refuses tensors that share storage (tied weights, views).
    tensors = {k: v.detach().to("cpu").contiguous().clone() for k, v in state.items()}
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    save_file(tensors, str(tmp))
    os.replace(tmp, path)
    return fingerprint(tensors)


def read_weights(path: str | Path, expected: str | None = None) -> dict[str, Tensor]:
    """The tensors of a safetensors file; a fingerprint other than ``expected`` (if given) is a
    ValueError naming the file."""
    state = load_file(str(path))
    if expected is not None:
        got = fingerprint(state)
        if got != expected:
            raise ValueError(f"{path}: fingerprint {got} != recorded {expected}")
    return state


def load_weights(module: nn.Module, folder: str | Path, verify: bool = True) -> nn.Module:
    """Load ``folder/model.safetensors`` into ``module``; check ``fingerprint.txt`` if ``verify``."""
    folder = Path(folder)
    expected = (folder / FINGERPRINT).read_text().strip() if verify else None
    module.load_state_dict(read_weights(folder / WEIGHTS, expected))
    return module
