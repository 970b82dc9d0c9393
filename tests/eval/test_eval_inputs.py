"""Bad eval input fails before any episode, naming what is wrong; the stage exits 2."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from hypertasr.config import load_params
from hypertasr.errors import InputError
from hypertasr.eval.checks import check_eval_inputs, with_eval_overrides
from hypertasr.pipeline.eval import run_eval

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def params():
    return load_params(ROOT / "params.yaml")


def test_missing_checkpoint(params, tmp_path):
    with pytest.raises(InputError, match=r"checkpoint .*nope-0/model.safetensors is missing"):
        check_eval_inputs(params, tmp_path / "nope-0", tmp_path / "language", tmp_path / "encoders")


def test_unknown_task(params, tmp_path):
    with pytest.raises(InputError, match="unknown task 'fold_towel'"):
        run_eval(params, "3dda", 0, tmp_path / "nope-0", tmp_path / "out", tmp_path / "t.csv", tasks=["fold_towel"])
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("override, key", [({"seeds": [0, 0]}, "eval.seeds"),
                                           ({"seeds": [2_000_000]}, "eval.seeds[0]"),
                                           ({"episodes_per_task": 5000}, "eval.episodes_per_task")])
def test_bad_overrides(params, tmp_path, override, key):
    with pytest.raises(InputError, match=key.replace("[", r"\[").replace("]", r"\]")):
        run_eval(params, "3dda", 0, tmp_path / "nope-0", tmp_path / "out", tmp_path / "t.csv", **override)
    assert with_eval_overrides(params) is params


def _stage(tmp_path: Path, eval_section: dict | None, *args: str) -> subprocess.CompletedProcess:
    data = yaml.safe_load((ROOT / "params.yaml").read_text())
    if eval_section is not None:
        data["eval"] = {**data["eval"], **eval_section}
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(data))
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    return subprocess.run([sys.executable, str(ROOT / "stages" / "eval.py"), *args], cwd=tmp_path, env=env,
                          capture_output=True, text=True)


def test_stage_exits_2_on_demo_seed_overlap(tmp_path):
    r = _stage(tmp_path, {"seeds": [0, 10_000_000]}, "--run", "3dda-0")
    assert r.returncode == 2 and "eval.seeds[1]" in r.stderr, r.stderr


def test_stage_exits_2_on_missing_checkpoint(tmp_path):
    r = _stage(tmp_path, None, "--run", "3dda-0")
    assert r.returncode == 2 and "runs/train/3dda-0/model.safetensors is missing" in r.stderr, r.stderr
    assert not (tmp_path / "runs" / "eval").exists()


def test_stage_help():
    r = subprocess.run([sys.executable, str(ROOT / "stages" / "eval.py"), "--help"], capture_output=True, text=True,
                       env={**os.environ, "PYTHONPATH": str(ROOT / "src")})
    assert r.returncode == 0 and "eval@<variant>-<seed>" in r.stdout
    r = subprocess.run([sys.executable, str(ROOT / "stages" / "oracle.py"), "--help"], capture_output=True,
                       text=True, env={**os.environ, "PYTHONPATH": str(ROOT / "src")})
    assert r.returncode == 0 and "max(`eval.max_keyposes`" in r.stdout
