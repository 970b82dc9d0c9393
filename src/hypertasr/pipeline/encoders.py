"""Bodies of the frozen-encoder stages: language, progress_encoder, backbone."""

from __future__ import annotations

import logging
import shutil
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hypertasr.config import Params
from hypertasr.io import write_json

log = logging.getLogger(__name__)


def suite_instructions(tasks: Sequence[str]) -> list[str]:
    """Every variation's instruction of every task (eval episodes may draw any variation)."""
    from hypertasr.sim.registry import env_class

    return sorted({v.instruction for t in tasks for v in env_class(t).variations()})


def run_language(params: Params, out_dir: str | Path) -> dict:
    from hypertasr.encoders.language import write_embeddings

    out_dir = Path(out_dir)
    instructions = suite_instructions(params.tasks)
    log.info("embedding %d instructions with frozen MiniLM", len(instructions))
    index = write_embeddings(instructions, out_dir, max_length=params.language.max_length)
    return index


def keyframe_images(tasks: Sequence[str], keyposes_root: str | Path) -> np.ndarray:
    """(N, H, W, 3) uint8: every keyframe observation of every task, in task order."""
    return np.concatenate([np.load(Path(keyposes_root) / t / "rgb.npy") for t in tasks])


def _train_frozen(kind: str, params: Params, keyposes_root: str | Path, out_dir: str | Path) -> str:
    from hypertasr.encoders.backbone import train_backbone
    from hypertasr.encoders.io import save_encoder
    from hypertasr.encoders.vae import train_vae

    out_dir = Path(out_dir)
    tmp = out_dir.with_name(out_dir.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    images = keyframe_images(params.tasks, keyposes_root)
    log.info("pretraining %s on %d keyframe images %s", kind, len(images), images.shape[1:])
    if kind == "progress_encoder":
        model = train_vae(images, params.progress_encoder, params.seed, out_dir=tmp / "run")
    else:
        model = train_backbone(images, params.backbone, params.seed, out_dir=tmp / "run")
    fp = save_encoder(model, tmp / "model")
    write_json(tmp / "summary.json", dict(kind=kind, profile=params.profile, images=int(len(images)),
                                          seed=params.seed, fingerprint=fp))
    # Checkpoints are for resuming and timing is wall-clock: neither is a deterministic result.
    shutil.rmtree(tmp / "run" / "checkpoints", ignore_errors=True)
    (tmp / "run" / "timing.json").unlink(missing_ok=True)
    if out_dir.exists():
        shutil.rmtree(out_dir)
    tmp.rename(out_dir)
    return fp


def run_progress_encoder(params: Params, keyposes_root: str | Path, out_dir: str | Path) -> str:
    return _train_frozen("progress_encoder", params, keyposes_root, out_dir)


def run_backbone(params: Params, keyposes_root: str | Path, out_dir: str | Path) -> str:
    return _train_frozen("backbone", params, keyposes_root, out_dir)
