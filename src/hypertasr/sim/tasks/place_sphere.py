"""place_sphere: place the named sphere in the bin."""

from __future__ import annotations

from mani_skill.envs.tasks.tabletop.place_sphere import PlaceSphereEnv
from mani_skill.utils.registration import register_env

from hypertasr.sim.base import SuiteTask, Variation
from hypertasr.sim.colors import PALETTE, set_actor_color

SPHERE_COLORS = ("red", "green", "blue", "yellow", "purple", "cyan")


@register_env("HT-PlaceSphere-v1", max_episode_steps=400)
class HTPlaceSphereEnv(SuiteTask, PlaceSphereEnv):
    """**Task Description:** pick up the sphere of the named colour and place it in the bin.

    **Randomizations:**
    - the sphere's xy in [-0.1, -0.05] x [-0.1, 0.1] and the bin's xy in [0, 0.1] x [-0.1, 0.1]
      (as PlaceSphere-v1);
    - the sphere's colour, one of 6 (the variation);
    - 1 distractor cube of another colour, clear of the sphere, the bin and the path between them.

    **Success Conditions:**
    - the sphere rests in the bin, static and released (as PlaceSphere-v1).
    """

    SUITE_NAME = "place_sphere"
    VARIATION_TYPE = "color"
    NUM_DISTRACTORS = 1

    @classmethod
    def variations(cls) -> list[Variation]:
        return [Variation(i, f"place the {c} sphere in the bin", {"target": c}) for i, c in enumerate(SPHERE_COLORS)]

    def _apply_variation(self, variation: Variation) -> None:
        target = variation.attrs["target"]
        set_actor_color(self.obj, PALETTE[target])
        set_actor_color(self.bin, PALETTE["white"])
        self._color_distractors(self._distractor_colors({target, "white"}))

    def _keep_out(self):
        (x, y), (bx, by) = self._xy(self.obj), self._xy(self.bin)
        return [(x + t * (bx - x), y + t * (by - y), 0.05) for t in (0.0, 0.5, 1.0)]
