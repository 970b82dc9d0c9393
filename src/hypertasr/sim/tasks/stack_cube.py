"""stack_cube: stack the named cube on the other named cube."""

from __future__ import annotations

import itertools

from mani_skill.envs.tasks.tabletop.stack_cube import StackCubeEnv
from mani_skill.utils.registration import register_env

from hypertasr.sim.base import SuiteTask, Variation
from hypertasr.sim.colors import PALETTE, set_actor_color

STACK_COLORS = ("red", "green", "blue", "yellow", "purple")


@register_env("HT-StackCube-v1", max_episode_steps=400)
class HTStackCubeEnv(SuiteTask, StackCubeEnv):
    """**Task Description:** stack the cube of the first named colour on the cube of the second.

    **Randomizations:**
    - both cubes' xy and yaw (as StackCube-v1);
    - the ordered colour pair, from 5 colours: 20 variations.

    **Success Conditions:**
    - the top cube rests on the bottom cube (as StackCube-v1), is not grasped, and is static.
    """

    SUITE_NAME = "stack_cube"
    VARIATION_TYPE = "color"

    @classmethod
    def variations(cls) -> list[Variation]:
        pairs = itertools.permutations(STACK_COLORS, 2)
        return [
            Variation(i, f"stack the {a} cube on the {b} cube", {"top": a, "bottom": b})
            for i, (a, b) in enumerate(pairs)
        ]

    def _apply_variation(self, variation: Variation) -> None:
        set_actor_color(self.cubeA, PALETTE[variation.attrs["top"]])
        set_actor_color(self.cubeB, PALETTE[variation.attrs["bottom"]])
