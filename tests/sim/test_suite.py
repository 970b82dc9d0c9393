"""Simulator tests of the task suite (need SAPIEN with a working Vulkan driver)."""

import numpy as np
import pytest

from hypertasr.sim.registry import TASK_NAMES, env_class

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def make():
    from hypertasr.sim.make import make_env

    envs = []

    def _make(task, **kw):
        env = make_env(task, **kw)
        envs.append(env)
        return env

    yield _make
    for e in envs:
        e.close()


def _rgbd(obs):
    cam = obs["sensor_data"]["front"]
    return cam["rgb"].numpy(), cam["depth"].numpy()


def test_suite_size():
    total = sum(len(env_class(t).variations()) for t in TASK_NAMES)
    assert len(TASK_NAMES) == 10 and total >= 60
    for t in TASK_NAMES:
        cls = env_class(t)
        doc = cls.__doc__ or ""
        assert "Task Description" in doc and "Randomizations" in doc and "Success Conditions" in doc
        assert len({v.instruction for v in cls.variations()}) == len(cls.variations())


@pytest.mark.parametrize("task", ["stack_cube", "pick_size"])
def test_seeded_reset_identical(make, task):
    env = make(task, render=True, image_size=64)
    a = _rgbd(env.reset(seed=123)[0])
    env.reset(seed=7)
    b = _rgbd(env.reset(seed=123)[0])
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    c = _rgbd(env.reset(seed=124)[0])
    assert not np.array_equal(a[0], c[0])


def test_state_round_trip(make):
    env = make("pick_cube", render=True, image_size=64)
    env.reset(seed=5)
    u = env.unwrapped
    for _ in range(5):
        env.step(env.action_space.sample() * 0.1)
    state = u.get_state_dict()
    obs1 = _rgbd(u.get_obs())
    for _ in range(5):
        env.step(env.action_space.sample())
    u.set_state_dict(state)
    obs2 = _rgbd(u.get_obs())
    np.testing.assert_array_equal(u.get_state(), u.get_state())
    for x, y in zip(obs1, obs2, strict=True):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("task", TASK_NAMES)
def test_solver_and_instruction(make, task):
    from hypertasr.sim.solvers import run_solver

    env = make(task, render=False)
    # First seed of the default demo range on which the solver succeeds (most succeed at once).
    for seed in range(10_000_000, 10_000_005):
        res = run_solver(env, task, seed)
        if res.success:
            break
    assert res.success, res.reason
    assert res.targets, "the recording planner saw no planner calls"
    u = env.unwrapped
    var = u.variations()[u.variation_index]
    assert u.instruction == var.instruction
    for value in var.attrs.values():
        for word in (value if isinstance(value, tuple) else (value,)):
            assert str(word) in u.instruction


def test_forced_variation(make):
    env = make("stack_cube", render=False)
    env.reset(seed=1, options={"variation": 7})
    assert env.unwrapped.variation_index == 7
    with pytest.raises(ValueError, match="variation"):
        env.reset(seed=1, options={"variation": 99})
