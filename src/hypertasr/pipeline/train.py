"""Body of the ``train@<variant>-<seed>`` stage.

On ``params.device`` (``hypertasr.devices``), and at ``train.world_size > 1`` as one rank of a
torchrun process group (``hypertasr.train.distributed``): every rank builds the same policy and
data, rank 0 alone writes the outputs."""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
from pathlib import Path

import torch

from hypertasr.config.params import Params
from hypertasr.config.schema import to_dict
from hypertasr.config.train import TrainConfig
from hypertasr.data.dataset import build_dataset
from hypertasr.devices import describe, resolve_device
from hypertasr.encoders.frozen import load_frozen_encoders
from hypertasr.io.fingerprint import fingerprint
from hypertasr.io.jsonfile import read_json, write_json
from hypertasr.models.builder import build_policy
from hypertasr.models.policy import count_parameters
from hypertasr.models.variants import get_variant
from hypertasr.train.distributed import barrier, destroy, init_process_group
from hypertasr.train.loop import train

log = logging.getLogger(__name__)

CHECKPOINT_ROOT = Path("runs/checkpoints")
"""Resumable checkpoints live outside the stage outputs, so DVC's clean-up before a rerun
does not delete them and a killed run resumes where it stopped."""


def resume_key(policy: torch.nn.Module, params: Params, cfg: TrainConfig, data: dict,
               paradigm: str | None = None) -> str:
    """The key of a run's checkpoints: a checkpoint is only resumed by the very same run, with the
    same initial weights (architecture, seed, frozen encoders), model and training config, data,
    augmentation and code (a changed loss leaves the initial weights as they were, and must not
    pick up a finished run of the old code)."""
    return hashlib.sha256(json.dumps(dict(init=fingerprint(policy.state_dict()), train=to_dict(cfg),
                                          model=to_dict(params.model_config(paradigm)), code=source_digest(),
                                          data=data, augment=params.train_augment_shift,
                                          augment_yaw=params.train_augment_yaw_deg),
                                     sort_keys=True).encode()).hexdigest()[:16]


def source_digest(root: str | Path | None = None) -> str:
    """SHA-256 over the Python sources under ``root`` (default: this package), by relative path
    and bytes in path order: the code a resumable checkpoint must have been written by."""
    root = Path(__file__).resolve().parents[1] if root is None else Path(root)
    h = hashlib.sha256()
    for f in sorted(root.rglob("*.py")):
        h.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def run_train(params: Params, variant: str, seed: int, out_dir: str | Path, timing_path: str | Path,
              encoders_root: str | Path = "data/encoders", keyposes_root: str | Path = "data/keyposes",
              language_dir: str | Path = "data/language", checkpoint_root: str | Path = CHECKPOINT_ROOT) -> dict:
    """Train one variant with one seed; writes weights, fingerprint, curves and metrics to ``out_dir``
    and the wall-clock measurements to ``timing_path``."""
    cfg = params.train_config(variant)
    device = resolve_device(params.device, int(os.environ.get("LOCAL_RANK", "0")))
    dist = init_process_group(cfg.world_size, device)
    try:
        return _run_train(params, variant, seed, Path(out_dir), Path(timing_path), Path(encoders_root),
                          keyposes_root, language_dir, Path(checkpoint_root), cfg, device, dist)
    finally:
        destroy(dist)


def _run_train(params, variant, seed, out_dir, timing_path, encoders_root, keyposes_root, language_dir,
               checkpoint_root, cfg, device, dist) -> dict:
    spec = get_variant(variant)
    torch.set_num_threads(cfg.num_threads)
    backbone, progress = load_frozen_encoders(encoders_root)
    # The frozen 2D backbone's features are computed once per sample when the variant reads them.
    dataset = build_dataset(params, progress, keyposes_root, language_dir,
                            backbone=backbone if spec.uses_backbone else None, paradigm=spec.paradigm)
    log.info("train %s seed %d: %s", variant, seed, dataset.describe())
    torch.manual_seed(seed)
    policy = build_policy(spec, params.model_config(spec.paradigm), backbone=backbone)

    if dist.is_main and out_dir.exists():
        shutil.rmtree(out_dir)
    barrier(dist)
    ckpt_dir = checkpoint_root / f"{variant}-{seed}" / resume_key(policy, params, cfg, dataset.describe(), spec.paradigm)
    shift, yaw = params.train_augment_shift, params.train_augment_yaw_deg
    result = train(policy.to(device), dataset, cfg, out_dir, seed, ckpt_dir=ckpt_dir,
                   augment=dataset.augmentation(shift, yaw) if shift or yaw else None,
                   desc=f"train {variant}-{seed}", dist=dist)
    if not dist.is_main:
        return dict(result=result, metrics={})
    timing_path.parent.mkdir(parents=True, exist_ok=True)
    shutil.move(str(out_dir / "timing.json"), timing_path)
    metrics = read_json(out_dir / "metrics.json")
    metrics.update(variant=variant, seed=seed, profile=params.profile, paradigm=spec.paradigm,
                   parameters=count_parameters(policy), trainable_parameters=count_parameters(policy, True))
    write_json(out_dir / "metrics.json", metrics)
    write_json(out_dir / "config.json", dict(variant=variant, seed=seed, profile=params.profile,
                                             device=describe(device), train=to_dict(cfg),
                                             model=to_dict(params.model_config(spec.paradigm))))
    return dict(result=result, metrics=metrics)
