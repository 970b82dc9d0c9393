import json
import random

import numpy as np
import pytest
import torch
from train_dummies import DummyDataset, jitter, make_policy, small_cfg

from hypertasr.io.fingerprint import fingerprint
from hypertasr.io.weights import load_weights
from hypertasr.seeding import step_seed
from hypertasr.train.checkpoint import latest_checkpoint
from hypertasr.train.live import strip_timestamps
from hypertasr.train.loop import train, update_step
from hypertasr.train.sampling import BalancedBatchOrder, BatchOrder

DETERMINISTIC = ["model.safetensors", "fingerprint.txt", "metrics.json", "train_config.json",
                 "live/metrics.json", "live/plots/metrics/train/total.tsv", "live/plots/metrics/train/mse.tsv",
                 "live/plots/metrics/train/l1.tsv", "live/plots/metrics/train/lr.tsv",
                 "live/plots/metrics/train/grad_norm.tsv"]


def _files(out):
    return {p.relative_to(out).as_posix(): p.read_bytes() for p in sorted(out.rglob("*"))
            if p.is_file() and "checkpoints" not in p.parts and p.name != "timing.json"}


def _run(tmp_path, name, cfg=None, **kw):
    out = tmp_path / name
    res = train(make_policy(), DummyDataset(), cfg or small_cfg(), out, seed=7, augment=jitter, progress=False, **kw)
    return out, res


def test_outputs_and_metrics(tmp_path):
    out, res = _run(tmp_path, "a")
    assert res.finished and res.step == 40 and res.resumed_from == 0
    for f in DETERMINISTIC + ["timing.json"]:
        assert (out / f).is_file(), f
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["param_count"] == (4 * 4 + 4) + (4 * 16 + 16) + (16 * 3 + 3)
    assert metrics["trainable_param_count"] == (4 * 16 + 16) + (16 * 3 + 3)
    assert metrics["fingerprint"] == (out / "fingerprint.txt").read_text().strip() == res.fingerprint
    assert set(metrics["final_losses"]) == {"total", "mse", "l1", "lr", "grad_norm"}
    timing = json.loads((out / "timing.json").read_text())
    assert timing["steps_timed"] == 40 and timing["s_per_1k_steps"] > 0
    rows = (out / "live/plots/metrics/train/total.tsv").read_text().splitlines()
    assert rows[0] == "step\ttotal" and len(rows) == 1 + 40 // 5
    assert [int(r.split("\t")[0]) for r in rows[1:]] == list(range(5, 41, 5))
    first, last = float(rows[1].split("\t")[1]), float(rows[-1].split("\t")[1])
    assert last < first
    # only the latest checkpoint is kept
    assert [p.name for p in (out / "checkpoints").iterdir()] == ["step_000000040.pt"]
    policy = load_weights(make_policy(seed=99), out)
    assert fingerprint(policy) == res.fingerprint


def test_two_runs_write_identical_bytes_and_no_timestamps(tmp_path):
    a, _ = _run(tmp_path, "a")
    b, _ = _run(tmp_path, "b")
    fa, fb = _files(a), _files(b)
    assert fa.keys() == fb.keys() and set(DETERMINISTIC) <= fa.keys()
    for k in fa:
        assert fa[k] == fb[k], k
    for k, v in fa.items():
        if k.startswith("live/"):
            assert b"timestamp" not in v, k


@pytest.mark.parametrize("optimizer", ["adam", "adamw", "lamb"])
def test_stop_and_resume_is_bit_identical(tmp_path, optimizer):
    cfg = small_cfg(optimizer=optimizer, weight_decay=0.01)
    _, straight = _run(tmp_path, "straight", cfg)
    out = tmp_path / "resumed"
    stopped = train(make_policy(), DummyDataset(), cfg, out, seed=7, augment=jitter, progress=False, stop_at=23)
    assert not stopped.finished and stopped.step == 23 and not (out / "model.safetensors").exists()
    assert latest_checkpoint(out / "checkpoints").name == "step_000000023.pt"
    # a fresh process would build the policy from scratch: different init, overwritten by the checkpoint
    resumed = train(make_policy(seed=5), DummyDataset(), cfg, out, seed=7, augment=jitter, progress=False)
    assert resumed.finished and resumed.resumed_from == 23
    assert resumed.fingerprint == straight.fingerprint
    a = torch.load(tmp_path / "straight/checkpoints/step_000000040.pt", weights_only=True)
    b = torch.load(out / "checkpoints/step_000000040.pt", weights_only=True)
    assert fingerprint(a["optimizer"]) == fingerprint(b["optimizer"])
    assert fingerprint(a["model"]) == fingerprint(b["model"])
    fa, fb = _files(tmp_path / "straight"), _files(out)
    for k in fa:
        assert fa[k] == fb[k], k


def test_rerun_after_finish_is_a_noop_with_same_outputs(tmp_path):
    out, first = _run(tmp_path, "a")
    before = _files(out)
    timing = (out / "timing.json").read_bytes()
    again = train(make_policy(seed=1), DummyDataset(), small_cfg(), out, seed=7, augment=jitter, progress=False)
    assert again.resumed_from == 40 and again.fingerprint == first.fingerprint
    assert _files(out) == before
    assert (out / "timing.json").read_bytes() == timing  # the real timing is kept


def test_stale_temp_file_and_foreign_checkpoint_are_ignored(tmp_path):
    _, straight = _run(tmp_path, "straight")
    out = tmp_path / "b"
    train(make_policy(), DummyDataset(), small_cfg(), out, seed=7, augment=jitter, progress=False, stop_at=10)
    (out / "checkpoints" / ".step_000000020.pt.tmp").write_bytes(b"half a checkpoint")
    res = train(make_policy(), DummyDataset(), small_cfg(), out, seed=7, augment=jitter, progress=False)
    assert res.resumed_from == 10 and res.fingerprint == straight.fingerprint
    # a checkpoint from another seed is not resumed
    other = train(make_policy(), DummyDataset(), small_cfg(), out, seed=8, augment=jitter, progress=False)
    assert other.resumed_from == 0 and other.fingerprint != straight.fingerprint


def test_seed_changes_result_and_caller_state_is_restored(tmp_path):
    policy, data = make_policy(), DummyDataset()  # make_policy seeds torch itself

    def seed_all():
        torch.manual_seed(123)
        np.random.seed(5)
        random.seed(5)

    seed_all()
    expect = (torch.rand(1), np.random.rand(), random.random())
    seed_all()
    threads, det = torch.get_num_threads(), torch.are_deterministic_algorithms_enabled()
    a = train(policy, data, small_cfg(), tmp_path / "a", seed=7, augment=jitter, progress=False)
    assert (torch.rand(1), np.random.rand(), random.random()) == expect
    assert torch.get_num_threads() == threads and torch.are_deterministic_algorithms_enabled() == det
    b = train(make_policy(), DummyDataset(), small_cfg(), tmp_path / "b", seed=8, augment=jitter, progress=False)
    assert a.fingerprint != b.fingerprint


def test_batch_order_covers_each_epoch_and_is_stateless():
    order = BatchOrder(n=10, batch_size=4, seed=1)
    seen = torch.cat([order.indices(s) for s in range(5)])  # 20 = two epochs
    assert sorted(seen[:10].tolist()) == list(range(10)) and sorted(seen[10:].tolist()) == list(range(10))
    assert torch.equal(BatchOrder(10, 4, 1).indices(3), order.indices(3))
    assert not torch.equal(BatchOrder(10, 4, 2).indices(0), order.indices(0))
    assert step_seed(1, 2, "x") == step_seed(1, 2, "x") != step_seed(1, 3, "x")


def test_task_balanced_order_gives_every_task_the_same_share():
    groups = np.array([0] * 2 + [1] * 10 + [2] * 4)  # a short, a long and a middle task
    order = BalancedBatchOrder(groups, batch_size=6, seed=3)
    seen = torch.cat([order.indices(s) for s in range(20)]).numpy()  # 120 draws
    assert np.bincount(groups[seen]).tolist() == [40, 40, 40]
    # each task walks through all its samples before repeating one
    long_task = [i for i in seen if groups[i] == 1]
    assert sorted(long_task[:10]) == list(range(2, 12)) and sorted(long_task[10:20]) == list(range(2, 12))
    assert torch.equal(BalancedBatchOrder(groups, 6, 3).indices(7), order.indices(7))  # stateless
    assert not torch.equal(BalancedBatchOrder(groups, 6, 4).indices(7), order.indices(7))


def test_update_step_contract():
    policy = make_policy()
    params = [p for p in policy.parameters() if p.requires_grad]
    opt = torch.optim.SGD(params, lr=0.1)
    batch = {"x": torch.randn(5, 4), "y": torch.randn(5, 3)}
    before = fingerprint(policy)
    out = update_step(policy, opt, batch, grad_clip=1e-3)
    assert set(out) == {"total", "mse", "l1", "grad_norm"} and out["grad_norm"] > 1e-3
    assert fingerprint(policy) != before
    clipped = torch.cat([p.grad.flatten() for p in params]).norm()
    assert clipped == pytest.approx(1e-3, rel=1e-3)
    assert all(p.grad is None for p in policy.frozen.parameters())

    class NoTotal(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.w = torch.nn.Parameter(torch.ones(1))

        def compute_loss(self, batch):
            return {"loss": self.w.sum()}

    m = NoTotal()
    with pytest.raises(KeyError, match="total"):
        update_step(m, torch.optim.SGD(m.parameters(), lr=0.1), {})

    class NaN(NoTotal):
        def compute_loss(self, batch):
            return {"total": self.w.sum() * float("nan")}

    m = NaN()
    with pytest.raises(FloatingPointError):
        update_step(m, torch.optim.SGD(m.parameters(), lr=0.1), {})


def test_strip_timestamps(tmp_path):
    tsv = tmp_path / "plots" / "m.tsv"
    tsv.parent.mkdir()
    tsv.write_text("timestamp\tstep\tm\n1700000000\t0\t1.5\n1700000001\t1\t2.5\n")
    strip_timestamps(tmp_path)
    assert tsv.read_text() == "step\tm\n0\t1.5\n1\t2.5\n"


def test_dvclive_never_touches_a_repository(tmp_path, monkeypatch):
    import dvclive.live
    from dvclive import studio

    from hypertasr.train.live import write_live

    def boom(*a, **k):
        raise AssertionError("dvclive looked for (or created) a DVC/Git repository or contacted Studio")

    monkeypatch.setattr(dvclive.live, "get_dvc_repo", boom)
    monkeypatch.setattr(studio, "post_live_metrics", boom)
    monkeypatch.setenv("DVC_STUDIO_TOKEN", "not-a-token")
    monkeypatch.chdir(tmp_path)
    write_live(tmp_path / "live", [{"step": 1, "total": 0.5}, {"step": 2, "total": 0.25}])
    assert (tmp_path / "live/plots/metrics/train/total.tsv").read_text() == "step\ttotal\n1\t0.5\n2\t0.25\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["live"]
