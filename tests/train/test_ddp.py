"""Data-parallel training (train.world_size) on gloo, through torchrun as the train stage runs it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from ddp_worker import LinearPolicy
from train_dummies import DummyDataset

from hypertasr.config import ParamsError, TrainConfig
from hypertasr.train.checkpoint import checkpoint_path
from hypertasr.train.distributed import SINGLE, DistContext, shard, torchrun_command

HERE = Path(__file__).resolve().parent
WORKER = HERE / "ddp_worker.py"


def _run(out: Path, world_size: int, *extra: str) -> None:
    argv = [str(WORKER), str(out), "--world-size", str(world_size), *extra]
    cmd = torchrun_command(world_size, argv) if world_size > 1 else [sys.executable, *argv]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]),
           "OMP_NUM_THREADS": "1"}
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, f"{' '.join(cmd)} failed:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"


def _weights(out: Path) -> dict[str, torch.Tensor]:
    return torch.load(out / "weights.pt", weights_only=True)


def _final(out: Path) -> dict[str, float]:
    return json.loads((out / "metrics.json").read_text())["final_losses"]


@pytest.mark.parametrize("optimizer", ["adam"])  # 3DDA's, the paradigm the paper trains data-parallel
def test_world_size_2_matches_world_size_1_at_the_same_global_batch(tmp_path, optimizer):
    _run(tmp_path / "ws1", 1, "--optimizer", optimizer)
    _run(tmp_path / "ws2", 2, "--optimizer", optimizer)
    w1, w2 = _weights(tmp_path / "ws1"), _weights(tmp_path / "ws2")
    assert w1.keys() == w2.keys()
    for k in w1:
        torch.testing.assert_close(w2[k], w1[k], rtol=1e-4, atol=1e-5, msg=lambda m, k=k: f"{k}: {m}")
    # the logged losses are the mean over the ranks' halves: the whole batch's mean
    f1, f2 = _final(tmp_path / "ws1"), _final(tmp_path / "ws2")
    for k in ("total", "mse", "grad_norm"):
        assert f2[k] == pytest.approx(f1[k], rel=1e-4), k
    # and training moved the weights far: the comparison is not between two untrained models
    torch.manual_seed(0)
    policy, data = LinearPolicy(), DummyDataset()
    full = {"x": data.x, "y": data.y}
    with torch.no_grad():
        before = float(policy.compute_loss(full)["total"])
        policy.load_state_dict(w2)
        assert float(policy.compute_loss(full)["total"]) < 0.8 * before


def test_two_runs_at_world_size_2_are_bit_identical_and_resume_under_ddp(tmp_path):
    # The dummy policy draws dropout and noise inside compute_loss: each rank from its own stream.
    # Run b stops at step 20 (a checkpoint) and is rerun: it resumes, and the two runs (three
    # torchrun launches) must end bit-identical.
    _run(tmp_path / "a", 2, "--policy", "dummy")
    fa = (tmp_path / "a" / "fingerprint.txt").read_text()
    _run(tmp_path / "b", 2, "--policy", "dummy", "--stop-at", "20")
    assert not (tmp_path / "b" / "fingerprint.txt").exists()
    assert [checkpoint_path(tmp_path / "b" / "checkpoints", 20)] == list((tmp_path / "b" / "checkpoints").glob("step_*.pt"))
    _run(tmp_path / "b", 2, "--policy", "dummy")
    assert (tmp_path / "b" / "fingerprint.txt").read_text() == fa
    assert (tmp_path / "a" / "metrics.json").read_bytes() == (tmp_path / "b" / "metrics.json").read_bytes()


def test_shard_slices_per_sample_entries_only():
    batch = {"x": torch.arange(8.0).view(8, 1), "names": list("abcdefgh"), "k": torch.eye(3), "s": 5}
    ctx = DistContext(rank=1, world_size=2, local_rank=1)
    out = shard(batch, ctx, batch_size=8)
    assert out["x"].flatten().tolist() == [4.0, 5.0, 6.0, 7.0]
    assert out["names"] == list("efgh")
    assert torch.equal(out["k"], torch.eye(3)) and out["s"] == 5
    assert shard(batch, SINGLE, 8) is batch


def test_world_size_must_divide_the_batch():
    with pytest.raises(ParamsError, match=r"train\.batch_size.*multiple of world_size=3"):
        TrainConfig(batch_size=8, world_size=3).validate("train")
    with pytest.raises(ParamsError, match=r"train\.world_size"):
        TrainConfig(world_size=0).validate("train")


@pytest.mark.parametrize("stage_args", [["--run", "3dda-0"], ["--variant", "3dda", "--seed", "0"]])
def test_torchrun_passes_the_train_stage_arguments_through(stage_args):
    """The train stage's own arguments reach the rerun script unchanged: torchrun's parser must not
    read them as its options (``--run`` abbreviates its ``--run-path``)."""
    from torch.distributed.run import get_args_parser

    cmd = torchrun_command(2, ["stages/train.py", *stage_args])
    assert cmd[1:3] == ["-m", "torch.distributed.run"]
    args = get_args_parser().parse_args(cmd[3:])
    assert (args.nproc_per_node, args.training_script, args.training_script_args) == (
        "2", "stages/train.py", stage_args)
