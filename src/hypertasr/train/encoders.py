"""Pretraining of the frozen encoders with the one training loop.

``train_vae`` fits the progress VAE (psi_t) and ``train_backbone`` the 2D
backbone (masked autoencoding); ``pretrain_encoder`` runs either on the suite's
keyframe images and writes the frozen result to an encoder folder
(``hypertasr.encoders.store``), replacing the old folder only once the new one
is complete.
"""

from __future__ import annotations

import logging
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from hypertasr.config.encoders import BackboneConfig, VAEConfig
from hypertasr.devices import describe
from hypertasr.encoders.backbone import MaskedAutoencoder, PatchMask, RandomCrop, ResNetBackbone
from hypertasr.encoders.images import ImageDataset
from hypertasr.encoders.store import save_encoder
from hypertasr.encoders.vae import ProgressVAE
from hypertasr.io.jsonfile import write_json
from hypertasr.seeding import seeded
from hypertasr.train.loop import Augment, train

log = logging.getLogger(__name__)


def _fit(model: nn.Module, images: np.ndarray, cfg: Any, seed: int, out_dir: str | Path | None, progress: bool,
         desc: str, augment: Augment | None = None, device: torch.device | None = None) -> None:
    """Train ``model`` on ``images`` with ``cfg.train`` on ``device`` (default cpu), and bring it
    back to the cpu; the loop's files go to ``out_dir`` (or a temporary folder that is deleted)."""
    data = ImageDataset(images)
    model.to(device or torch.device("cpu"))
    if out_dir is None:
        with tempfile.TemporaryDirectory() as tmp:
            train(model, data, cfg.train, tmp, seed, augment=augment, progress=progress, desc=desc)
    else:
        train(model, data, cfg.train, out_dir, seed, augment=augment, progress=progress, desc=desc)
    model.cpu()


def train_vae(images: np.ndarray, cfg: VAEConfig, seed: int, out_dir: str | Path | None = None,
              progress: bool = True, device: torch.device | None = None) -> ProgressVAE:
    """Pretrain the progress VAE on uint8 images (N, H, W, 3) with the generic loop; returns it frozen.

    ``out_dir`` keeps the loop's curves, metrics and resumable checkpoints; without
    it they go to a temporary folder that is deleted.
    """
    with seeded(seed, "vae-init"):
        model = ProgressVAE(cfg)
    _fit(model, images, cfg, seed, out_dir, progress, "vae", device=device)
    return model.freeze()


def train_backbone(images: np.ndarray, cfg: BackboneConfig, seed: int, out_dir: str | Path | None = None,
                   progress: bool = True, device: torch.device | None = None) -> ResNetBackbone:
    """Masked-autoencoder pretraining on uint8 images (N, H, W, 3); returns the backbone frozen.

    H and W must be divisible by ``cfg.stride``.  With ``cfg.crop`` each step sees a random
    window of that size of each image, masked as the whole image would be.
    """
    h, w = np.asarray(images).shape[1:3]
    if h % cfg.stride or w % cfg.stride:
        raise ValueError(f"image size {h}x{w} is not divisible by the backbone stride {cfg.stride}")
    with seeded(seed, "backbone-init"):
        model = MaskedAutoencoder(ResNetBackbone(cfg))
    augment = PatchMask(cfg.mask_ratio, cfg.mask_patch)
    if cfg.crop:
        augment = RandomCrop(cfg.crop, then=augment)
    _fit(model, images, cfg, seed, out_dir, progress, "backbone", augment, device=device)
    return model.backbone.freeze()


TRAINERS: dict[str, Callable[..., nn.Module]] = {"progress_encoder": train_vae, "backbone": train_backbone}
"""Frozen-encoder stage name -> its pretraining function."""


def pretrain_encoder(kind: str, images: np.ndarray, cfg: VAEConfig | BackboneConfig, seed: int,
                     out_dir: str | Path, profile: str, device: torch.device | None = None) -> str:
    """Pretrain encoder ``kind`` (a key of TRAINERS) on ``images`` on ``device`` (default cpu) and
    write ``out_dir``:
    ``model/`` (the frozen encoder), ``run/`` (the loop's curves and metrics) and
    ``summary.json``.  Returns the weights' fingerprint."""
    out_dir = Path(out_dir)
    tmp = out_dir.with_name(out_dir.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    log.info("pretraining %s on %d keyframe images %s", kind, len(images), images.shape[1:])
    device = device or torch.device("cpu")
    model = TRAINERS[kind](images, cfg, seed, out_dir=tmp / "run", device=device)
    fp = save_encoder(model, tmp / "model")
    write_json(tmp / "summary.json", dict(kind=kind, profile=profile, images=int(len(images)), seed=seed,
                                          device=describe(device), fingerprint=fp))
    # Checkpoints are for resuming and timing is wall-clock: neither is a deterministic result.
    shutil.rmtree(tmp / "run" / "checkpoints", ignore_errors=True)
    (tmp / "run" / "timing.json").unlink(missing_ok=True)
    if out_dir.exists():
        shutil.rmtree(out_dir)
    tmp.rename(out_dir)
    return fp
