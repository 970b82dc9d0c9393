"""pull_cube: pull the named cube back towards the robot."""

from __future__ import annotations

from mani_skill.envs.tasks.tabletop.pull_cube import PullCubeEnv
from mani_skill.utils.registration import register_env

from hypertasr.sim.tasks.push_cube import CorridorTask


@register_env("HT-PullCube-v1", max_episode_steps=400)
class HTPullCubeEnv(CorridorTask, PullCubeEnv):
    """**Task Description:** pull the cube of the named colour towards the robot onto the target.

    **Randomizations:**
    - the cube's xy in [-0.1, 0.1]^2 (as PullCube-v1); the target is 0.2 m behind it in -x;
    - the cube's colour, one of 6 (the variation);
    - 1 distractor cube of another colour, kept clear of the pull corridor.

    **Success Conditions:**
    - the named cube's xy is within 0.1 m of the target centre.
    """

    SUITE_NAME = "pull_cube"
    DIRECTION = -1.0
