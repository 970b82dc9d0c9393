"""Build suite environments with the settings every stage shares."""

from __future__ import annotations

import gymnasium as gym

from hypertasr.sim.registry import get_task

SCENE_CONFIG = dict(enable_pcm=False)
"""PhysX settings every suite env shares (ManiSkill's ``sim_config.scene_config``).

PCM (persistent contact manifolds, ManiSkill's CPU default) generates box-box contacts with
``rcpps``, an approximate reciprocal whose low bits differ between CPU vendors, so the demos of
every task with a box on the table differed across hosts. PhysX's other contact generators use
exact IEEE arithmetic: with PCM off, no approximate instruction executes in any stage
(``tests/sim/test_exact_physics.py`` checks it with a trapping copy of the library).
See docs/determinism.md.
"""


def make_env(task: str, *, render: bool = False, image_size: int = 128, max_steps: int | None = None):
    """A CPU-simulated suite env in ``pd_joint_pos`` control (what the solvers need).

    render=False builds no camera (obs_mode='none'): demo generation never renders.
    render=True gives front-camera RGB-D through SAPIEN's CPU renderer.
    """
    import hypertasr.sim.tasks  # noqa: F401  (registers the envs)

    info = get_task(task)
    kwargs = dict(
        control_mode="pd_joint_pos",
        sim_backend="cpu",
        render_mode=None,
        max_episode_steps=max_steps or info.max_steps,
        image_size=image_size,
        sim_config=dict(scene_config=dict(SCENE_CONFIG)),
    )
    if render:
        kwargs.update(obs_mode="rgbd", render_backend="sapien_cpu")
    else:
        kwargs.update(obs_mode="none")
    return gym.make(info.env_id, **kwargs)
