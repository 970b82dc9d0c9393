"""Body of the ``progress_encoder`` stage."""

from __future__ import annotations

from pathlib import Path

from hypertasr.config.params import Params
from hypertasr.data.dataset import keyframe_images
from hypertasr.devices import resolve_device
from hypertasr.train.encoders import pretrain_encoder


def run_progress_encoder(params: Params, keyposes_root: str | Path, out_dir: str | Path) -> str:
    """Pretrain the progress VAE on every keyframe image and freeze it into ``out_dir``; returns its
    fingerprint.  Runs on params ``device``."""
    return pretrain_encoder("progress_encoder", keyframe_images(params.tasks, keyposes_root),
                            params.progress_encoder, params.seed, out_dir, params.profile,
                            resolve_device(params.device))
