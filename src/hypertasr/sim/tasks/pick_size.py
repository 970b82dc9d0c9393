"""pick_size: pick up the small or the large cube."""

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

SIZES = {"small": 0.015, "large": 0.025}
SIZE_COLORS = ("red", "green", "blue", "yellow")
LIFT_HEIGHT = 0.15


@register_env("HT-PickSize-v1", max_episode_steps=400)
class HTPickSizeEnv(SuiteTask, PickCubeEnv):
    """**Task Description:** two cubes of one colour lie on the table, a small (3 cm) and a large
    (5 cm) one; pick up the named one and lift it 15 cm.

    **Randomizations:**
    - both cubes' xy in [-0.1, 0.1]^2, at least 8 cm apart, and their yaw;
    - which size is the target (2) and the shared colour (4): 8 variations.

    **Success Conditions:**
    - the target cube is within 2.5 cm of the point 15 cm above its start position;
    - the robot is static (joint velocity < 0.2).
    """

    SUITE_NAME = "pick_size"
    VARIATION_TYPE = "size"

    @classmethod
    def variations(cls) -> list[Variation]:
        return [
            Variation(len(SIZE_COLORS) * si + ci, f"pick up the {s} {c} cube", {"size": s, "color": c})
            for si, s in enumerate(SIZES)
            for ci, c in enumerate(SIZE_COLORS)
        ]

    def _load_scene(self, options: dict):
        super()._load_scene(options)
        self.cubes = {
            name: actors.build_cube(
                self.scene, half_size=h, color=[1, 0, 0, 1], name=f"cube_{name}",
                initial_pose=sapien.Pose(p=[0.5, 1.0 + h, h]),
            )
            for name, h in SIZES.items()
        }
        # PickCube's own cube is parked off the table; `self.cube` points at the target below.
        self._parked = self.cube

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        super()._initialize_episode(env_idx, options)
        rng = np.random.RandomState(int(self._episode_seed[0]) % (2**31) + 7)
        self._parked.set_pose(Pose.create_from_pq(torch.tensor([[0.8, 0.8, 0.02]])))
        xy = []
        while len(xy) < 2:
            p = rng.uniform(-0.1, 0.1, size=2)
            if all(np.linalg.norm(p - q) >= 0.08 for q in xy):
                xy.append(p)
        for (name, h), p in zip(SIZES.items(), xy, strict=True):
            yaw = rng.uniform(0, np.pi / 2)
            q = [np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]
            self.cubes[name].set_pose(Pose.create_from_pq(torch.tensor([[p[0], p[1], h]]), torch.tensor([q])))
        target = self.variations()[self.variation_index].attrs["size"]
        self.cube = self.cubes[target]
        self.cube_half_size = SIZES[target]
        goal = self.cube.pose.p.clone()
        goal[:, 2] = SIZES[target] + LIFT_HEIGHT
        self.goal_site.set_pose(Pose.create_from_pq(goal))

    def _apply_variation(self, variation: Variation) -> None:
        for cube in self.cubes.values():
            set_actor_color(cube, PALETTE[variation.attrs["color"]])
