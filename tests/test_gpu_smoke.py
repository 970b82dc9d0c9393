"""GPU smoke test: the train stage's body trains a few steps on CUDA and the eval stage's body runs
one episode with that policy on CUDA, on one task of the toy profile (demos, keyposes, language
and both frozen encoders made here first).

Marked ``gpu``: without a CUDA GPU it skips and says so.  ``HYPERTASR_SMOKE_DEVICE=cpu`` runs the
same path on the CPU (to check the test itself on a machine without a GPU).
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import pytest
import torch

from hypertasr.config import from_dict
from hypertasr.config.params import Params
from hypertasr.profiles import resolve_profile

ROOT = Path(__file__).resolve().parents[1]
DEVICE = os.environ.get("HYPERTASR_SMOKE_DEVICE", "cuda")
TASK, VARIANT = "pick_cube", "3dda_hypertasr"

pytestmark = [
    pytest.mark.gpu,
    pytest.mark.sim,
    pytest.mark.skipif(DEVICE == "cuda" and not torch.cuda.is_available(),
                       reason=f"no CUDA GPU: torch {torch.__version__} (CUDA {torch.version.cuda}) sees none; "
                              "the GPU smoke test runs on a GPU machine after `make setup TORCH=cuda`"),
]


def test_train_and_evaluate_one_episode_on_the_device(tmp_path):
    from hypertasr.pipeline.backbone import run_backbone
    from hypertasr.pipeline.demos import run_demos
    from hypertasr.pipeline.eval import run_eval
    from hypertasr.pipeline.keyposes import run_keyposes
    from hypertasr.pipeline.language import run_language
    from hypertasr.pipeline.progress_encoder import run_progress_encoder
    from hypertasr.pipeline.train import run_train

    toy = from_dict(Params, resolve_profile("toy", ROOT))
    params = dataclasses.replace(toy, tasks=(TASK,), device=DEVICE,
                                 report=dataclasses.replace(toy.report, saliency_tasks=(TASK,)),
                                 variants={**toy.variants, VARIANT: {**toy.variants[VARIANT], "steps": 3}})
    d = tmp_path
    run_demos(params, TASK, d / "demos" / TASK)
    run_keyposes(params, TASK, d / "demos" / TASK, d / "keyposes" / TASK)
    run_language(params, d / "language")
    run_progress_encoder(params, d / "keyposes", d / "encoders" / "progress_encoder")
    run_backbone(params, d / "keyposes", d / "encoders" / "backbone")
    run_train(params, VARIANT, 0, d / "train", d / "timing" / "train.json", encoders_root=d / "encoders",
              keyposes_root=d / "keyposes", language_dir=d / "language", checkpoint_root=d / "ckpt")
    config = json.loads((d / "train" / "config.json").read_text())
    assert config["device"].startswith(DEVICE), config["device"]
    assert json.loads((d / "train" / "metrics.json").read_text())["steps"] == 3
    metrics = run_eval(params, VARIANT, 0, d / "train", d / "eval", d / "timing" / "eval.json",
                       language_dir=d / "language", encoders_root=d / "encoders", tasks=[TASK], seeds=[0],
                       episodes_per_task=1, max_keyposes=2, workers=1)
    rows = (d / "eval" / "episodes.csv").read_text().strip().splitlines()
    assert len(rows) == 2, rows  # header + the one episode, a success or a recorded failure
    assert json.loads((d / "eval" / "config.json").read_text())["device"].startswith(DEVICE)
    assert metrics["variant"] == VARIANT
