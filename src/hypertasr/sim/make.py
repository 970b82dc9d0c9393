"""Build suite environments with the settings every stage shares."""

from __future__ import annotations

import gymnasium as gym

import hypertasr.sim.tasks  # noqa: F401  (registers the suite envs with gymnasium)
from hypertasr.sim.registry import get_task


def make_env(task: str, *, render: bool = False, image_size: int = 128, max_steps: int | None = None):
    """A CPU-simulated suite env in ``pd_joint_pos`` control (what the solvers need).

    render=False builds no camera (obs_mode='none'): demo generation never renders.
    render=True gives front-camera RGB-D through SAPIEN's CPU renderer.
    """
    info = get_task(task)
    kwargs = dict(
        control_mode="pd_joint_pos",
        sim_backend="cpu",
        render_mode=None,
        max_episode_steps=max_steps or info.max_steps,
        image_size=image_size,
    )
    if render:
        kwargs.update(obs_mode="rgbd", render_backend="sapien_cpu")
    else:
        kwargs.update(obs_mode="none")
    return gym.make(info.env_id, **kwargs)
