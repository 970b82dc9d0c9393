"""The key a training run's checkpoints live under (``hypertasr.pipeline.train.resume_key``): a
checkpoint is resumed only by the same run of the same code."""

import dataclasses
import shutil
from pathlib import Path

import torch

from hypertasr.config.params import load_params
from hypertasr.pipeline.train import resume_key, source_digest

ROOT = Path(__file__).resolve().parents[2]


def test_the_key_follows_the_model_config_even_where_the_initial_weights_do_not():
    params = load_params(ROOT / "profiles" / "default.yaml")
    cfg = params.train_config("3dda")
    policy = torch.nn.Linear(2, 2)
    torch.nn.init.zeros_(policy.weight)
    data = {"num_samples": 3}
    key = resume_key(policy, params, cfg, data)
    assert key == resume_key(policy, params, cfg, data) and len(key) == 16
    reweighted = dataclasses.replace(params, model=dataclasses.replace(params.model, pointer_weight=2.0))
    assert resume_key(policy, reweighted, cfg, data) != key  # same weights at step 0, another loss
    assert resume_key(policy, params, dataclasses.replace(cfg, steps=cfg.steps + 1), data) != key
    assert resume_key(policy, params, cfg, {"num_samples": 4}) != key


def test_the_source_digest_changes_with_any_source_file(tmp_path):
    pkg = ROOT / "src" / "hypertasr"
    copy = tmp_path / "hypertasr"
    shutil.copytree(pkg, copy, ignore=shutil.ignore_patterns("__pycache__"))
    assert source_digest(copy) == source_digest() == source_digest(pkg)
    loss = copy / "models" / "pointcloud_policy.py"
    loss.write_text(loss.read_text() + "\n# a comment\n")
    assert source_digest(copy) != source_digest(pkg)
