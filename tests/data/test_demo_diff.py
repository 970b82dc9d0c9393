"""demo-diff: the first step at which two demo folders' env states differ, and by how much."""

import json
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from hypertasr.data.demo_diff import diff_demo_folders
from hypertasr.data.trajectories import TrajectoryError

ROOT = Path(__file__).resolve().parents[2]


def _demo(folder: Path, cube: np.ndarray, frames: int = 11, seeds=(7,)) -> Path:
    folder.mkdir(parents=True)
    with h5py.File(folder / "trajectory.h5", "w") as f:
        for i, _ in enumerate(seeds):
            g = f.create_group(f"traj_{i}")
            g["actions"] = np.zeros((frames - 1, 8), np.float32)
            g["env_states/actors/cube"] = cube[:frames]
            g["env_states/articulations/panda"] = np.ones((frames, 31), np.float32)
    (folder / "episodes.json").write_text(json.dumps(
        {"task": "pick_cube", "demos": len(seeds), "attempts": len(seeds), "skipped": [],
         "episodes": [{"seed": s} for s in seeds]}))
    return folder


def test_first_differing_step_and_size(tmp_path):
    cube = np.random.default_rng(0).normal(size=(11, 13)).astype(np.float32)
    moved = cube.copy()
    moved[5, 2] += 3e-4
    moved[8:, 0] += 0.01
    a, b = _demo(tmp_path / "a", cube), _demo(tmp_path / "b", moved)
    notes, (d,) = diff_demo_folders(a, b)
    assert notes == []
    assert d.first_step == 5 and d.arrays == ["env_states/actors/cube"]
    assert d.max_abs_first == pytest.approx(3e-4, rel=1e-2)
    assert d.max_abs == pytest.approx(0.01, rel=1e-3)
    assert "first differs at step 5" in d.describe()


def test_identical_and_length_mismatch(tmp_path):
    cube = np.zeros((11, 13), np.float32)
    a, b = _demo(tmp_path / "a", cube), _demo(tmp_path / "b", cube)
    notes, (d,) = diff_demo_folders(a, b)
    assert not notes and d.identical
    c = _demo(tmp_path / "c", cube, frames=9)
    _, (d,) = diff_demo_folders(a, c)
    assert not d.identical and d.first_step is None
    assert "identical over the common frames; lengths 11 vs 9 frames" in d.describe()


def test_cli_exit_codes_and_corrupt_file(tmp_path):
    cube = np.zeros((11, 13), np.float32)
    a = _demo(tmp_path / "a", cube)
    b = _demo(tmp_path / "b", cube + 1, seeds=(8,))
    run = [sys.executable, "-m", "hypertasr", "demo-diff"]
    same = subprocess.run([*run, str(a), str(a)], capture_output=True, text=True, cwd=ROOT)
    assert same.returncode == 0 and "identical" in same.stdout
    diff = subprocess.run([*run, str(a), str(b)], capture_output=True, text=True, cwd=ROOT)
    assert diff.returncode == 1 and "episode seeds: [7] vs [8]" in diff.stdout and "step 0" in diff.stdout
    (b / "trajectory.h5").write_bytes(b"not an h5 file")
    with pytest.raises(TrajectoryError, match="trajectory.h5"):
        diff_demo_folders(a, b)
    bad = subprocess.run([*run, str(a), str(b)], capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and bad.stderr.startswith("error:") and "Traceback" not in bad.stderr
