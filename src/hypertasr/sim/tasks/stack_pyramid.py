"""stack_pyramid: build a pyramid of three cubes with the named cube on top."""

from __future__ import annotations

import itertools

from mani_skill.envs.tasks.tabletop.stack_pyramid import StackPyramidEnv
from mani_skill.utils.registration import register_env

from hypertasr.sim.base import SuiteTask, Variation
from hypertasr.sim.colors import PALETTE, set_actor_color

PYRAMID_COLORS = ("red", "green", "blue", "yellow")


@register_env("HT-StackPyramid-v1", max_episode_steps=600)
class HTStackPyramidEnv(SuiteTask, StackPyramidEnv):
    """**Task Description:** put the first two named cubes side by side and the third on top.

    **Randomizations:**
    - the three cubes' xy and yaw (as StackPyramid-v1);
    - an ordered choice of 3 of 4 colours for (base, base, top): 12 variations
      (the two base cubes are unordered in the instruction's meaning, but their
      colours are assigned in order so each variation is one colour triple).

    **Success Conditions:**
    - the two base cubes touch side by side and the top cube rests on both (as StackPyramid-v1).
    """

    SUITE_NAME = "stack_pyramid"
    VARIATION_TYPE = "color, count"

    @classmethod
    def variations(cls) -> list[Variation]:
        out = []
        for top in PYRAMID_COLORS:
            for a, b in itertools.combinations([c for c in PYRAMID_COLORS if c != top], 2):
                out.append(
                    Variation(
                        len(out),
                        f"stack the {a} and {b} cubes side by side and the {top} cube on top",
                        {"base": (a, b), "top": top},
                    )
                )
        return out

    def _apply_variation(self, variation: Variation) -> None:
        a, b = variation.attrs["base"]
        set_actor_color(self.cubeA, PALETTE[a])
        set_actor_color(self.cubeB, PALETTE[b])
        set_actor_color(self.cubeC, PALETTE[variation.attrs["top"]])
