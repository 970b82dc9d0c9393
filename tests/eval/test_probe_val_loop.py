"""scripts/probe_val_loop.py: its seeds replay no demo and no eval episode, and its intervals."""

from __future__ import annotations

import dataclasses
import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hypertasr.config.params import Params
from hypertasr.config.schema import from_dict
from hypertasr.eval.seeds import max_episode_seed
from hypertasr.profiles import resolve_profile

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "probe_val_loop.py"


def _module():
    sys.path.insert(0, str(SCRIPT.parent))
    spec = importlib.util.spec_from_file_location("probe_val_loop", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules["probe_val_loop"] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("profile", ["default", "toy"])
def test_seeds_replay_no_demo_and_no_eval_episode(profile):
    probe = _module()
    params = from_dict(Params, resolve_profile(profile, ROOT))
    seeds = probe.loop_seeds(params, 40)
    assert len(set(seeds)) == 40
    for split in ("train", "val"):
        d = params.demo_params(split)
        assert not set(seeds) & set(range(d.seed_start, d.seed_start + d.max_attempts)), split
    assert min(seeds) > max_episode_seed(params.eval.seeds, params.eval.episodes_per_task)


def test_seeds_refuse_to_overlap_the_training_demos():
    probe = _module()
    params = from_dict(Params, resolve_profile("default", ROOT))
    start = params.val.seed_start + probe.SEED_OFFSET
    clash = dataclasses.replace(params, demos=dataclasses.replace(params.demos, seed_start=start + 5))
    with pytest.raises(ValueError, match="overlap the training demos"):
        probe.loop_seeds(clash, 10)


def test_paired_interval_is_narrower_when_runs_agree_on_episodes():
    """Two arms that differ on the same 20 of 200 episodes in every run: the paired interval sees a
    constant per-episode difference pattern, the Welch one only three runs a side."""
    probe = _module()
    rng = np.random.default_rng(0)
    base_ep = (rng.random(200) < 0.5).astype(float)
    better = base_ep.copy()
    better[np.flatnonzero(base_ep == 0)[:20]] = 1.0
    base = [base_ep.copy() for _ in range(3)]
    base[1][:4] = 1 - base[1][:4]  # runs of one arm differ a little
    arm = [better.copy() for _ in range(3)]
    c = probe.compare(arm, base)
    assert c["diff"] == pytest.approx((better.mean() - np.mean(base, axis=0).mean()) * 100)
    assert c["episodes"] == 200
    assert 0 < c["paired_half_width"] < 10
    s = probe.arm_summary(arm)
    assert s["n"] == 3 and s["half_width"] == 0.0 and s["mean"] == pytest.approx(better.mean() * 100)


def test_help_and_bad_arm_are_usage_errors():
    ok = subprocess.run([sys.executable, str(SCRIPT), "--help"], capture_output=True, text=True, cwd=ROOT)
    assert ok.returncode == 0 and "validation-range seeds" in ok.stdout
    bad = subprocess.run([sys.executable, str(SCRIPT), "--arm", "a=no_such_run-0"], capture_output=True,
                         text=True, cwd=ROOT)
    assert bad.returncode == 2 and "unknown run 'no_such_run-0'" in bad.stderr


def test_at_n_sets_ddim_steps_for_point_cloud_runs_only():
    probe = _module()
    params = from_dict(Params, resolve_profile("default", ROOT))
    run = probe.parse_run(params, "3dda-0@2", "runs/train")
    assert (run.label, run.variant, run.run_dir, run.sampling_steps) == ("3dda-0@2", "3dda", "runs/train/3dda-0", 2)
    assert probe.with_steps(params, run).model.sampling_steps == 2
    assert probe.with_steps(params, run).model_config("pointcloud").sampling_steps == 2
    plain = probe.parse_run(params, "3dda:/tmp/x/train", "runs/train")
    assert plain.sampling_steps is None and probe.with_steps(params, plain) is params
    dev = probe.parse_run(params, "3dda:/tmp/x@y/train@3", "runs/train")
    assert (dev.run_dir, dev.sampling_steps) == ("/tmp/x@y/train", 3)
    assert probe.parse_run(params, "3dda:/tmp/x@y/train", "runs/train").sampling_steps is None
    with pytest.raises(ValueError, match="samples no diffusion"):
        probe.parse_run(params, "gnfactor-0@2", "runs/train")
    for bad in ("3dda-0@0", "3dda-0@x", f"3dda-0@{params.model.diffusion_timesteps + 1}"):
        with pytest.raises(ValueError, match="DDIM steps in"):
            probe.parse_run(params, bad, "runs/train")
