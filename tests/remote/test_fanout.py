"""scripts/fanout.py: its stage selection, and a fan-out of the tiny pipeline's ``train@``
stages through submitit's local executor (one process per job, as SLURM runs them), collected
afterwards in a fresh clone from the run-cache (no simulator; seconds)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from remote_kit import (
    base_env,
    lock_outs,
    push,
    restore_from_remote,
    run,
    tiny_repo,
    use_local_remote,
)

ROOT = Path(__file__).resolve().parents[2]
FANOUT = ROOT / "scripts" / "fanout.py"


def _fanout():
    spec = importlib.util.spec_from_file_location("fanout", FANOUT)
    module = importlib.util.module_from_spec(spec)
    sys.modules["fanout"] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def test_help() -> None:
    r = subprocess.run([sys.executable, str(FANOUT), "--help"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "PATTERN" in r.stdout and "docs/cluster.md" in r.stdout


def test_select_keeps_dvc_yaml_order_and_names_unknown_patterns() -> None:
    fanout = _fanout()
    stages = ["data", "train@a", "train@b", "eval@a"]
    assert fanout.select(stages, ["train@*"]) == ["train@a", "train@b"]
    assert fanout.select(stages, ["eval@a", "data"]) == ["data", "eval@a"]
    with pytest.raises(SystemExit, match=r"'offline@\*' matches no stage; stages: data, train@a"):
        fanout.select(stages, ["train@*", "offline@*"])


def test_lists_this_projects_train_stages() -> None:
    runs = yaml.safe_load((ROOT / "params.yaml").read_text())["train_runs"]["runs"]
    stages = _fanout().list_stages(ROOT)
    assert [s for s in stages if s.startswith("train@")] == [f"train@{r}" for r in runs]


def test_local_fanout_then_collect(tmp_path: Path) -> None:
    """Clone A runs the upstream stage and pushes it; the fan-out's jobs restore it from the
    run-cache, each run its train@ stage and push; a fresh clone then restores all three."""
    env = base_env()
    a, remote = tmp_path / "a", tmp_path / "remote"
    tiny_repo(a, ROOT, env)
    run(["dvc", "repro", "data"], a, env)
    use_local_remote(a, remote, env)
    push(a, env)
    r = subprocess.run([sys.executable, str(FANOUT), "--repo", str(a), "--workdir",
                        str(tmp_path / "fan"), "--cluster", "local", "--cpus-per-task", "1",
                        "train@*"], cwd=a, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    for stage in ("train@a", "train@b"):
        assert f"{stage}: ran ['{stage}']; restored from the run-cache ['data']" in r.stdout, \
            r.stdout

    c = tmp_path / "c"
    run(["git", "clone", "-q", str(a), str(c)], tmp_path, env)
    use_local_remote(c, remote, env)
    got = restore_from_remote(c, ["train@a", "train@b"], env, tmp_path / "stub")
    assert sorted(got.restored) == ["data", "train@a", "train@b"], got.log
    jobs = next((tmp_path / "fan").glob("*/train_a"))  # <workdir>/<commit>/<stage>
    assert lock_outs(c / "dvc.lock", ["train@a"]) == lock_outs(jobs / "dvc.lock", ["train@a"])
