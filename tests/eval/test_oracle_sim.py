"""The oracle through the real executor, one demo per task (needs SAPIEN with Vulkan)."""

from __future__ import annotations

import numpy as np
import pytest

from hypertasr.sim.registry import TASK_NAMES

pytestmark = pytest.mark.sim

IMAGE_SIZE = 64


@pytest.fixture(scope="module")
def demo_data(tmp_path_factory):
    """task -> (keyposes_dir, demos_dir) of one fresh demo, made on first use."""
    from hypertasr.config import DemoParams, KeyposeParams
    from hypertasr.data.demos import generate_demos
    from hypertasr.data.keyposes import extract_keyposes

    root = tmp_path_factory.mktemp("oracle")
    made: dict[str, tuple] = {}

    def get(task: str):
        if task not in made:
            demos, keys = root / task / "demos", root / task / "keyposes"
            generate_demos(task, DemoParams(per_task=1, max_attempts=10), demos)
            extract_keyposes(task, demos, KeyposeParams(image_size=IMAGE_SIZE), keys)
            made[task] = (keys, demos)
        return made[task]

    return get


@pytest.mark.parametrize("task", TASK_NAMES)
def test_oracle_succeeds(demo_data, task):
    from hypertasr.eval.oracle import OracleFactory, load_demo_keyposes, replay_demos

    keys, demos = demo_data(task)
    ds = {task: load_demo_keyposes(keys, demos)}
    (jr,) = replay_demos(ds, OracleFactory.of(ds, IMAGE_SIZE), max_keyposes=25)
    (res,) = jr.results
    assert res.success, (res.failure_reason, res.detail, res.planners)
    assert res.failure_reason == "" and 1 <= res.keyposes_used <= 25
    assert sum(res.times.values()) <= res.wall_time * 1.05


def _final_state(env) -> np.ndarray:
    """Every actor's and articulation's state (poses, velocities, joint positions), flattened."""

    def flat(d):
        return [x for k in sorted(d) for x in (flat(d[k]) if isinstance(d[k], dict) else [d[k]])]

    return np.concatenate([np.asarray(t.cpu()).ravel() for t in flat(env.u.get_state_dict())])


@pytest.mark.parametrize("planner", ["screw_then_rrt", "rrt_connect"])
def test_episode_is_a_function_of_its_seed(demo_data, planner):
    """The same oracle episode twice in one env, and once in a fresh env, ends in the same
    state bit for bit, also when every move is planned by RRTConnect."""
    from hypertasr.eval.executor import run_episode
    from hypertasr.eval.maniskill_env import ManiSkillEvalEnv, MotionParams
    from hypertasr.eval.oracle import OraclePolicy, load_demo_keyposes

    task = "stack_cube"
    (demo,) = load_demo_keyposes(*demo_data(task))
    motion = MotionParams(planner=planner)

    def episode(env, seed):
        r = run_episode(env, OraclePolicy(demo["keyposes"]), seed, 25)
        return (r.success, r.keyposes_used, r.failure_reason, r.planners), _final_state(env)

    env = ManiSkillEvalEnv(task, image_size=IMAGE_SIZE, motion=motion)
    fresh = ManiSkillEvalEnv(task, image_size=IMAGE_SIZE, motion=motion)
    try:
        a, sa = episode(env, demo["seed"])
        episode(env, demo["seed"] + 1)  # a different episode in between
        b, sb = episode(env, demo["seed"])
        c, sc = episode(fresh, demo["seed"])
    finally:
        env.close()
        fresh.close()
    assert a == b == c
    np.testing.assert_array_equal(sa, sb)
    np.testing.assert_array_equal(sa, sc)
    if planner == "rrt_connect":
        assert set(a[3]) <= {"rrt_connect", "none"}


def test_observation_matches_the_keypose_samples(demo_data):
    """The executor's first view is the keypose stage's first sample (same render path)."""
    from hypertasr.eval.maniskill_env import ManiSkillEvalEnv
    from hypertasr.io import read_json

    task = "pick_cube"
    keys, _ = demo_data(task)
    ep = read_json(keys / "meta.json")["episodes"][0]
    env = ManiSkillEvalEnv(task, image_size=IMAGE_SIZE)
    try:
        obs = env.reset(ep["seed"])
        assert env.variation == ep["variation"] and env.instruction == ep["instruction"]
    finally:
        env.close()
    for field in ("rgb", "depth", "points", "intrinsics", "extrinsics", "gripper_pose"):
        np.testing.assert_allclose(getattr(obs, field), np.load(keys / f"{field}.npy")[0], atol=1e-5,
                                   err_msg=field)
    assert obs.gripper_open == float(np.load(keys / "gripper_open.npy")[0]) == 1.0


def test_unreachable_and_blocked_moves_are_told_apart(demo_data):
    from hypertasr.eval.interface import NO_PLAN, UNREACHABLE
    from hypertasr.eval.maniskill_env import ManiSkillEvalEnv

    env = ManiSkillEvalEnv("stack_cube", image_size=IMAGE_SIZE)
    try:
        obs = env.reset(3)
        q = obs.gripper_pose[3:]
        far = env.move_to(np.array([1.5, 0.0, 0.3, *q]), ignore_collision=True)
        assert not far.ok and far.reason == UNREACHABLE, far
        # 20 cm under the table top: IK finds it without the scene; with it, the wrist is in the
        # table the camera sees (outside the gripper's own exempt volume).
        into = env.move_to(np.array([-0.2, 0.0, -0.2, *q]), ignore_collision=False)
        assert not into.ok and into.reason == NO_PLAN, into
        ok = env.move_to(np.array([*(obs.gripper_pose[:3] + [0.05, 0.0, -0.05]), *q]), ignore_collision=False)
        assert ok.ok and ok.planner == "screw", ok
    finally:
        env.close()


def test_closed_command_is_the_demonstrators(demo_data):
    """The executor closes the gripper as each task's demo solver did (the table in
    maniskill_env must follow the solvers)."""
    import h5py

    from hypertasr.eval.maniskill_env import DEFAULT_CLOSED_COMMAND, DEMO_CLOSED_COMMAND

    for task in TASK_NAMES:
        _, demos = demo_data(task)
        with h5py.File(demos / "trajectory.h5", "r") as f:
            grip = f["traj_0"]["actions"][:, -1]
        expected = DEMO_CLOSED_COMMAND.get(task, DEFAULT_CLOSED_COMMAND)
        assert float(grip.min()) == pytest.approx(expected, abs=1e-6), task


def test_an_empty_plan_is_a_move_with_no_motion(demo_data, monkeypatch):
    """mplib can answer "Success" with no waypoints (the arm is at the goal's joint configuration,
    though the TCP check said not): that is a move with no motion, not a crash."""
    from hypertasr.eval.maniskill_env import ManiSkillEvalEnv

    env = ManiSkillEvalEnv("stack_cube", image_size=IMAGE_SIZE)
    try:
        obs = env.reset(3)
        monkeypatch.setattr(env, "_plan", lambda goal, here, ignore: (
            {"position": np.zeros((0, 7))}, "screw", "", "Success"))
        before = env._steps()
        move = env.move_to(np.array([*(obs.gripper_pose[:3] + [0.05, 0.0, -0.05]), *obs.gripper_pose[3:]]),
                           ignore_collision=True)
        assert move.ok and move.planner == "none" and move.steps == 0, move
        assert env._steps() == before
    finally:
        env.close()
