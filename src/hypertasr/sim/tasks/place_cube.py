"""place_cube: put the cube on the target disc of the named colour."""

from __future__ import annotations

import numpy as np
import sapien
import torch
from mani_skill.envs.tasks.tabletop.pick_cube import PickCubeEnv
from mani_skill.utils.building import actors
from mani_skill.utils.registration import register_env
from mani_skill.utils.structs.pose import Pose

from hypertasr.sim.base import SuiteTask, Variation
from hypertasr.sim.colors import PALETTE, set_actor_color

DISC_COLORS = ("red", "green", "blue", "yellow", "purple", "cyan")
DISC_RADIUS = 0.045
DISC_HALF_HEIGHT = 0.002


@register_env("HT-PlaceCube-v1", max_episode_steps=400)
class HTPlaceCubeEnv(SuiteTask, PickCubeEnv):
    """**Task Description:** pick up the white cube and place it on the disc of the named colour;
    a second disc of another colour is a distractor.

    **Randomizations:**
    - the cube's xy in [-0.1, 0.1]^2 and yaw (as PickCube-v1);
    - both discs' xy in [-0.15, 0.15] x [-0.2, 0.2], at least 12 cm from the cube and each other;
    - the target disc's colour, one of 6 (the variation), and the distractor disc's colour.

    **Success Conditions:**
    - the cube's centre is within the target disc's radius (xy), it rests on the table, it is
      not grasped, and the robot is static.
    """

    SUITE_NAME = "place_cube"
    VARIATION_TYPE = "color"

    @classmethod
    def variations(cls) -> list[Variation]:
        return [Variation(i, f"place the cube on the {c} target", {"target": c}) for i, c in enumerate(DISC_COLORS)]

    def _load_scene(self, options: dict):
        super()._load_scene(options)
        self.discs = [
            actors.build_cylinder(
                self.scene, radius=DISC_RADIUS, half_length=DISC_HALF_HEIGHT, color=[1, 1, 1, 1],
                name=f"disc_{i}", body_type="kinematic", add_collision=False,
                initial_pose=sapien.Pose(p=[1.0, 1.0 + i, DISC_HALF_HEIGHT], q=[0.7071068, 0, 0.7071068, 0]),
            )
            for i in range(2)
        ]

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        super()._initialize_episode(env_idx, options)
        rng = np.random.RandomState(int(self._episode_seed[0]) % (2**31) + 11)
        taken = [np.array(self._xy(self.cube))]
        for disc in self.discs:
            for _ in range(500):
                p = rng.uniform([-0.15, -0.2], [0.15, 0.2])
                if all(np.linalg.norm(p - q) >= 0.12 for q in taken):
                    break
            taken.append(p)
            # A cylinder's axis is x: rotate it to stand on the table as a flat disc.
            disc.set_pose(Pose.create_from_pq(torch.tensor([[p[0], p[1], DISC_HALF_HEIGHT]]),
                                              torch.tensor([[0.7071068, 0, 0.7071068, 0]])))
        self.target_disc = self.discs[0]
        goal = self.target_disc.pose.p.clone()
        goal[:, 2] = self.cube_half_size
        self.goal_site.set_pose(Pose.create_from_pq(goal))

    def _apply_variation(self, variation: Variation) -> None:
        target = variation.attrs["target"]
        pool = [c for c in DISC_COLORS if c != target]
        other = pool[int(self._episode_seed[0]) % len(pool)]
        set_actor_color(self.discs[0], PALETTE[target])
        set_actor_color(self.discs[1], PALETTE[other])
        set_actor_color(self.cube, PALETTE["white"])

    def evaluate(self):
        offset = self.cube.pose.p - self.target_disc.pose.p
        on_disc = torch.linalg.norm(offset[:, :2], axis=1) <= DISC_RADIUS
        on_table = self.cube.pose.p[:, 2] <= self.cube_half_size + 0.01
        grasped = self.agent.is_grasping(self.cube)
        static = self.agent.is_static(0.2)
        return {
            "success": on_disc & on_table & ~grasped & static,
            "is_on_disc": on_disc,
            "is_obj_placed": on_disc & on_table,
            "is_grasped": grasped,
            "is_robot_static": static,
        }
