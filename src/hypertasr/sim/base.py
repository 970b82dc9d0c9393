"""Shared machinery of the language-conditioned task suite.

``SuiteTask`` is a mixin placed before a ManiSkill task class.  It adds

- a fixed front RGB-D camera (the single view of the paper's setting);
- a list of variations, each with its own instruction; the variation of an
  episode is drawn from the episode seed (or forced with
  ``reset(options={"variation": i})``) and re-applied on every reset, so
  restoring a recorded state after ``reset(seed)`` reproduces the scene;
- distractor objects whose poses are part of the env state (they are actors),
  placed by rejection sampling away from the task's objects.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import sapien
import torch
from mani_skill.sensors.camera import CameraConfig
from mani_skill.utils import sapien_utils
from mani_skill.utils.building import actors
from mani_skill.utils.structs.pose import Pose

from hypertasr.sim.brdf_lut import install_brdf_lut
from hypertasr.sim.colors import PALETTE, set_actor_color

FRONT_CAMERA = "front"
# In front of the table, facing the robot (the robot base is at x = -0.615).
FRONT_EYE = (0.32, 0.0, 0.52)
FRONT_TARGET = (-0.12, 0.0, 0.02)
FRONT_FOV = 1.0  # radians


def front_picture(u, camera: str) -> tuple[dict, dict]:
    """One picture of ``camera`` alone: its RGB, depth and segmentation textures (ManiSkill's
    texture transforms) and its parameters, as ``BaseEnv.get_obs`` gives them in "rgbd" mode.

    It is ``BaseEnv._get_obs_sensor_data`` for one sensor: hide the task's hidden objects, update
    the render (sensor poses included), take the picture, read the textures.  ``get_obs`` also
    renders every other sensor, and the ``panda_wristcam`` robot of stack_cube and stack_pyramid
    carries a hand camera nothing reads; it evaluates the task, too.  Depth and segmentation
    come from one read of the same texture (``tests/eval/test_maniskill_env.py`` compares the
    arrays with ``get_obs``'s to the bit).  The eval env and the keypose stages read their frames
    through it."""
    for obj in u._hidden_objects:
        obj.hide_visual()
    u.scene.update_render(update_sensors=True, update_human_render_cameras=False)
    sensor = u.scene.sensors[camera]
    sensor.capture()
    return (sensor.get_obs(rgb=True, depth=True, position=False, segmentation=True),
            sensor.get_params())


@dataclass(frozen=True)
class Variation:
    """One variation of a task: its attributes and the instruction that names them."""

    index: int
    instruction: str
    attrs: dict[str, Any] = field(default_factory=dict)


class SuiteTask:
    """Mixin for a suite task.  Subclasses set the class variables and hooks below."""

    SUITE_NAME: ClassVar[str] = ""
    VARIATION_TYPE: ClassVar[str] = "color"
    NUM_DISTRACTORS: ClassVar[int] = 0
    DISTRACTOR_HALF_SIZE: ClassVar[float] = 0.02
    DISTRACTOR_REGION: ClassVar[tuple[float, float, float, float]] = (-0.15, -0.25, 0.15, 0.25)
    DISTRACTOR_CLEARANCE: ClassVar[float] = 0.09
    image_size: int = 128

    def __init__(self, *args, image_size: int = 128, **kwargs):
        self.image_size = image_size
        self.variation_index = 0
        super().__init__(*args, **kwargs)

    # ----------------------------------------------------------------- hooks
    @classmethod
    def variations(cls) -> list[Variation]:
        raise NotImplementedError

    def _apply_variation(self, variation: Variation) -> None:
        """Recolour / reconfigure actors for ``variation``."""
        raise NotImplementedError

    def _keep_out(self) -> list[tuple[float, float, float]]:
        """(x, y, radius) discs that distractors must avoid: task objects, goals, paths."""
        return []

    # --------------------------------------------------------------- camera
    @property
    def _default_sensor_configs(self):
        pose = sapien_utils.look_at(eye=FRONT_EYE, target=FRONT_TARGET)
        return [CameraConfig(FRONT_CAMERA, pose, self.image_size, self.image_size, FRONT_FOV, 0.01, 10)]

    def _setup_sensors(self, options: dict):
        """ManiSkill's sensors, each given the stored BRDF table (``hypertasr.sim.brdf_lut``): the
        process's first picture then skips svulkan2's 7-18 s table computation."""
        super()._setup_sensors(options)
        install_brdf_lut([*self.scene.sensors.values(), *self.scene.human_render_cameras.values()])

    # ------------------------------------------------------------ lifecycle
    @property
    def instruction(self) -> str:
        return self.variations()[self.variation_index].instruction

    def _load_scene(self, options: dict):
        super()._load_scene(options)
        self.distractors = [
            actors.build_cube(
                self.scene,
                half_size=self.DISTRACTOR_HALF_SIZE,
                color=[0.5, 0.5, 0.5, 1],
                name=f"distractor_{i}",
                initial_pose=sapien.Pose(p=[1.0 + i, 2.0, self.DISTRACTOR_HALF_SIZE]),
            )
            for i in range(self.NUM_DISTRACTORS)
        ]

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        super()._initialize_episode(env_idx, options)
        rng = self._batched_episode_rng[0]
        options = options or {}
        n = len(self.variations())
        forced = options.get("variation")
        # Always draw, so a forced variation leaves the rest of the scene (distractors) as the
        # seed alone would make it.
        drawn = int(rng.randint(0, n))
        if forced is not None:
            if not 0 <= int(forced) < n:
                raise ValueError(f"variation {forced} out of range for {self.SUITE_NAME} ({n} variations)")
            self.variation_index = int(forced)
        else:
            self.variation_index = drawn
        variation = self.variations()[self.variation_index]
        self._apply_variation(variation)
        self._place_distractors(rng)

    # -------------------------------------------------------------- helpers
    def _place_distractors(self, rng: np.random.RandomState) -> None:
        if not self.distractors:
            return
        discs = list(self._keep_out())
        x0, y0, x1, y1 = self.DISTRACTOR_REGION
        h = self.DISTRACTOR_HALF_SIZE
        for d in self.distractors:
            for _ in range(200):
                x, y = rng.uniform(x0, x1), rng.uniform(y0, y1)
                if all((x - cx) ** 2 + (y - cy) ** 2 >= (r + self.DISTRACTOR_CLEARANCE) ** 2 for cx, cy, r in discs):
                    break
            yaw = rng.uniform(0, np.pi / 2)
            q = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
            d.set_pose(Pose.create_from_pq(torch.tensor([[x, y, h]]), torch.tensor([q])))
            discs.append((x, y, h))

    @staticmethod
    def _xy(actor) -> tuple[float, float]:
        p = actor.pose.p[0]
        return float(p[0]), float(p[1])

    def _color_distractors(self, names: list[str]) -> None:
        for d, name in zip(self.distractors, names, strict=True):
            set_actor_color(d, PALETTE[name])

    def _distractor_colors(self, exclude: set[str], rng_offset: int = 0) -> list[str]:
        """Distractor colours: the palette minus ``exclude``, in a seed-dependent order."""
        pool = [c for c in PALETTE if c not in exclude]
        rng = np.random.RandomState(int(self._episode_seed[0]) % (2**31) + rng_offset)
        rng.shuffle(pool)
        return pool[: len(self.distractors)]
