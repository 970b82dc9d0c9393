"""A run killed with SIGKILL mid-training and rerun ends bit-identical to an uninterrupted run."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from train_dummies import DummyDataset, jitter, make_policy, small_cfg

from hypertasr.train.checkpoint import latest_checkpoint
from hypertasr.train.loop import train

SCRIPT = Path(__file__).with_name("train_dummies.py")
STEPS = 60


def _cmd(out: Path, sleep: float) -> list[str]:
    return [sys.executable, str(SCRIPT), str(out), "--steps", str(STEPS), "--sleep", str(sleep)]


def test_sigkill_then_rerun_matches_straight_run(tmp_path):
    straight = train(make_policy(), DummyDataset(), small_cfg(steps=STEPS, optimizer="lamb", checkpoint_every=7,
                                                               log_every=3),
                     tmp_path / "straight", seed=3, augment=jitter, progress=False)
    out = tmp_path / "killed"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    proc = subprocess.Popen(_cmd(out, sleep=0.05), env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            ckpt = latest_checkpoint(out / "checkpoints")
            if ckpt is not None and int(ckpt.name[5:-3]) >= 14:
                break
            assert proc.poll() is None, proc.stderr.read().decode()
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
        assert proc.wait(timeout=30) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
    killed_at = int(latest_checkpoint(out / "checkpoints").name[5:-3])
    assert 14 <= killed_at < STEPS and not (out / "model.safetensors").exists()
    rerun = subprocess.run(_cmd(out, sleep=0.0), env=env, capture_output=True, text=True, timeout=120)
    assert rerun.returncode == 0, rerun.stderr
    assert (out / "fingerprint.txt").read_text().strip() == straight.fingerprint
    for name in ["model.safetensors", "metrics.json", "live/plots/metrics/train/total.tsv"]:
        assert (out / name).read_bytes() == (tmp_path / "straight" / name).read_bytes(), name
