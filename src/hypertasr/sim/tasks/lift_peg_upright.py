"""lift_peg_upright: stand the named peg upright."""

from __future__ import annotations

from mani_skill.envs.tasks.tabletop.lift_peg_upright import LiftPegUprightEnv
from mani_skill.utils.registration import register_env

from hypertasr.sim.base import SuiteTask, Variation
from hypertasr.sim.colors import PALETTE, set_actor_color

PEG_COLORS = ("red", "green", "blue", "yellow", "purple", "orange")


@register_env("HT-LiftPegUpright-v1", max_episode_steps=400)
class HTLiftPegUprightEnv(SuiteTask, LiftPegUprightEnv):
    """**Task Description:** lift the peg of the named colour lying on the table and stand it upright.

    **Randomizations:**
    - the peg's xy in [-0.1, 0.1]^2 and its yaw (as LiftPegUpright-v1);
    - the peg's colour, one of 6 (the variation);
    - 1 distractor cube of another colour.

    **Success Conditions:**
    - the peg stands upright on the table (as LiftPegUpright-v1).
    """

    SUITE_NAME = "lift_peg_upright"
    VARIATION_TYPE = "color"
    NUM_DISTRACTORS = 1
    DISTRACTOR_CLEARANCE = 0.12

    @classmethod
    def variations(cls) -> list[Variation]:
        return [Variation(i, f"stand the {c} peg upright", {"target": c}) for i, c in enumerate(PEG_COLORS)]

    def _apply_variation(self, variation: Variation) -> None:
        target = variation.attrs["target"]
        set_actor_color(self.peg, PALETTE[target])
        self._color_distractors(self._distractor_colors({target}))

    def _keep_out(self):
        return [(*self._xy(self.peg), self.peg_half_length)]
