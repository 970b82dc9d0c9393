"""The eval env's shortcuts give what ManiSkill's own paths give, to the bit: a control step
without ``BaseEnv.step``'s info, observation and reward, and the obstacle cloud's packed-key
voxel filter (the step test needs SAPIEN; the filter test does not)."""

from __future__ import annotations

import numpy as np
import pytest


def test_the_packed_voxel_key_keeps_the_first_point_of_every_voxel():
    from hypertasr.bench.eval import maniskill_voxel_filter
    from hypertasr.eval.maniskill_env import first_per_voxel

    rng = np.random.default_rng(0)
    # Points on both sides of zero in every axis, many sharing a voxel, some exactly on voxel
    # faces, in a random order.
    pts = np.concatenate([
        rng.uniform(-1.5, 1.5, (4000, 3)),
        np.round(rng.uniform(-0.2, 0.2, (3000, 3)) / 0.005) * 0.005,
        rng.uniform(-0.01, 0.01, (2000, 3)),
    ])
    pts = pts[rng.permutation(len(pts))]
    want = maniskill_voxel_filter(pts, 0.005)
    assert len(want) < len(pts) - 1500  # the filter does drop points here
    np.testing.assert_array_equal(first_per_voxel(pts, 0.005), want)
    with pytest.raises(ValueError, match="beyond"):
        first_per_voxel(np.array([[1e4, 0.0, 0.0]]), 0.005)


@pytest.mark.sim
def test_a_control_step_moves_the_scene_as_maniskills_own_step():
    from hypertasr.eval.maniskill_env import ManiSkillEvalEnv

    a, b = ManiSkillEvalEnv("stack_cube", image_size=32), ManiSkillEvalEnv("stack_cube", image_size=32)
    try:
        for env in (a, b):
            env.reset(3)
        q0 = a._qpos()[:7]
        start = a.u.get_state().numpy().copy()
        np.testing.assert_array_equal(q0, b._qpos()[:7])
        rng = np.random.default_rng(1)
        targets = q0 + np.cumsum(rng.normal(0.0, 0.02, (60, 7)), axis=0)
        for i, q in enumerate(targets):
            a._gripper_open = b._gripper_open = i < 30
            a._step(q)
            grip = 1.0 if b._gripper_open else b.closed_command
            b.env.step(np.hstack([q, grip]))  # ManiSkill's full step, through the wrappers
        end = a.u.get_state().numpy()
        assert np.abs(end - start).max() > 0.05  # the arm did move
        np.testing.assert_array_equal(end, b.u.get_state().numpy())
        assert a._steps() == b._steps() == len(targets)
        assert a.success() == b.success()
    finally:
        a.close()
        b.close()


@pytest.mark.sim
@pytest.mark.parametrize("task", ["stack_cube", "pick_cube"])  # with and without a hand camera
def test_the_front_picture_is_get_obs_front_camera(task):
    from hypertasr.bench.eval import maniskill_front_picture
    from hypertasr.eval.maniskill_env import ManiSkillEvalEnv, front_picture

    env = ManiSkillEvalEnv(task, image_size=64)
    try:
        env.reset(5)
        q = env._qpos()[:7] + 0.05
        for _ in range(5):
            env._step(q)  # a state that is not the reset's, mounted cameras moved
        ref, ref_par = maniskill_front_picture(env.u, "front")  # get_obs: every sensor
        cam, par = front_picture(env.u, "front")
        for k in ("rgb", "depth", "segmentation"):
            np.testing.assert_array_equal(cam[k].numpy(), ref[k].numpy())
        assert len(np.unique(ref["segmentation"].numpy())) > 3  # robot, table, objects
        for k in ("extrinsic_cv", "intrinsic_cv"):
            np.testing.assert_array_equal(par[k].numpy(), ref_par[k].numpy())
    finally:
        env.close()
