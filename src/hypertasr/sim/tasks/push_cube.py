"""push_cube: push the named cube onto the target."""

from __future__ import annotations

from mani_skill.envs.tasks.tabletop.push_cube import PushCubeEnv
from mani_skill.utils.registration import register_env

from hypertasr.sim.base import SuiteTask, Variation
from hypertasr.sim.colors import PALETTE, set_actor_color

PUSH_COLORS = ("red", "green", "blue", "yellow", "purple", "cyan")


class CorridorTask(SuiteTask):
    """Shared by push_cube and pull_cube: one coloured cube moved along x onto a target."""

    VARIATION_TYPE = "color"
    NUM_DISTRACTORS = 1
    DIRECTION = 1.0

    @classmethod
    def variations(cls) -> list[Variation]:
        verb = "push" if cls.DIRECTION > 0 else "pull"
        tail = "to the target" if cls.DIRECTION > 0 else "towards you onto the target"
        return [Variation(i, f"{verb} the {c} cube {tail}", {"target": c}) for i, c in enumerate(PUSH_COLORS)]

    def _apply_variation(self, variation: Variation) -> None:
        target = variation.attrs["target"]
        set_actor_color(self.obj, PALETTE[target])
        self._color_distractors(self._distractor_colors({target}))

    def _keep_out(self):
        x, y = self._xy(self.obj)
        gx, gy = self._xy(self.goal_region)
        # The cube, the target disc and the corridor the gripper sweeps between them.
        corridor = [(x + t * (gx - x), y + t * (gy - y), 0.04) for t in (-0.3, 0.0, 0.3, 0.6)]
        return corridor + [(gx, gy, self.goal_radius)]


@register_env("HT-PushCube-v1", max_episode_steps=400)
class HTPushCubeEnv(CorridorTask, PushCubeEnv):
    """**Task Description:** push the cube of the named colour forward onto the red-white target.

    **Randomizations:**
    - the cube's xy in [-0.1, 0.1]^2 (as PushCube-v1); the target is 0.2 m ahead of it in +x;
    - the cube's colour, one of 6 (the variation);
    - 1 distractor cube of another colour, kept clear of the push corridor.

    **Success Conditions:**
    - the named cube's xy is within 0.1 m of the target centre and it is still on the table.
    """

    SUITE_NAME = "push_cube"
    DIRECTION = 1.0
