"""pull_cube_tool: use the stick to pull the named cube within reach."""

from __future__ import annotations

from mani_skill.envs.tasks.tabletop.pull_cube_tool import PullCubeToolEnv
from mani_skill.utils.registration import register_env

from hypertasr.sim.base import SuiteTask, Variation
from hypertasr.sim.colors import PALETTE, set_actor_color

TOOL_COLORS = ("red", "green", "blue", "yellow", "purple", "cyan")


@register_env("HT-PullCubeTool-v1", max_episode_steps=400)
class HTPullCubeToolEnv(SuiteTask, PullCubeToolEnv):
    """**Task Description:** grasp the L-shaped stick and use its hook to pull the cube of the
    named colour, out of the arm's reach, back towards the robot.

    **Randomizations:**
    - the tool's xy and the cube's xy and yaw (as PullCubeTool-v1);
    - the cube's colour, one of 6 (the variation).

    **Success Conditions:**
    - the cube is within the arm's reach of the robot base (as PullCubeTool-v1).
    """

    SUITE_NAME = "pull_cube_tool"
    VARIATION_TYPE = "color"

    @classmethod
    def variations(cls) -> list[Variation]:
        return [
            Variation(i, f"use the stick to pull the {c} cube towards you", {"target": c})
            for i, c in enumerate(TOOL_COLORS)
        ]

    def _apply_variation(self, variation: Variation) -> None:
        set_actor_color(self.cube, PALETTE[variation.attrs["target"]])
        # The stock tool is dark red; grey keeps it from being read as a colour cue.
        set_actor_color(self.l_shape_tool, (0.55, 0.55, 0.55, 1.0))
