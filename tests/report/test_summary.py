"""summary@<run>: a run's report inputs copied byte for byte, nothing else; a missing input fails
before anything is written, and the previous summary survives it."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hypertasr.report.results import load_eval, load_train
from hypertasr.report.summary import SummaryError, copy_timing, summarise_run

ROOT = Path(__file__).resolve().parents[2]
CURVES = Path("live") / "plots" / "metrics" / "train"


def _run_outputs(root: Path) -> tuple[Path, Path, Path, Path]:
    """runs/train/<run> and runs/eval/<run> as the train and eval stages lay them out (weights and
    configs included: the summary must leave them), an offline metric and a timing record."""
    fixture = Path(__file__).parent / "fixtures" / "root" / "runs" / "summary" / "3dda_hypertasr-0"
    train, ev = root / "train", root / "eval"
    (train / CURVES).mkdir(parents=True)
    (train / "metrics.json").write_bytes((fixture / "train" / "metrics.json").read_bytes())
    for name in ("total", "position"):
        (train / CURVES / f"{name}.tsv").write_text(f"step\t{name}\n0\t1.5\n10\t0.5\n")
    (train / "model.safetensors").write_bytes(b"\0" * 64)
    (train / "config.json").write_text("{}\n")
    (ev / "rollouts" / "pick_cube_success").mkdir(parents=True)
    (ev / "metrics.json").write_bytes((fixture / "eval" / "metrics.json").read_bytes())
    (ev / "episodes.csv").write_bytes((fixture / "eval" / "episodes.csv").read_bytes())
    (ev / "config.json").write_text("{}\n")
    np.save(ev / "rollouts" / "pick_cube_success" / "frames.npy", np.arange(2 * 4 * 4 * 3, dtype=np.uint8).reshape(2, 4, 4, 3))
    offline = root / "offline" / "metrics.json"
    offline.parent.mkdir()
    offline.write_bytes((fixture / "offline" / "metrics.json").read_bytes())
    timing = root / "timing.json"
    timing.write_text(json.dumps({"s_per_1k_steps": 12.5}) + "\n")
    return train, ev, offline, timing


def _tree(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_copies_exactly_the_report_inputs(tmp_path):
    train, ev, offline, timing = _run_outputs(tmp_path)
    out = tmp_path / "summary"
    summarise_run(train, ev, offline, out, rollouts=False)
    got = _tree(out)
    assert sorted(got) == ["eval/episodes.csv", "eval/metrics.json", "offline/metrics.json",
                           "train/live/plots/metrics/train/position.tsv", "train/live/plots/metrics/train/total.tsv",
                           "train/metrics.json"]
    assert got["offline/metrics.json"] == offline.read_bytes()
    assert got["eval/episodes.csv"] == (ev / "episodes.csv").read_bytes()
    assert got["train/metrics.json"] == (train / "metrics.json").read_bytes()
    # The report's loaders read the summary as they read the run's own folders.
    assert load_train(out / "train") == load_train(train)
    tasks = ("pick_cube", "stack_cube")
    assert load_eval(out / "eval" / "metrics.json", tasks, out / "eval" / "episodes.csv") == \
        load_eval(ev / "metrics.json", tasks, ev / "episodes.csv")


def test_the_rollout_run_carries_its_frames(tmp_path):
    train, ev, offline, timing = _run_outputs(tmp_path)
    out = tmp_path / "summary"
    written = summarise_run(train, ev, offline, out, rollouts=True)
    frames = out / "eval" / "rollouts" / "pick_cube_success" / "frames.npy"
    assert frames in written
    assert frames.read_bytes() == (ev / "rollouts" / "pick_cube_success" / "frames.npy").read_bytes()


def test_large_rollout_frames_are_kept_at_the_strips_resolution(tmp_path):
    """Frames larger than ROLLOUT_SIDE are read at the smallest stride that fits (the middle pixel of
    each block); the rest of the summary stays byte for byte."""
    import hypertasr.report.summary as S

    train, ev, offline, timing = _run_outputs(tmp_path)
    big = np.random.default_rng(0).integers(0, 255, (2, 3 * S.ROLLOUT_SIDE, 2 * S.ROLLOUT_SIDE, 3), dtype=np.uint8)
    np.save(ev / "rollouts" / "pick_cube_success" / "frames.npy", big)
    out = tmp_path / "summary"
    summarise_run(train, ev, offline, out, rollouts=True)
    kept = np.load(out / "eval" / "rollouts" / "pick_cube_success" / "frames.npy")
    assert kept.shape == (2, S.ROLLOUT_SIDE, 2 * S.ROLLOUT_SIDE // 3, 3)
    assert np.array_equal(kept, big[:, 1::3, 1::3])
    assert (out / "eval" / "episodes.csv").read_bytes() == (ev / "episodes.csv").read_bytes()


def test_only_the_rollout_run_carries_frames(tmp_path, monkeypatch):
    """Run <report.rollout_variant>-<report.saliency_seed> alone, whatever other seeds train_runs lists;
    a rollout run that train_runs lacks is an error naming the key."""
    import types

    import hypertasr.pipeline.summary as P
    from hypertasr.config import ParamsError

    seen = {}
    monkeypatch.setattr(P, "summarise_run", lambda *a, rollouts, **k: seen.setdefault("r", []).append(rollouts) or [])
    monkeypatch.setattr(P, "copy_timing", lambda src, dst: Path(dst))
    pairs = (("3dda", 1), ("3dda", 2), ("gnfactor", 2))
    params = types.SimpleNamespace(report=types.SimpleNamespace(rollout_variant="3dda", saliency_seed=2),
                                   train_runs=types.SimpleNamespace(pairs=pairs))
    for variant, seed in pairs:
        P.run_summary(params, variant, seed, tmp_path / "s", tmp_path / "t.json")
    assert seen["r"] == [False, True, False]
    params.report.saliency_seed = 0
    with pytest.raises(ParamsError, match="report.saliency_seed"):
        P.run_summary(params, "3dda", 1, tmp_path / "s", tmp_path / "t.json")
    assert len(seen["r"]) == 3


def test_a_missing_input_fails_and_keeps_the_previous_summary(tmp_path):
    train, ev, offline, timing = _run_outputs(tmp_path)
    out = tmp_path / "summary"
    summarise_run(train, ev, offline, out, rollouts=False)
    before = _tree(out)
    (ev / "episodes.csv").unlink()
    with pytest.raises(SummaryError, match="episodes.csv: missing"):
        summarise_run(train, ev, offline, out, rollouts=False)
    assert _tree(out) == before
    assert not (tmp_path / "summary.tmp").exists()


def test_timing_is_copied_beside_not_into_the_summary(tmp_path):
    _, _, _, timing = _run_outputs(tmp_path)
    dst = tmp_path / "timing" / "train" / "3dda-0.json"
    dst.parent.mkdir(parents=True)
    dst.write_text("old\n")
    assert copy_timing(timing, dst) == dst and dst.read_bytes() == timing.read_bytes()
    with pytest.raises(SummaryError, match="nope.json: missing"):
        copy_timing(tmp_path / "nope.json", dst)
    assert dst.read_bytes() == timing.read_bytes()


def test_no_curves_is_an_error(tmp_path):
    train, ev, offline, timing = _run_outputs(tmp_path)
    for f in (train / CURVES).glob("*.tsv"):
        f.unlink()
    with pytest.raises(SummaryError, match="no training curves"):
        summarise_run(train, ev, offline, tmp_path / "summary", rollouts=False)


def test_stage_reports_a_missing_run_in_one_line(tmp_path):
    """The stage on a run whose train and eval stages have not run: exit 2, one error line."""
    r = subprocess.run([sys.executable, str(ROOT / "stages" / "summary.py"), "--run", "3dda-0",
                        "--params", str(ROOT / "params.yaml")], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 2, r.stderr[-2000:]
    assert "Traceback" not in r.stderr and "runs/train/3dda-0: missing (run `dvc repro train@3dda-0`)" in r.stderr
    assert not (tmp_path / "runs" / "summary").exists()
