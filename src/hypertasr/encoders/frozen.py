"""The pipeline's frozen encoders, as the backbone and progress_encoder stages wrote them."""

from __future__ import annotations

from pathlib import Path

from torch import nn

import hypertasr.encoders.backbone  # noqa: F401  (registers its kinds with the store)
import hypertasr.encoders.vae  # noqa: F401  (registers its kind with the store)
from hypertasr.encoders.store import load_encoder


def load_frozen_encoders(root: str | Path = "data/encoders") -> tuple[nn.Module, nn.Module]:
    """(backbone, progress encoder) written by the backbone and progress_encoder stages under ``root``."""
    root = Path(root)
    return load_encoder(root / "backbone" / "model"), load_encoder(root / "progress_encoder" / "model")
