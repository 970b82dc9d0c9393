"""pick_cube: pick up the named cube among distractors."""

from __future__ import annotations

import torch
from mani_skill.envs.tasks.tabletop.pick_cube import PickCubeEnv
from mani_skill.utils.registration import register_env
from mani_skill.utils.structs.pose import Pose

from hypertasr.sim.base import SuiteTask, Variation
from hypertasr.sim.colors import COLOR_NAMES, PALETTE, set_actor_color

LIFT_HEIGHT = 0.15


@register_env("HT-PickCube-v1", max_episode_steps=400)
class HTPickCubeEnv(SuiteTask, PickCubeEnv):
    """**Task Description:** pick up the cube of the named colour and lift it 15 cm above the table.

    **Randomizations:**
    - the target cube's xy in [-0.1, 0.1]^2 and its yaw (as PickCube-v1);
    - the target colour: one of 8 (the variation);
    - 2 distractor cubes of other colours, placed at least 9 cm from the target.

    **Success Conditions:**
    - the target cube is within 2.5 cm of the point 15 cm above its start position;
    - the robot is static (joint velocity < 0.2).
    """

    SUITE_NAME = "pick_cube"
    VARIATION_TYPE = "color"
    NUM_DISTRACTORS = 2

    @classmethod
    def variations(cls) -> list[Variation]:
        return [Variation(i, f"pick up the {c} cube", {"target": c}) for i, c in enumerate(COLOR_NAMES)]

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        super()._initialize_episode(env_idx, options)
        # The goal is a fixed lift above the cube, so it is observable from the image.
        goal = self.cube.pose.p.clone()
        goal[:, 2] = self.cube_half_size + LIFT_HEIGHT
        self.goal_site.set_pose(Pose.create_from_pq(goal))

    def _apply_variation(self, variation: Variation) -> None:
        target = variation.attrs["target"]
        set_actor_color(self.cube, PALETTE[target])
        self._color_distractors(self._distractor_colors({target}))

    def _keep_out(self):
        return [(*self._xy(self.cube), 0.03)]
