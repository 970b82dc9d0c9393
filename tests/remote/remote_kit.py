"""Helpers for the DVC remote and run-cache round trips (tests/remote, and the toy e2e).

A round trip: clone A has run its stages; it pushes its outputs and its run-cache to a remote.
Clone B is a fresh copy of the same tree (no dvc.lock, no cache) pointed at that remote; it pulls
the run-cache and reproduces a target.  Every stage on the way must be restored from the
run-cache, never run: B's PATH starts with a ``python`` that fails loudly, so a stage command
that runs (every stage command here calls ``python``) fails the reproduction, and the log shows
which one.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import re
import shutil
import socket
import subprocess
import sys
import textwrap
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import yaml

STUB_EXIT = 97
"""Exit status of the stub ``python``: a stage command ran in clone B."""

S3_CREDENTIALS = {
    "AWS_ACCESS_KEY_ID": "testing",
    "AWS_SECRET_ACCESS_KEY": "testing",
    "AWS_SESSION_TOKEN": "testing",
    "AWS_DEFAULT_REGION": "us-east-1",
}
"""Dummy credentials: moto accepts any, and none may leak from the host's environment."""

GIT = ["git", "-c", "user.email=ci@example.invalid", "-c", "user.name=ci"]

TINY_DVC_YAML = """\
stages:
  data:
    cmd: python make_data.py
    deps: [make_data.py]
    params: [n]
    outs: [data/numbers.txt]
  train:
    foreach: ${runs}
    do:
      cmd: python train.py ${item}
      deps: [train.py, data/numbers.txt]
      outs: ["runs/${item}"]
"""

TINY_MAKE_DATA = """\
import pathlib, yaml
n = yaml.safe_load(open("params.yaml"))["n"]
pathlib.Path("data").mkdir(exist_ok=True)
pathlib.Path("data/numbers.txt").write_text("".join(f"{i}\\n" for i in range(n)))
"""

TINY_TRAIN = """\
import os, pathlib, sys
out = pathlib.Path("runs") / sys.argv[1]
out.mkdir(parents=True, exist_ok=True)
total = sum(int(x) for x in pathlib.Path("data/numbers.txt").read_text().split())
(out / "model.txt").write_text(f"{total} {os.urandom(8).hex()}\\n")  # a rerun differs
"""
"""Each train@ command writes random bytes: only a restore, never a rerun, gives another clone
clone A's hashes."""


class CommandFailed(AssertionError):
    """A command of a round trip exited non-zero; the message holds its output."""


def base_env(src: Path | None = None) -> dict[str, str]:
    """The environment the dvc commands run in: this interpreter's bin first (dvc, python),
    analytics off, no AWS settings of the host, and ``src`` (a scratch copy's code) first on
    PYTHONPATH when given."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("AWS_")}
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    env["DVC_NO_ANALYTICS"] = "1"
    if src is not None:
        env["PYTHONPATH"] = str(src)
    return env


def run(cmd: Sequence[str], cwd: Path, env: dict[str, str]) -> str:
    """Run ``cmd``; return stdout and stderr together; raise CommandFailed on a non-zero exit."""
    r = subprocess.run(list(cmd), cwd=cwd, env=env, capture_output=True, text=True)
    out = r.stdout + r.stderr
    if r.returncode != 0:
        raise CommandFailed(f"{' '.join(cmd)} failed ({r.returncode}) in {cwd}:\n{out[-6000:]}")
    return out


def git_init(repo: Path, env: dict[str, str]) -> None:
    """Make ``repo`` a git repository with everything in it committed."""
    run(["git", "init", "-q"], repo, env)
    run([*GIT, "add", "-A"], repo, env)
    run([*GIT, "commit", "-qm", "scratch"], repo, env)


def use_local_remote(repo: Path, url: Path, env: dict[str, str]) -> None:
    """Point the default remote ``local`` of .dvc/config at ``url``, for this clone only
    (.dvc/config.local), as docs/cluster.md says."""
    run(["dvc", "remote", "modify", "--local", "local", "url", str(url)], repo, env)


def use_s3_remote(repo: Path, url: str, endpoint: str, env: dict[str, str]) -> None:
    """Add an S3 remote ``s3`` at ``url`` (s3://bucket/prefix) on an S3-compatible
    ``endpoint`` and make it this clone's default (.dvc/config.local)."""
    run(["dvc", "remote", "add", "--local", "--default", "--force", "s3", url], repo, env)
    run(["dvc", "remote", "modify", "--local", "s3", "endpointurl", endpoint], repo, env)


def stub_python(folder: Path) -> Path:
    """A folder with ``python``/``python3`` that print the stage command's arguments and exit
    STUB_EXIT; put it first on PATH to make any stage command that runs fail."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("python", "python3"):
        p = folder / name
        p.write_text(f'#!/bin/sh\necho "STAGE COMMAND RAN: python $*" >&2\nexit {STUB_EXIT}\n')
        p.chmod(0o755)
    return folder


def lock_outs(lock: Path, stages: Sequence[str] | None = None) -> dict[str, dict[str, str]]:
    """{stage: {output path: md5}} of dvc.lock, every output (timing files included), for
    ``stages`` or all."""
    data = yaml.safe_load(lock.read_text()) or {}
    out = {st: {o["path"]: o["md5"] for o in info.get("outs", [])}
           for st, info in data.get("stages", {}).items()}
    return out if stages is None else {st: out.get(st, {}) for st in stages}


def sha256(path: Path) -> str:
    """sha256 of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


@dataclass
class Restore:
    """What clone B's reproduction did, read from its log."""

    log: str
    restored: list[str] = field(default_factory=list)
    """Stages DVC restored from the run-cache ("... is cached - skipping run")."""
    ran: list[str] = field(default_factory=list)
    """Stages whose command DVC started ("Running stage ...")."""
    seconds: dict[str, float] = field(default_factory=dict)
    """Wall seconds of each step (fetch, repro)."""


def parse_repro_log(log: str) -> tuple[list[str], list[str]]:
    """(restored, ran) stage names in the order a ``dvc repro`` log names them."""
    restored = re.findall(r"Stage '([^']+)' is cached - skipping run", log)
    ran = re.findall(r"Running stage '([^']+)'", log)
    return restored, ran


def restore_from_remote(repo: Path, targets: Sequence[str], env: dict[str, str],
                        stub_dir: Path) -> Restore:
    """In clone ``repo`` (its default remote set): ``dvc fetch --run-cache``, then
    ``dvc repro --pull TARGETS`` with the stub python first on PATH.

    Raises CommandFailed, naming the stages that ran, when any stage command ran (or anything
    else failed).  ``dvc fetch --run-cache`` brings the run-cache entries but not the outputs
    they name (it fetches only what dvc.lock names, and clone B has none; ``dvc pull
    --run-cache`` fails there, as its checkout finds nothing); ``repro --pull`` then pulls the
    outputs of each stage it restores."""
    stubbed = dict(env, PATH=str(stub_python(stub_dir)) + os.pathsep + env["PATH"])
    seconds = {}
    t = time.perf_counter()
    run(["dvc", "fetch", "--run-cache"], repo, env)
    seconds["fetch --run-cache"] = time.perf_counter() - t
    t = time.perf_counter()
    r = subprocess.run(["dvc", "repro", "--pull", *targets], cwd=repo, env=stubbed,
                       capture_output=True, text=True)
    seconds["repro --pull"] = time.perf_counter() - t
    log = r.stdout + r.stderr
    restored, ran = parse_repro_log(log)
    if r.returncode != 0 or ran:
        raise CommandFailed(f"dvc repro --pull {' '.join(targets)} in clone B ran {ran or 'nothing'} "
                            f"instead of restoring it from the run-cache (exit {r.returncode}):\n"
                            f"{log[-6000:]}")
    return Restore(log=log, restored=restored, ran=ran, seconds=seconds)


def push(repo: Path, env: dict[str, str], targets: Sequence[str] = (), run_cache: bool = True,
         remote: str | None = None) -> float:
    """``python -m hypertasr push [-r REMOTE] [TARGETS]`` in ``repo`` (``dvc push --run-cache``
    plus every run-cache entry's outputs, hypertasr.runcache), or with ``run_cache=False`` plain
    ``dvc push [-r REMOTE] [--with-deps TARGETS]``; its wall seconds."""
    if run_cache:
        cmd = [sys.executable, "-m", "hypertasr", "push", *(["-r", remote] if remote else []),
               *targets]
    else:
        cmd = ["dvc", "push", *(["-r", remote] if remote else []),
               *(["--with-deps", *targets] if targets else [])]
    t = time.perf_counter()
    run(cmd, repo, env)
    return time.perf_counter() - t


def run_cache_entries(runs: Path) -> dict[Path, dict]:
    """{entry file: its lock data} of every entry under a run-cache folder (``.dvc/cache/runs``
    of a clone, or ``runs`` of a local remote)."""
    return {p: yaml.safe_load(p.read_text()) for p in sorted(runs.glob("*/*/*")) if p.is_file()}


def outputs_missing(entries: dict[Path, dict], remote: Path) -> list[tuple[str, str]]:
    """(command, output path) of every output of ``entries`` that the local remote folder
    ``remote`` does not hold (``files/md5/<2>/<rest>``; a directory's ``.dir`` object)."""
    return [(e["cmd"], o["path"]) for e in entries.values() for o in e["outs"]
            if not (remote / "files" / "md5" / o["md5"][:2] / o["md5"][2:]).is_file()]


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def moto_s3(bucket: str) -> Iterator[str]:
    """A moto S3 server on 127.0.0.1 with ``bucket`` created; yields its endpoint url.  Needs
    the S3_CREDENTIALS in the environment of whatever talks to it."""
    import boto3
    from moto.server import ThreadedMotoServer

    logging.getLogger("werkzeug").setLevel(logging.WARNING)  # one line per request otherwise
    port = free_port()
    server = ThreadedMotoServer(ip_address="127.0.0.1", port=port, verbose=False)
    server.start()
    endpoint = f"http://127.0.0.1:{port}"
    try:
        boto3.client("s3", endpoint_url=endpoint, region_name=S3_CREDENTIALS["AWS_DEFAULT_REGION"],
                     aws_access_key_id=S3_CREDENTIALS["AWS_ACCESS_KEY_ID"],
                     aws_secret_access_key=S3_CREDENTIALS["AWS_SECRET_ACCESS_KEY"],
                     ).create_bucket(Bucket=bucket)
        yield endpoint
    finally:
        server.stop()


def copy_tree(src: Path, dst: Path) -> None:
    """Copy ``src``'s git-visible files (tracked, and untracked but not ignored) to ``dst``,
    without dvc.lock: a fresh clone that has not run anything."""
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=src,
                           capture_output=True, check=True).stdout.decode().split("\0")
    for f in filter(None, files):
        if f == "dvc.lock" or not (src / f).is_file():
            continue
        (dst / f).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src / f, dst / f)


def tiny_repo(repo: Path, root: Path, env: dict[str, str]) -> None:
    """A git-committed DVC project at ``repo`` with ``root``'s .dvc/config and a tiny
    ``data -> train@{a,b}`` chain (TINY_DVC_YAML)."""
    repo.mkdir(parents=True)
    (repo / ".dvc").mkdir()
    for f in (".dvc/config", ".dvc/.gitignore", ".dvcignore"):
        (repo / f).write_bytes((root / f).read_bytes())
    (repo / "dvc.yaml").write_text(TINY_DVC_YAML)
    (repo / "params.yaml").write_text("n: 5\nruns: [a, b]\n")
    (repo / "make_data.py").write_text(textwrap.dedent(TINY_MAKE_DATA))
    (repo / "train.py").write_text(textwrap.dedent(TINY_TRAIN))
    git_init(repo, env)
