"""Canonical tensor fingerprints: the identity of weights, hashed from tensor contents.

``torch.save`` bytes are not a stable identity for weights (pickle layout,
zip metadata).  A fingerprint hashes what matters instead: for every tensor,
in sorted key order, its name, dtype, shape and raw little-endian bytes.  Two
state dicts with equal fingerprints are bit-identical.
"""

from __future__ import annotations

import hashlib
import sys
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import numpy as np
import torch
from torch import nn

_VERSION = b"hypertasr-fingerprint-v1\n"


def flatten_state(obj: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """Yield ``(dotted key, leaf)`` for nested mappings / sequences of tensors and scalars."""
    if isinstance(obj, nn.Module):
        obj = obj.state_dict()
    if isinstance(obj, Mapping):
        for k, v in obj.items():
            yield from flatten_state(v, f"{prefix}{k}.")
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            yield from flatten_state(v, f"{prefix}{i}.")
    else:
        yield prefix[:-1], obj


def tensor_bytes(t: torch.Tensor) -> bytes:
    """Raw bytes of ``t`` in C order and little-endian byte order."""
    t = t.detach().to("cpu").contiguous().reshape(-1)
    if t.dtype.is_complex:
        t = torch.view_as_real(t).reshape(-1)
    raw = t.view(torch.uint8).numpy().tobytes() if t.numel() else b""
    if sys.byteorder != "little" and t.element_size() > 1:  # pragma: no cover - no big-endian CI
        raw = np.frombuffer(raw, dtype=np.uint8).reshape(-1, t.element_size())[:, ::-1].tobytes()
    return raw


def fingerprint(obj: nn.Module | Mapping[str, Any] | Sequence[Any]) -> str:
    """sha256 hex digest over a module's state dict, or any nested dict/list of tensors.

    Keys are sorted; each tensor contributes its key, dtype, shape and raw bytes.
    Non-tensor leaves (ints, floats, strings, None: e.g. optimizer hyperparameters)
    contribute their key, type name and ``repr``.
    """
    items = sorted(flatten_state(obj), key=lambda kv: kv[0])
    keys = [k for k, _ in items]
    if len(set(keys)) != len(keys):
        raise ValueError("fingerprint: duplicate keys after flattening")
    h = hashlib.sha256(_VERSION)
    for key, leaf in items:
        h.update(key.encode("utf-8") + b"\0")
        if isinstance(leaf, torch.Tensor):
            h.update(f"tensor:{str(leaf.dtype).removeprefix('torch.')}:{tuple(leaf.shape)}\0".encode())
            h.update(tensor_bytes(leaf))
        else:
            h.update(f"{type(leaf).__name__}:{leaf!r}\0".encode())
    return h.hexdigest()


def param_counts(module: nn.Module) -> tuple[int, int]:
    """(all parameters, trainable parameters), counting shared tensors once."""
    seen: dict[int, torch.nn.Parameter] = {}
    for p in module.parameters():
        seen.setdefault(id(p), p)
    total = sum(p.numel() for p in seen.values())
    trainable = sum(p.numel() for p in seen.values() if p.requires_grad)
    return total, trainable
