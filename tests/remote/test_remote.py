"""The DVC remote of .dvc/config and run-cache round trips through it, on a tiny two-stage
pipeline (no simulator; seconds).  The toy e2e (tests/e2e) does the same with a real
``train@`` stage and its upstream data.

Each ``train@`` command of the tiny pipeline writes random bytes, so only a restore, never a
rerun, gives clone B clone A's hashes; and clone B's ``python`` is a stub that fails, so a
command that runs there fails the test (remote_kit.restore_from_remote).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from remote_kit import (
    S3_CREDENTIALS,
    CommandFailed,
    base_env,
    copy_tree,
    git_init,
    lock_outs,
    moto_s3,
    outputs_missing,
    push,
    restore_from_remote,
    run,
    run_cache_entries,
    tiny_repo,
    use_local_remote,
    use_s3_remote,
)

ROOT = Path(__file__).resolve().parents[2]

TRAIN_STAGES = ["train@a", "train@b"]
ALL_STAGES = ["data", *TRAIN_STAGES]


@pytest.fixture
def clone_a(tmp_path: Path) -> tuple[Path, dict[str, str]]:
    """Clone A with the tiny pipeline run (outputs and run-cache entries in its cache)."""
    env = base_env()
    a = tmp_path / "a"
    tiny_repo(a, ROOT, env)
    run(["dvc", "repro"], a, env)
    return a, env


def _clone_b(a: Path, tmp_path: Path, env: dict[str, str]) -> Path:
    b = tmp_path / "b"
    b.mkdir()
    copy_tree(a, b)
    git_init(b, env)
    return b


def _remote_url(repo: Path) -> str:
    from dvc.config import Config

    return str(Config(dvc_dir=str(repo / ".dvc"))["remote"]["local"]["url"])


def test_default_remote_is_local_and_overridable(tmp_path: Path) -> None:
    env = base_env()
    repo = tmp_path / "repo"
    tiny_repo(repo, ROOT, env)
    config = (repo / ".dvc" / "config").read_bytes()
    assert run(["dvc", "remote", "default"], repo, env).strip() == "local"
    assert _remote_url(repo) == str(tmp_path / "hypertasr-dvc-remote"), "a sibling folder"
    use_local_remote(repo, tmp_path / "elsewhere", env)
    assert _remote_url(repo) == str(tmp_path / "elsewhere")
    assert (repo / ".dvc" / "config").read_bytes() == config, "the override must stay local"
    assert "config.local" not in run(["git", "status", "--porcelain"], repo, env)


def test_run_cache_roundtrip_local(clone_a, tmp_path: Path) -> None:
    a, env = clone_a
    remote = tmp_path / "remote"
    use_local_remote(a, remote, env)
    push(a, env)
    b = _clone_b(a, tmp_path, env)
    use_local_remote(b, remote, env)
    got = restore_from_remote(b, ["train@a"], env, tmp_path / "stub")
    assert got.restored == ["data", "train@a"], got.log
    assert lock_outs(b / "dvc.lock") == lock_outs(a / "dvc.lock", ["data", "train@a"])
    assert (b / "runs/a/model.txt").read_bytes() == (a / "runs/a/model.txt").read_bytes()


def test_run_cache_roundtrip_s3(clone_a, tmp_path: Path) -> None:
    a, env = clone_a
    env = dict(env, **S3_CREDENTIALS)
    with moto_s3("hypertasr-test") as endpoint:
        url = "s3://hypertasr-test/dvc"
        use_s3_remote(a, url, endpoint, env)
        push(a, env, TRAIN_STAGES)
        b = _clone_b(a, tmp_path, env)
        use_s3_remote(b, url, endpoint, env)
        got = restore_from_remote(b, TRAIN_STAGES, env, tmp_path / "stub")
    assert sorted(got.restored) == ALL_STAGES, got.log
    assert lock_outs(b / "dvc.lock") == lock_outs(a / "dvc.lock")


def test_roundtrip_fails_without_run_cache(clone_a, tmp_path: Path) -> None:
    """The check can fail: outputs pushed without their run-cache entries give clone B nothing
    to restore from, so its first stage runs, and the stub python stops it."""
    a, env = clone_a
    remote = tmp_path / "remote"
    use_local_remote(a, remote, env)
    push(a, env, run_cache=False)
    b = _clone_b(a, tmp_path, env)
    use_local_remote(b, remote, env)
    with pytest.raises(CommandFailed, match=r"ran \['data'\]") as err:
        restore_from_remote(b, ["train@a"], env, tmp_path / "stub")
    assert "STAGE COMMAND RAN: python make_data.py" in str(err.value)


def _rerun_train_a(a: Path, env: dict[str, str]) -> None:
    """Run train@a a second time: its run-cache key then holds two entries, whose outputs differ
    (train.py writes random bytes, as every stage here writes a timing file)."""
    run(["dvc", "repro", "--force", "--single-item", "train@a"], a, env)
    train_a = [e for e in run_cache_entries(a / ".dvc/cache/runs").values() if e["cmd"] == "python train.py a"]
    assert len(train_a) == 2 and train_a[0]["outs"] != train_a[1]["outs"]


def test_dvc_push_sends_an_entry_of_a_rerun_stage_without_its_outputs(clone_a, tmp_path: Path) -> None:
    """Why ``hypertasr push`` exists: plain ``dvc push --run-cache`` sends both entries of the
    rerun stage but only the outputs dvc.lock names, so the older entry is incomplete on the
    remote, and a clone that picks it runs the stage again."""
    a, env = clone_a
    _rerun_train_a(a, env)
    remote = tmp_path / "remote"
    use_local_remote(a, remote, env)
    run(["dvc", "push", "--run-cache"], a, env)
    assert len(run_cache_entries(remote / "runs")) == 4
    assert outputs_missing(run_cache_entries(remote / "runs"), remote) == [("python train.py a", "runs/a")]


def test_push_sends_every_entrys_outputs_so_a_clone_restores_from_any(clone_a, tmp_path: Path) -> None:
    """After ``hypertasr push`` every entry on the remote is complete. With the entry of A's
    dvc.lock removed from the remote, clone B can only restore train@a from the older one: it
    does, without running anything, and gets the first run's bytes."""
    a, env = clone_a
    first = (a / "runs/a/model.txt").read_bytes()
    _rerun_train_a(a, env)
    remote = tmp_path / "remote"
    use_local_remote(a, remote, env)
    push(a, env)
    on_remote = run_cache_entries(remote / "runs")
    assert len(on_remote) == 4 and outputs_missing(on_remote, remote) == []
    in_lock = lock_outs(a / "dvc.lock", ["train@a"])["train@a"]
    (latest,) = [p for p, e in on_remote.items() if e["cmd"] == "python train.py a"
                 and {o["path"]: o["md5"] for o in e["outs"]} == in_lock]
    latest.unlink()
    b = _clone_b(a, tmp_path, env)
    use_local_remote(b, remote, env)
    got = restore_from_remote(b, ["train@a"], env, tmp_path / "stub")
    assert got.restored == ["data", "train@a"], got.log
    assert (b / "runs/a/model.txt").read_bytes() == first != (a / "runs/a/model.txt").read_bytes()


def test_push_drops_entries_whose_outputs_are_gone(clone_a, tmp_path: Path) -> None:
    """An entry whose outputs left the local cache (``dvc gc``) can be restored from nowhere:
    ``hypertasr push`` drops it, says so, and sends the rest complete."""
    from hypertasr.runcache import push as runcache_push

    a, env = clone_a
    _rerun_train_a(a, env)
    run(["dvc", "gc", "--workspace", "--force"], a, env)
    remote = tmp_path / "remote"
    use_local_remote(a, remote, env)
    report = runcache_push(a)
    assert report.dropped == ["python train.py a"] and report.entries == 3 and report.failed == 0
    assert len(run_cache_entries(a / ".dvc/cache/runs")) == 3
    on_remote = run_cache_entries(remote / "runs")
    assert len(on_remote) == 3 and outputs_missing(on_remote, remote) == []


def test_push_refuses_an_unknown_stage_or_remote_before_changing_anything(clone_a, tmp_path: Path) -> None:
    """Bad input exits 2 naming it, and the local run-cache keeps even the entry that a push
    would have dropped."""
    a, env = clone_a
    _rerun_train_a(a, env)
    run(["dvc", "gc", "--workspace", "--force"], a, env)
    before = sorted(run_cache_entries(a / ".dvc/cache/runs"))
    use_local_remote(a, tmp_path / "remote", env)
    for args, named in ((["train@zzz"], "train@zzz"), (["-r", "nope"], "nope")):
        r = subprocess.run([sys.executable, "-m", "hypertasr", "push", *args], cwd=a, env=env,
                           capture_output=True, text=True)
        assert r.returncode == 2 and named in r.stderr, r.stderr
    assert sorted(run_cache_entries(a / ".dvc/cache/runs")) == before and len(before) == 4
    assert not (tmp_path / "remote").exists()
