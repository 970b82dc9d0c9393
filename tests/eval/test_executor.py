"""The keypose executor against a fake environment (no SAPIEN)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fake_env import FakeEnv

from hypertasr.eval.executor import EpisodeResult, run_episode, stalled
from hypertasr.eval.interface import (
    KEYPOSE_LIMIT,
    NO_PLAN,
    PHASES,
    SIM_ERROR,
    STUCK,
    UNREACHABLE,
    EvalEnv,
    Keypose,
    MoveResult,
    Policy,
)
from hypertasr.eval.oracle import OracleFactory, OraclePolicy, load_demo_keyposes, replay_demos

Q = np.array([1.0, 0.0, 0.0, 0.0])


def kp(x, y=0.0, z=0.0, open=True, ignore=True):
    return Keypose(np.array([x, y, z]), Q, open, ignore)


class GoalPolicy:
    """Reads the goal from the observation; approaches it open, then closes on it."""

    def __init__(self, close: bool = True):
        self.close, self.t = close, 0

    def reset(self, seed):
        self.t = 0

    def act(self, obs, instruction):
        self.t += 1
        goal = obs.points[0, 0].astype(np.float64)
        if self.t == 1:
            return Keypose(goal + [0, 0, 0.05], Q, True, False)
        return Keypose(goal, Q, not self.close, True)


class NoisyPolicy(GoalPolicy):
    """A stochastic policy seeded by reset(seed), as a diffusion policy would be."""

    def reset(self, seed):
        super().reset(seed)
        self.rng = np.random.default_rng(seed)

    def act(self, obs, instruction):
        k = super().act(obs, instruction)
        return Keypose(k.position + self.rng.normal(0, 1e-3, 3) * (self.t == 1), k.quat_wxyz, k.open,
                       k.ignore_collision)


class Scripted:
    def __init__(self, *keyposes):
        self.keyposes, self.i = list(keyposes), 0

    def reset(self, seed):
        self.i = 0

    def act(self, obs, instruction):
        self.i += 1
        return self.keyposes[min(self.i, len(self.keyposes)) - 1]


def test_fakes_satisfy_the_interfaces():
    assert isinstance(FakeEnv(), EvalEnv)
    assert isinstance(GoalPolicy(), Policy) and isinstance(OraclePolicy([kp(0)]), Policy)


def test_success():
    res = run_episode(FakeEnv(), GoalPolicy(), seed=3, max_keyposes=25)
    assert res.success and res.failure_reason == "" and res.detail == ""
    assert res.keyposes_used == 2 and res.planners == ["screw", "screw"]
    assert res.instruction == "reach the goal and close"
    assert set(res.times) == set(PHASES) and all(v >= 0 for v in res.times.values())
    # The fake env adds 1 ms per render: reset's view and the one after the first keypose.
    assert res.times["render"] == pytest.approx(2e-3)
    assert res.wall_time >= res.times["policy"]


class Dither(GoalPolicy):
    """Never closes, and moves 5 cm with every keypose."""

    def act(self, obs, instruction):
        self.t += 1
        return Keypose(obs.points[0, 0].astype(np.float64) + [0.05 * self.t, 0, 0], Q, True, True)


def test_keypose_limit():
    res = run_episode(FakeEnv(), Dither(), seed=3, max_keyposes=4)
    assert not res.success and res.failure_reason == KEYPOSE_LIMIT and res.keyposes_used == 4


def test_a_policy_repeating_a_skipped_keypose_is_stopped_as_stuck():
    # Keypose 2 reaches the goal open; 3 and 4 ask for the same pose and gripper: both skipped.
    res = run_episode(FakeEnv(), GoalPolicy(close=False), seed=3, max_keyposes=25)
    assert res.failure_reason == STUCK and res.keyposes_used == 4 and res.planners[-2:] == ["none", "none"]
    assert "no motion and no gripper change" in res.detail
    # One skipped keypose is not enough: a gripper change right after it is progress.
    closes = Scripted(kp(0.3, open=True), kp(0.3, open=True), kp(0.3, open=False), kp(0.31, open=False))
    res = run_episode(FakeEnv(), closes, seed=0, max_keyposes=4)
    assert res.failure_reason == KEYPOSE_LIMIT and res.planners == ["screw", "none", "none", "screw"]


def _yaw(deg):
    return np.array([np.cos(np.radians(deg) / 2), 0.0, 0.0, np.sin(np.radians(deg) / 2)])


def test_a_policy_nudging_the_gripper_in_place_is_stopped_as_stuck():
    # Four keyposes 15 mm apart, gripper open: three small moves in a row end the episode at the fourth.
    nudges = Scripted(*[kp(0.1 + 0.015 * i) for i in range(8)])
    res = run_episode(FakeEnv(), nudges, seed=0, max_keyposes=25)
    assert res.failure_reason == STUCK and res.keyposes_used == 4 and res.planners == ["screw"] * 4
    assert "under 20 mm and 10 deg" in res.detail
    # A move of over 20 mm, a turn of over 10 degrees or a gripper change is progress: the count restarts.
    for progress in (kp(0.1 + 0.045 + 0.02), Keypose(np.array([0.13, 0.0, 0.0]), _yaw(10.5), True, True),
                     kp(0.145, open=False)):
        rest = [Keypose(progress.position + [0.005 * i, 0, 0], progress.quat_wxyz, progress.open, True)
                for i in range(1, 4)]
        res = run_episode(FakeEnv(), Scripted(*[kp(0.1 + 0.015 * i) for i in range(3)], progress, *rest),
                          seed=0, max_keyposes=25)
        assert res.failure_reason == STUCK and res.keyposes_used == 7, progress


def test_small_moves_compare_positions_turns_and_the_gripper():
    a = kp(0.1)
    assert stalled([a, kp(0.119), kp(0.138), kp(0.157)])
    assert not stalled([a, kp(0.119), kp(0.138)])  # two moves are not enough
    assert not stalled([a, kp(0.121), kp(0.14), kp(0.159)])  # 21 mm is not small
    turned = Keypose(np.array([0.1, 0, 0]), _yaw(9.9), True, True)
    assert stalled([a, turned, kp(0.1), turned])
    # q and -q are the same rotation.
    assert stalled([a, Keypose(np.array([0.1, 0, 0]), -Q, True, True), kp(0.1), kp(0.1)])
    far_turn = Keypose(np.array([0.1, 0, 0]), _yaw(10.1), True, True)
    assert not stalled([a, far_turn, kp(0.1), kp(0.1)])
    assert not stalled([a, kp(0.1, open=False), kp(0.1, open=False), kp(0.1, open=False)])


def test_no_plan_found_respects_the_collision_flag():
    # From x = 0 to x = 0.8 crosses the wall at x = 0.5.
    blocked = run_episode(FakeEnv(), Scripted(kp(0.8, ignore=False)), seed=0, max_keyposes=5)
    assert blocked.failure_reason == NO_PLAN and blocked.keyposes_used == 1 and "RRT" in blocked.detail
    free = run_episode(FakeEnv(), Scripted(kp(0.8, ignore=True)), seed=0, max_keyposes=5)
    assert free.failure_reason == STUCK and free.keyposes_used == 3 and free.planners[0] == "screw"


def test_unreachable_pose_ends_the_episode():
    res = run_episode(FakeEnv(), Scripted(kp(0.1), kp(1.5), kp(0.2)), seed=0, max_keyposes=10)
    assert res.failure_reason == UNREACHABLE and res.keyposes_used == 2 and not res.success


@pytest.mark.parametrize("where,after", [("reset", 0), ("move_to", 1), ("set_gripper", 0), ("observe", 1)])
def test_simulator_error_is_recorded_not_raised(where, after):
    env = FakeEnv(raise_in=where, raise_after=after)
    res = run_episode(env, GoalPolicy(), seed=1, max_keyposes=25)
    assert not res.success and res.failure_reason == SIM_ERROR
    assert res.detail == f"{SIM_ERROR}: RuntimeError: PhysX exploded in {where}"
    assert set(res.times) == set(PHASES)
    # The same env object runs the next episode normally once it stops raising.
    env.raise_in = ""
    assert run_episode(env, GoalPolicy(), seed=1, max_keyposes=25).success


def test_policy_errors_are_not_swallowed():
    class Broken(GoalPolicy):
        def act(self, obs, instruction):
            raise ValueError("shape mismatch")

    with pytest.raises(ValueError, match="shape mismatch"):
        run_episode(FakeEnv(), Broken(), seed=0, max_keyposes=3)


def _comparable(r: EpisodeResult) -> dict:
    d = r.to_dict()
    d.pop("wall_time")
    d.pop("times")
    return d


def test_deterministic_for_a_seed():
    env = FakeEnv()
    a = [_comparable(run_episode(env, NoisyPolicy(), s, 25)) for s in (4, 5, 4)]
    b = _comparable(run_episode(FakeEnv(), NoisyPolicy(), 4, 25))
    assert a[0] == a[2] == b
    assert json.dumps(a[0], sort_keys=True) == json.dumps(b, sort_keys=True)


def test_variation_is_forced_and_recorded():
    assert run_episode(FakeEnv(), GoalPolicy(), seed=2, max_keyposes=3, variation=3).variation == 3


def test_max_keyposes_must_be_positive():
    with pytest.raises(ValueError, match="max_keyposes"):
        run_episode(FakeEnv(), GoalPolicy(), seed=0, max_keyposes=0)


def test_records_validate_themselves():
    with pytest.raises(ValueError, match="unknown failure reason"):
        EpisodeResult(0, 0, False, 1, "crashed", 0.0)
    with pytest.raises(ValueError, match="exactly when"):
        EpisodeResult(0, 0, True, 1, KEYPOSE_LIMIT, 0.0)
    with pytest.raises(ValueError):
        MoveResult(ok=False, reason="")
    with pytest.raises(ValueError, match=r"\(3,\) position"):
        Keypose(np.zeros(2), Q, True, True)
    with pytest.raises(ValueError, match="non-finite"):
        Keypose(np.array([np.nan, 0, 0]), Q, True, True)
    k = Keypose([0, 0, 0], [2.0, 0, 0, 0], 1, 0)
    np.testing.assert_allclose(k.pose7, [0, 0, 0, 1, 0, 0, 0])
    assert k.open is True and k.ignore_collision is False


# ------------------------------------------------------------------ oracle
def test_oracle_holds_its_last_keypose():
    pol = OraclePolicy([kp(0.1), kp(0.2)])
    got = [pol.act(None, "").position[0] for _ in range(4)]
    assert got == [0.1, 0.2, 0.2, 0.2]
    pol.reset(0)
    assert pol.act(None, "").position[0] == 0.1


def _write_keyposes(tmp_path, seeds, goals, variations=None):
    kdir, ddir = tmp_path / "keyposes", tmp_path / "demos"
    kdir.mkdir()
    ddir.mkdir()
    rows = []  # stored out of order on purpose: the loader sorts by keypose_index
    for ep, g in enumerate(goals):
        rows += [(ep, 1, [*g, 1, 0, 0, 0], 0.0, 1.0), (ep, 0, [g[0], g[1], g[2] + 0.05, 1, 0, 0, 0], 1.0, 0.0)]
    np.save(kdir / "episode.npy", np.array([r[0] for r in rows], np.int64))
    np.save(kdir / "keypose_index.npy", np.array([r[1] for r in rows], np.int64))
    np.save(kdir / "target_pose.npy", np.array([r[2] for r in rows], np.float32))
    np.save(kdir / "target_open.npy", np.array([r[3] for r in rows], np.float32))
    np.save(kdir / "target_ignore_collision.npy", np.array([r[4] for r in rows], np.float32))
    variations = variations or [0] * len(seeds)
    eps = [dict(episode=i, seed=s, variation=v) for i, (s, v) in enumerate(zip(seeds, variations, strict=True))]
    (kdir / "meta.json").write_text(json.dumps(dict(image_size=64, episodes=eps)))
    (ddir / "episodes.json").write_text(json.dumps(dict(episodes=eps)))
    return kdir, ddir


def test_oracle_replays_demo_keyposes_through_the_executor(tmp_path):
    seeds, env, goals, variations = [11, 12], FakeEnv(), [], []
    for s in seeds:  # what each seed resets to in the fake env
        goals.append(env.reset(s).points[0, 0].astype(np.float64))
        variations.append(env.variation)
    kdir, ddir = _write_keyposes(tmp_path, seeds, goals, variations)
    demos = load_demo_keyposes(kdir, ddir)
    assert [d["seed"] for d in demos] == seeds
    first = demos[0]["keyposes"]
    assert [k.open for k in first] == [True, False] and [k.ignore_collision for k in first] == [False, True]
    factory = FakeOracleFactory.of({"fake": demos}, 8)
    results = [r for jr in replay_demos({"fake": demos}, factory, max_keyposes=25) for r in jr.results]
    assert [r.success for r in results] == [True, True] and [r.keyposes_used for r in results] == [2, 2]
    # A demo whose seed resets to another variation is not this env's scene: refuse to score it.
    demos[0]["variation"] += 1
    with pytest.raises(ValueError, match="does not reproduce the demo's scene"):
        replay_demos({"fake": demos[:1]}, factory, max_keyposes=25)


class FakeOracleFactory(OracleFactory):
    """The oracle's factory over the fake environment."""

    def make_env(self, task: str) -> EvalEnv:
        return FakeEnv()


def test_oracle_refuses_mismatched_seeds(tmp_path):
    kdir, ddir = _write_keyposes(tmp_path, [1], [np.zeros(3)])
    (ddir / "episodes.json").write_text(json.dumps(dict(episodes=[dict(episode=0, seed=2, variation=0)])))
    with pytest.raises(ValueError, match="seed/variation"):
        load_demo_keyposes(kdir, ddir)


def test_motion_params_check_themselves():
    from hypertasr.eval.maniskill_env import MotionParams

    with pytest.raises(ValueError, match="unknown planner 'birrt'; known: screw_then_rrt, rrt_connect, screw"):
        MotionParams(planner="birrt")
    with pytest.raises(ValueError, match="rrt_time"):
        MotionParams(rrt_time=0)
