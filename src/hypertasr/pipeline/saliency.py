"""Body of the ``saliency@<variant>`` stage."""

from __future__ import annotations

import logging
from pathlib import Path

import torch

from hypertasr.config.params import Params
from hypertasr.data.dataset import build_dataset
from hypertasr.devices import describe, resolve_device
from hypertasr.encoders.frozen import load_frozen_encoders
from hypertasr.eval.policy_adapter import load_trained_policy
from hypertasr.eval.saliency import compute_saliency
from hypertasr.io.jsonfile import write_json
from hypertasr.models.variants import get_variant

log = logging.getLogger(__name__)


def run_saliency(params: Params, variant: str, out_dir: str | Path, train_root: str | Path = "runs/train",
                 encoders_root: str | Path = "data/encoders", keyposes_root: str | Path = "data/keyposes",
                 language_dir: str | Path = "data/language") -> list[Path]:
    """Attention maps of ``variant`` (train seed ``report.saliency_seed``) on the keyposes of episode
    ``report.saliency_episode`` of each task in ``report.saliency_tasks``: out_dir/<task>.npz."""
    cfg = params.report
    torch.set_num_threads(1)
    backbone, progress = load_frozen_encoders(encoders_root)
    dataset = build_dataset(params, progress, keyposes_root, language_dir, paradigm=get_variant(variant).paradigm)
    run = Path(train_root) / f"{variant}-{cfg.saliency_seed}"
    torch.manual_seed(0)  # the weights are loaded; the seed only fixes the unused initialisation
    device = resolve_device(params.device)
    policy = load_trained_policy(params, variant, run, backbone, device)
    out_dir = Path(out_dir)
    out = [compute_saliency(policy, dataset, t, cfg.saliency_episode, keyposes_root, out_dir / f"{t}.npz")
           for t in cfg.saliency_tasks]
    write_json(out_dir / "config.json", dict(variant=variant, train_run=run.as_posix(), profile=params.profile,
                                             tasks=list(cfg.saliency_tasks), episode=cfg.saliency_episode,
                                             device=describe(device)))
    log.info("saliency %s: %s", variant, ", ".join(p.name for p in out))
    return out
