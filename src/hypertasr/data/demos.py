"""Demo generation by motion planning (stage ``demos@<task>``).

Writes, into ``out_dir``:

- ``trajectory.h5`` / ``trajectory.json``: ManiSkill's trajectory format with
  env states, readable by ``python -m mani_skill.trajectory.replay_trajectory``;
  each episode entry of the json also carries ``variation`` and ``instruction``;
- ``episodes.json``: per-episode metadata (task, seed, variation, instruction,
  steps, the solver's planner targets) and every skipped seed with its reason.

Outputs are written to a sibling temp folder and moved into place only when
the stage succeeds, so a failure never leaves a half-written dataset.
"""

from __future__ import annotations

import logging
import shutil
from collections.abc import Sequence
from dataclasses import asdict, replace
from itertools import pairwise
from pathlib import Path

from mani_skill.utils.wrappers.record import RecordEpisode
from tqdm import tqdm

from hypertasr.config import DemoParams
from hypertasr.io.jsonfile import read_json, write_json
from hypertasr.sim.make import make_env
from hypertasr.sim.registry import get_task
from hypertasr.sim.solvers import PlannerTarget, run_solver

log = logging.getLogger(__name__)


def demo_seeds(params: DemoParams):
    """Demo seeds in order: seed_start, seed_start + 1, ... (at most max_attempts)."""
    return range(params.seed_start, params.seed_start + params.max_attempts)


def longest_move(targets: Sequence[PlannerTarget]) -> int:
    """Control steps of the longest planner call (each target's step is when its call finished)."""
    return max((b - a for a, b in pairwise([0, *(t.step for t in targets)])), default=0)


def record_demos(env, task: str, params: DemoParams) -> tuple[list[dict], list[dict]]:
    """Run the solver on successive demo seeds through a ``RecordEpisode`` env, keeping successes."""
    episodes, skipped = [], []
    bar = tqdm(total=params.per_task, desc=f"demos {task}", unit="demo")
    for seed in demo_seeds(params):
        if len(episodes) == params.per_task:
            break
        res = run_solver(env, task, seed)
        u = env.unwrapped
        longest = longest_move(res.targets)
        if res.success and params.max_move_steps and longest > params.max_move_steps:
            res = replace(res, success=False, reason=f"planner detour: a move of {longest} steps "
                                                      f"(demos.max_move_steps: {params.max_move_steps})")
        if res.success:
            env.flush_trajectory()
            episodes.append(
                dict(
                    episode_id=len(episodes), task=task, seed=seed, variation=u.variation_index,
                    instruction=u.instruction, steps=res.steps,
                    planner_targets=[asdict(t) for t in res.targets],
                )
            )
            bar.update(1)
        else:
            env.flush_trajectory(save=False)
            skipped.append(dict(seed=seed, reason=res.reason))
            log.info("%s: seed %d skipped (%s)", task, seed, res.reason)
    bar.close()
    return episodes, skipped


def generate_demos(task: str, params: DemoParams, out_dir: str | Path, profile: str = "") -> dict:
    """Record ``params.per_task`` successful demos of ``task``; returns a summary dict."""
    get_task(task)
    out_dir = Path(out_dir)
    tmp = out_dir.with_name(out_dir.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)

    env = make_env(task, render=False, max_steps=params.max_steps)
    env = RecordEpisode(
        env, str(tmp), trajectory_name="trajectory", save_video=False, save_on_reset=False,
        record_env_state=True, source_type="motionplanning", source_desc="hypertasr scripted solver",
    )
    episodes, skipped = record_demos(env, task, params)
    env.close()
    if len(episodes) < params.per_task:
        shutil.rmtree(tmp, ignore_errors=True)
        raise RuntimeError(
            f"{task}: only {len(episodes)} of {params.per_task} demos succeeded in "
            f"{params.max_attempts} attempts (demos.max_attempts); skipped: {skipped[:5]}"
        )

    # Make ManiSkill's json deterministic (no commit info, sorted keys) and add our metadata.
    traj_json = tmp / "trajectory.json"
    data = read_json(traj_json)
    data["commit_info"] = None
    for ep, meta in zip(data["episodes"], episodes, strict=True):
        ep.update(variation=meta["variation"], instruction=meta["instruction"])
    write_json(traj_json, data)
    attempts = len(episodes) + len(skipped)
    summary = dict(
        task=task, profile=profile, demos=len(episodes), attempts=attempts,
        solver_success_rate=len(episodes) / attempts, skipped=skipped, episodes=episodes,
    )
    write_json(tmp / "episodes.json", summary)
    if out_dir.exists():
        shutil.rmtree(out_dir)
    tmp.rename(out_dir)
    return summary
