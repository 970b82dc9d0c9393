"""Body of the ``offline@<variant>-<seed>`` stage: the offline keypose metric on the validation demos."""

from __future__ import annotations

import logging
import shutil
from pathlib import Path

import numpy as np
import torch

from hypertasr.config.params import Params
from hypertasr.config.schema import to_dict
from hypertasr.data.dataset import build_dataset
from hypertasr.devices import describe, resolve_device
from hypertasr.encoders.frozen import load_frozen_encoders
from hypertasr.eval.checks import check_run
from hypertasr.eval.offline import SAMPLE_COLUMNS, predict_samples, score, summarise
from hypertasr.eval.policy_adapter import load_trained_policy
from hypertasr.eval.records import write_csv
from hypertasr.io.jsonfile import write_json
from hypertasr.models.variants import get_variant

log = logging.getLogger(__name__)


def run_offline(params: Params, variant: str, seed: int, run_dir: str | Path, out_dir: str | Path, *,
                val_root: str | Path = "data/val/keyposes", encoders_root: str | Path = "data/encoders",
                language_dir: str | Path = "data/language") -> dict:
    """Score the trained run ``run_dir`` of ``variant`` (train seed ``seed``) on every validation
    keypose sample; writes ``out_dir`` (samples.csv, metrics.json, config.json), returns the metrics."""
    run_dir = check_run(run_dir)
    torch.set_num_threads(1)
    backbone, progress = load_frozen_encoders(encoders_root)
    dataset = build_dataset(params, progress, val_root, language_dir, paradigm=get_variant(variant).paradigm)
    device = resolve_device(params.device)
    policy = load_trained_policy(params, variant, run_dir, backbone, device)
    log.info("offline %s-%d: %s", variant, seed, dataset.describe())
    preds = predict_samples(policy, dataset)
    scores = score(preds, params.offline)
    task = np.concatenate([[t] * len(dataset.task_range(t)) for t in params.tasks])
    ident = {k: np.concatenate([np.load(Path(val_root) / t / f"{k}.npy") for t in params.tasks])
             for k in ("episode", "keypose_index")}
    metrics = {"variant": variant, "train_seed": int(seed), "profile": params.profile,
               **summarise(scores, task, ident["episode"], params.tasks)}

    out_dir = Path(out_dir)
    if out_dir.exists():
        shutil.rmtree(out_dir)
    out_dir.mkdir(parents=True)
    rows = [{"task": task[i], "episode": int(ident["episode"][i]), "keypose_index": int(ident["keypose_index"][i]),
             "pos_err_cm": f"{scores['pos_err_cm'][i]:.3f}", "rot_err_deg": f"{scores['rot_err_deg'][i]:.2f}",
             **{k: int(scores[k][i]) for k in ("gripper_ok", "gripper_change", "hit", "noop")}}
            for i in range(len(task))]
    write_csv(out_dir / "samples.csv", SAMPLE_COLUMNS, rows)
    write_json(out_dir / "metrics.json", metrics)
    write_json(out_dir / "config.json", {"variant": variant, "train_seed": int(seed), "profile": params.profile,
                                         "run_dir": run_dir.as_posix(), "device": describe(device),
                                         "offline": to_dict(params.offline),
                                         "checkpoint_fingerprint": (run_dir / "fingerprint.txt").read_text().strip()})
    log.info("offline %s-%d: hit rate %.3f, open-loop demo success %.3f", variant, seed,
             metrics["mean"]["hit_rate"], metrics["mean"]["open_loop_success"])
    return metrics
