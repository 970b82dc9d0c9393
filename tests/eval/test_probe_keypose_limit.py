"""scripts/probe_keypose_limit.py: the successes a per-task keypose limit loses and the keyposes it keeps."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "probe_keypose_limit.py"


def _module():
    spec = importlib.util.spec_from_file_location("probe_keypose_limit", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_limit_table_counts_late_successes_and_truncated_keyposes():
    probe = _module()
    episodes = pd.DataFrame({
        "task": ["a", "a", "a", "b", "b"],
        "keyposes_used": [3, 7, 25, 12, 20],
        "success": [1, 1, 0, 1, 0],
    })
    table = probe.limit_table(episodes, {"a": 3, "b": 6}, 25, [2.0], [0, 2])
    # factor 2, extra 0: limits a 6, b 12 -> the 7-keypose success of a is lost; kept 3+6+6+12+12
    r0 = table.iloc[0]
    assert (r0.lost, r0.successes, r0.keyposes, r0.kept) == (1, 3, 67, 39)
    assert r0.lost_pts == pytest.approx(20.0)
    # extra 2: limits a 8, b 14 -> nothing lost; kept 3+7+8+12+14
    r1 = table.iloc[1]
    assert (r1.lost, r1.kept) == (0, 44)


def test_limit_never_exceeds_max_keyposes_and_unknown_tasks_are_refused():
    probe = _module()
    episodes = pd.DataFrame({"task": ["a"], "keyposes_used": [25], "success": [1]})
    assert probe.limit_table(episodes, {"a": 20}, 25, [2.0], [0]).iloc[0].lost == 0
    with pytest.raises(ValueError, match="no demo length"):
        probe.limit_table(pd.DataFrame({"task": ["z"], "keyposes_used": [1], "success": [1]}), {"a": 3}, 25,
                          [1.0], [0])


def test_demo_lengths_read_the_keypose_index(tmp_path):
    probe = _module()
    (tmp_path / "a").mkdir()
    np.save(tmp_path / "a" / "keypose_index.npy", np.array([0, 1, 2, 0, 1, 2], dtype=np.int64))
    assert probe.demo_lengths(tmp_path, ["a"]) == {"a": 3}
    with pytest.raises(FileNotFoundError, match="keyposes@b"):
        probe.demo_lengths(tmp_path, ["b"])


def test_help_works():
    ok = subprocess.run([sys.executable, str(SCRIPT), "--help"], capture_output=True, text=True, cwd=ROOT)
    assert ok.returncode == 0 and "per-task keypose limits" in ok.stdout
