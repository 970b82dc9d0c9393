"""The frozen-encoder store: the registry of encoder kinds, saving and loading encoder folders.

An encoder folder holds ``model.safetensors``, ``config.json`` (``kind``, the
resolved config, the tensor fingerprint) and ``fingerprint.txt``.  Loading
rebuilds the module from the registered class of ``kind``, checks the
fingerprint, and returns it frozen.  Every byte written is a function of the
weights and config only (sorted JSON keys, no timestamps).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, TypeVar

from torch import nn

from hypertasr.config.schema import from_dict
from hypertasr.io.atomic import atomic_write_text
from hypertasr.io.fingerprint import param_counts
from hypertasr.io.jsonfile import read_json, write_json
from hypertasr.io.weights import read_weights, save_weights

FORMAT = 1
ENCODERS: dict[str, type[nn.Module]] = {}
M = TypeVar("M", bound=type)


def register_encoder(kind: str):
    """Class decorator: make ``cls`` loadable by :func:`load_encoder` under ``kind``.

    The class needs a ``config`` attribute holding a dataclass and a
    ``config_cls`` class attribute, and ``cls(config)`` must build it.
    """

    def deco(cls: M) -> M:
        if kind in ENCODERS and ENCODERS[kind] is not cls:
            raise ValueError(f"encoder kind '{kind}' registered twice")
        cls.kind = kind
        ENCODERS[kind] = cls
        return cls

    return deco


class FrozenMixin:
    """``freeze()`` turns off gradients for the weights and pins eval mode.

    A frozen module ignores ``.train()`` (a parent policy's ``policy.train()``
    cannot switch it back), but its forward stays differentiable with respect
    to its input, which saliency maps need.
    """

    _frozen: bool = False

    def freeze(self):
        for p in self.parameters():
            p.requires_grad_(False)
            p.grad = None
        self._frozen = True
        self.eval()
        return self

    @property
    def frozen(self) -> bool:
        return self._frozen

    def train(self, mode: bool = True):
        return super().train(mode and not self._frozen)


def freeze(module: nn.Module) -> nn.Module:
    """Freeze any module: :class:`FrozenMixin` if it has it, else requires_grad off + eval."""
    if isinstance(module, FrozenMixin):
        return module.freeze()
    for p in module.parameters():
        p.requires_grad_(False)
        p.grad = None
    return module.eval()


def save_encoder(module: nn.Module, out_dir: str | Path) -> str:
    """Write ``module`` (a registered encoder) to ``out_dir``; returns its fingerprint."""
    kind = getattr(type(module), "kind", None)
    if kind not in ENCODERS:
        raise TypeError(f"{type(module).__name__} is not a registered encoder; known: {', '.join(sorted(ENCODERS))}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    fp = save_weights(module, out_dir / "model.safetensors")
    total, _ = param_counts(module)
    meta = {"format": FORMAT, "kind": kind, "config": dataclasses.asdict(module.config),
            "fingerprint": fp, "param_count": total}
    write_json(out_dir / "config.json", meta)
    atomic_write_text(out_dir / "fingerprint.txt", fp + "\n")
    return fp


def read_encoder_config(path: str | Path) -> dict[str, Any]:
    """The parsed ``config.json`` of an encoder folder (or the file itself)."""
    path = Path(path)
    cfg_path = path / "config.json" if path.is_dir() else path
    if not cfg_path.is_file():
        raise FileNotFoundError(f"no encoder config at {cfg_path}")
    return read_json(cfg_path)


def load_encoder(path: str | Path, kind: str | None = None, verify: bool = True) -> nn.Module:
    """Load a frozen encoder saved by :func:`save_encoder` from a local folder.

    The module of the saved kind must have been imported (importing it registers the kind;
    ``encoders.frozen`` imports every kind of the project).  ``kind`` (optional) must match the
    saved kind.  With ``verify`` the loaded
    tensors must reproduce the recorded fingerprint.
    """
    path = Path(path)
    folder = path if path.is_dir() else path.parent
    meta = read_encoder_config(folder)
    saved = meta.get("kind")
    if saved not in ENCODERS:
        raise ValueError(f"{folder}/config.json: unknown encoder kind {saved!r}; known: {', '.join(sorted(ENCODERS))}")
    if kind is not None and saved != kind:
        raise ValueError(f"{folder}: expected an encoder of kind '{kind}', found '{saved}'")
    cls = ENCODERS[saved]
    module = cls(from_dict(cls.config_cls, meta["config"], saved))
    module.load_state_dict(read_weights(folder / "model.safetensors", meta["fingerprint"] if verify else None))
    return freeze(module)
