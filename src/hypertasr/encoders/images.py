"""Keyframe images as a training dataset for the encoder pretraining stages."""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor


def to_float_rgb(images: np.ndarray | Tensor) -> Tensor:
    """uint8 (N, H, W, 3) -> float32 (N, 3, H, W) in [0, 1]."""
    t = torch.as_tensor(np.asarray(images))
    if t.dtype != torch.uint8 or t.ndim != 4 or t.shape[-1] != 3:
        raise ValueError(f"expected uint8 images (N, H, W, 3), got {t.dtype} {tuple(t.shape)}")
    return t.permute(0, 3, 1, 2).float().div_(255.0)


class ImageDataset:
    """uint8 RGB images (N, H, W, 3); batches are ``{"rgb": (B, 3, H, W) float32 in [0, 1]}``."""

    def __init__(self, images: np.ndarray | Tensor) -> None:
        t = torch.as_tensor(np.asarray(images))
        if t.dtype != torch.uint8 or t.ndim != 4 or t.shape[-1] != 3 or len(t) == 0:
            raise ValueError(f"expected non-empty uint8 images (N, H, W, 3), got {t.dtype} {tuple(t.shape)}")
        self._images = t.permute(0, 3, 1, 2).contiguous()

    def __len__(self) -> int:
        return len(self._images)

    def get_batch(self, indices: Tensor) -> dict[str, Tensor]:
        return {"rgb": self._images[indices].float().div_(255.0)}
