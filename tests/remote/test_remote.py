"""The DVC remote of .dvc/config and run-cache round trips through it, on a tiny two-stage
pipeline (no simulator; seconds).  The toy e2e (tests/e2e) does the same with a real
``train@`` stage and its upstream data.

Each ``train@`` command of the tiny pipeline writes random bytes, so only a restore, never a
rerun, gives clone B clone A's hashes; and clone B's ``python`` is a stub that fails, so a
command that runs there fails the test (remote_kit.restore_from_remote).
"""

from __future__ import annotations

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
    push,
    restore_from_remote,
    run,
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
