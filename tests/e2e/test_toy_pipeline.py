"""End to end: the whole DAG on profiles/toy.yaml in a scratch copy of the repo.

Checks that (1) every stage's output hashes equal the golden ones in
tests/golden/toy_hashes.json (when this machine's platform class matches the
golden's), (2) a forced second run gives identical hashes, and (3) a train stage
and its upstream travel through a DVC remote (a local folder, and moto's S3) by
the run-cache: a fresh clone restores them without running any (docs/cluster.md), and (4) a
commit's git-tracked files alone rebuild the report.

The golden file was made by another run, so when it applies it already checks
run-to-run identity of every stage.  The forced second run repeats the stages where randomness
enters (RERUN), on every platform class: a whole second DAG run would take CI past its time
budget on a class without a golden entry.

The golden file keeps one entry per platform class, each with the host it was made on (CPU
vendor and model, the package lock's hash). When hashes differ, the failure names the first
differing stage in DAG order (and, for demos@/keyposes@, the differing files) and which host items
differ from the golden's. Regenerate this class's entry on purpose with `make golden` and say why
in the commit.
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from hypertasr.golden import (
    dag_order,
    diff_hashes,
    entry_for,
    file_hashes,
    first_difference,
    host_differences,
    host_record,
    load_golden,
    platform_class,
    stage_hashes,
    write_golden,
)

pytestmark = [pytest.mark.e2e, pytest.mark.sim]

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "tests" / "golden" / "toy_hashes.json"

RERUN = (
    "demos@stack_cube", "keyposes@stack_cube",
    "train@gnfactor_hypertasr_distill-0", "train@3dda_hypertasr_theta_omega-0", "eval@3dda_hypertasr-0",
    "offline@3dda_hypertasr-0", "report",
)
"""Stages the forced second run repeats: the data of the task with the most box-box contacts
(the simulator's part that differs between CPU vendors), the most complex training of each
paradigm, a diffusion policy's evaluation and offline metric (both draw noise from torch's
generator), and the report.  The rerun data stages also give their run-cache keys a second
entry, which the run-cache round trip below must cope with (hypertasr.runcache).  Where the
golden hashes apply they check every stage's run-to-run identity; elsewhere these stages do."""


def _copy_repo(dst: Path) -> None:
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT,
                           capture_output=True, check=True).stdout.decode().split("\0")
    for f in filter(None, files):
        src = ROOT / f
        # The default profile's committed outputs (dvc.lock, runs/) are not inputs of the toy run.
        if f == "dvc.lock" or f.startswith("runs/") or not src.is_file():
            continue
        (dst / f).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dst / f)


def _run(cmd: list[str], cwd: Path, env: dict) -> None:
    r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stdout[-4000:]}\n{r.stderr[-4000:]}")


@pytest.fixture(scope="module")
def toy_runs(tmp_path_factory):
    work = tmp_path_factory.mktemp("toy")
    _copy_repo(work)
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env["PATH"]
    env["DVC_NO_ANALYTICS"] = "1"
    env["PYTHONPATH"] = str(work / "src")  # the scratch copy's code, not the editable install's
    git = ["git", "-c", "user.email=ci@example.invalid", "-c", "user.name=ci"]
    _run(["git", "init", "-q"], work, env)
    _run([*git, "add", "-A"], work, env)
    _run([*git, "commit", "-qm", "scratch"], work, env)
    _run([sys.executable, "-m", "hypertasr", "profile", "toy"], work, env)
    _run(["dvc", "repro"], work, env)
    first = stage_hashes(work / "dvc.lock")
    first_files = file_hashes(work, first)
    missing = [st for st in RERUN if st not in first]
    assert not missing, f"RERUN names stages the DAG does not have: {missing}"
    _run(["dvc", "repro", "--force", "--single-item", *RERUN], work, env)
    second = stage_hashes(work / "dvc.lock")
    return work, first, second, first_files


def test_second_run_identical(toy_runs):
    _, first, second, _ = toy_runs
    assert first, "dvc.lock lists no stages"
    assert not diff_hashes(first, second), "\n".join(diff_hashes(first, second))


def test_matches_golden(toy_runs):
    work, first, _, first_files = toy_runs
    here = platform_class()
    if os.environ.get("UPDATE_GOLDEN") == "1":
        write_golden(GOLDEN, {"platform": here, "host": host_record(ROOT), "stages": first,
                              "files": first_files})
    entries = load_golden(GOLDEN)
    golden = entry_for(entries, here)
    if golden is None:
        # Run-to-run identity is still checked above; say loudly what is not compared.
        made = "; ".join(f"{e['platform']} on {e['host']['cpu_model']}" for e in entries)
        print(f"\nSKIPPED cross-machine comparison: no golden entry for this platform class {here} "
              f"(entries: {made})")
        pytest.skip(f"no golden hashes for platform class {here}; golden entries: {made}")
    problems = diff_hashes(golden["stages"], first)
    if problems:
        tasks = yaml.safe_load((work / "params.yaml").read_text())["tasks"]
        order = dag_order(work / "dvc.yaml", sorted(set(golden["stages"]) | set(first)), tasks)
        suspects = host_differences(golden["host"], host_record(ROOT)) or ["none: same CPU model and lock"]
        raise AssertionError(
            "stage hashes differ from tests/golden/toy_hashes.json\n"
            + first_difference(golden, first, first_files, order) + "\n"
            + "host items that differ from the golden's: " + "; ".join(suspects) + "\n"
            + "\n".join(problems))


def test_profile_recorded(toy_runs):
    work, _, _, _ = toy_runs
    meta = json.loads(next((work / "data" / "keyposes").glob("*/meta.json")).read_text())
    assert meta["profile"] == "toy"


def test_report_rebuilds_from_a_commit(toy_runs, tmp_path):
    """What a commit of the toy run holds (its git-tracked files and dvc.lock; no DVC cache, no data/,
    no weights, no rollouts) is enough to rebuild the report: `dvc repro --single-item report` in
    such a clone, its report outputs deleted first, gives the toy run's report hashes.  This is how a
    reviewer regenerates a table from a commit, and how a DAG longer than one session is finished
    on a host that kept no cache (README)."""
    work, first, _, _ = toy_runs
    clone = tmp_path / "clone"
    tracked = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=work,
                             capture_output=True, check=True).stdout.decode().split("\0")
    for f in filter(None, tracked):
        if (work / f).is_file():
            (clone / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(work / f, clone / f)
    for absent in ("data", "runs/train", "runs/eval", ".dvc/cache"):
        assert not (clone / absent).exists(), f"{absent} is committed: it should be DVC-cached"
    summaries = sorted(p.name for p in (clone / "runs" / "summary").iterdir())
    runs = sorted(k.partition("@")[2] for k in first if k.startswith("train@"))
    assert summaries == runs
    for out in yaml.safe_load((clone / "dvc.yaml").read_text())["stages"]["report"]["outs"]:
        path = clone / (next(iter(out)) if isinstance(out, dict) else out)
        shutil.rmtree(path) if path.is_dir() else path.unlink()
    env = dict(os.environ, DVC_NO_ANALYTICS="1", PYTHONPATH=str(clone / "src"))
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env["PATH"]
    git = ["git", "-c", "user.email=ci@example.invalid", "-c", "user.name=ci"]
    _run(["git", "init", "-q"], clone, env)
    _run([*git, "add", "-A"], clone, env)
    _run([*git, "commit", "-qm", "a commit of the toy run"], clone, env)
    _run(["dvc", "repro", "--single-item", "report"], clone, env)
    assert stage_hashes(clone / "dvc.lock")["report"] == first["report"]


ROUNDTRIP = "train@gnfactor-0"
"""The train stage the remote round trips restore in a fresh clone, with everything upstream of
it (demos, keyposes, the three encoders: 24 stages of the toy DAG)."""


def _remote_kit():
    """tests/remote/remote_kit.py, the round-trip helpers shared with tests/remote."""
    kit_dir = str(ROOT / "tests" / "remote")
    if kit_dir not in sys.path:
        sys.path.insert(0, kit_dir)
    import remote_kit

    return remote_kit


@pytest.mark.parametrize("store", ["local", "s3"])
def test_run_cache_roundtrip(toy_runs, tmp_path, store):
    """Clone A, the toy repo above, pushes ROUNDTRIP with its upstream and the run-cache; clone
    B, a fresh copy of the same tree (no dvc.lock, no cache), restores every one of those stages
    from the run-cache with `dvc repro --pull` without running any (its python is a stub that
    fails), to clone A's hashes.  `local` is the default remote of .dvc/config pointed elsewhere
    with --local; `s3` is moto's S3 server through dvc-s3."""
    kit = _remote_kit()
    work = toy_runs[0]
    env = kit.base_env(work / "src")
    b = tmp_path / "b"
    b.mkdir()
    kit.copy_tree(work, b)
    kit.git_init(b, env)
    stub = tmp_path / "stub"
    config_local = work / ".dvc" / "config.local"
    saved = config_local.read_bytes() if config_local.is_file() else None
    try:
        if store == "local":
            remote = tmp_path / "remote"
            kit.use_local_remote(work, remote, env)
            pushed = kit.push(work, env, [ROUNDTRIP])
            kit.use_local_remote(b, remote, env)
            got = kit.restore_from_remote(b, [ROUNDTRIP], env, stub)
        else:
            env = dict(env, **kit.S3_CREDENTIALS)
            with kit.moto_s3("hypertasr-e2e") as endpoint:
                url = "s3://hypertasr-e2e/dvc"
                kit.use_s3_remote(work, url, endpoint, env)
                pushed = kit.push(work, env, [ROUNDTRIP])
                kit.use_s3_remote(b, url, endpoint, env)
                got = kit.restore_from_remote(b, [ROUNDTRIP], env, stub)
    finally:  # clone A's remote settings as they were
        if saved is None:
            config_local.unlink(missing_ok=True)
        else:
            config_local.write_bytes(saved)
    print(f"\n{store} round trip: push {pushed:.1f} s, "
          + ", ".join(f"{k} {v:.1f} s" for k, v in got.seconds.items()))
    restored_b = kit.lock_outs(b / "dvc.lock")
    assert ROUNDTRIP in got.restored, got.log
    assert {"language", "progress_encoder", "backbone"} <= set(got.restored), got.log
    assert sorted(got.restored) == sorted(restored_b), got.log
    # A stage that RERUN ran twice has two run-cache entries, which differ in their timing files
    # only; clone B may restore either, so those files are left out of the comparison.
    a_hashes = stage_hashes(work / "dvc.lock")
    assert stage_hashes(b / "dvc.lock") == {st: a_hashes[st] for st in restored_b}
    model = Path("runs/train/gnfactor-0/model.safetensors")
    assert kit.sha256(b / model) == kit.sha256(work / model)
