"""stage.timed: every stage's wall and CPU seconds, written only when the stage succeeds."""

import json
import time

import pytest

from hypertasr import stage


def test_timed_writes_wall_and_cpu(tmp_path):
    root = tmp_path / "runs" / "timing" / "stages"  # not there yet: DVC removed it before the stage
    with stage.timed("train@gnfactor-0", root=root):
        # 50 ms of CPU work: os.times() counts whole clock ticks (10 ms), so a shorter burst can
        # read as 0 CPU seconds on a busy or fast machine.
        start = time.process_time()
        while time.process_time() - start < 0.05:
            sum(i * i for i in range(10_000))
    data = json.loads((root / "train@gnfactor-0.json").read_text())
    assert data["stage"] == "train@gnfactor-0"
    assert data["wall_s"] > 0 and data["cpu_s"] > 0
    assert set(data) == {"stage", "wall_s", "cpu_s"}  # no host name, path or timestamp


def test_failed_stage_writes_no_time(tmp_path):
    with pytest.raises(RuntimeError), stage.timed("eval@3dda-0", root=tmp_path):
        raise RuntimeError("episode crashed the stage")
    assert not (tmp_path / "eval@3dda-0.json").exists()
