"""End to end: the whole DAG on profiles/toy.yaml in a scratch copy of the repo.

Checks that (1) every stage's output hashes equal the golden ones in
tests/golden/toy_hashes.json (when this machine's platform class matches the
golden's), and (2) a forced second run gives identical hashes.

The golden file was made by another run, so when it applies it already checks
run-to-run identity of every stage; the forced second run then covers one
stage of each kind (RERUN, the most complex variant of each paradigm), which
keeps CI time down.  On another platform class, where the golden comparison is
skipped, the second run reruns the whole DAG.

Regenerate the golden file on purpose with `make golden` and say why in the commit.
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from hypertasr.golden import diff_hashes, platform_class, stage_hashes

pytestmark = [pytest.mark.e2e, pytest.mark.sim]

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "tests" / "golden" / "toy_hashes.json"

RERUN = (
    "demos@pick_cube", "keyposes@pick_cube", "dataset", "language", "progress_encoder", "backbone",
    "train@gnfactor_hypertasr_distill-0", "train@3dda_hypertasr_theta_omega-0", "oracle",
    "eval@gnfactor_hypertasr-0", "eval@3dda_hypertasr-0", "saliency@3dda_hypertasr", "report",
)
"""Stages the forced second run repeats when the golden hashes apply to this machine."""


def _golden_applies() -> bool:
    """True when the first run's hashes are compared with (or written as) golden ones made on this
    platform class."""
    if os.environ.get("UPDATE_GOLDEN") == "1":
        return True
    return GOLDEN.is_file() and json.loads(GOLDEN.read_text())["platform"] == platform_class()


def _copy_repo(dst: Path) -> None:
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT,
                           capture_output=True, check=True).stdout.decode().split("\0")
    for f in filter(None, files):
        src = ROOT / f
        if f == "dvc.lock" or not src.is_file():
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
    if _golden_applies():
        missing = [st for st in RERUN if st not in first]
        assert not missing, f"RERUN names stages the DAG does not have: {missing}"
        _run(["dvc", "repro", "--force", "--single-item", *RERUN], work, env)
    else:
        _run(["dvc", "repro", "--force"], work, env)
    second = stage_hashes(work / "dvc.lock")
    return work, first, second


def test_second_run_identical(toy_runs):
    _, first, second = toy_runs
    assert first, "dvc.lock lists no stages"
    assert not diff_hashes(first, second), "\n".join(diff_hashes(first, second))


def test_matches_golden(toy_runs):
    _, first, _ = toy_runs
    if os.environ.get("UPDATE_GOLDEN") == "1":
        GOLDEN.parent.mkdir(parents=True, exist_ok=True)
        GOLDEN.write_text(json.dumps({"platform": platform_class(), "stages": first}, indent=2, sort_keys=True) + "\n")
    golden = json.loads(GOLDEN.read_text())
    here = platform_class()
    if golden["platform"] != here:
        # Run-to-run identity is still checked above; say loudly what is not compared.
        print(f"\nSKIPPED cross-machine comparison: golden platform {golden['platform']} != this machine {here}")
        pytest.skip(f"golden hashes were made on {golden['platform']}, this machine is {here}")
    problems = diff_hashes(golden["stages"], first)
    assert not problems, "stage hashes differ from tests/golden/toy_hashes.json:\n" + "\n".join(problems)


def test_profile_recorded(toy_runs):
    work, _, _ = toy_runs
    meta = json.loads(next((work / "data" / "keyposes").glob("*/meta.json")).read_text())
    assert meta["profile"] == "toy"
