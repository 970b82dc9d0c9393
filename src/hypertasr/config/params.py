"""The root of params: :class:`Params`, and ``load_params`` that reads a params file into it."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hypertasr.config.encoders import BackboneConfig, VAEConfig
from hypertasr.config.model import ModelConfig
from hypertasr.config.schema import check as _check
from hypertasr.config.schema import from_dict, read_yaml, to_dict
from hypertasr.config.sections import (
    DEMO_SEED_SPAN,
    DemoParams,
    EvalParams,
    KeyposeParams,
    LanguageParams,
    OfflineParams,
    ReportParams,
    TrainRuns,
    ValParams,
    max_episode_seed,
)
from hypertasr.config.train import TrainConfig

DEVICES = ("auto", "cpu", "cuda")


@dataclass(frozen=True)
class Params:
    profile: str = "default"
    """Name of the profile these params came from; recorded in every output."""
    tasks: tuple[str, ...] = ()
    """Tasks of the suite to run (see hypertasr.sim.suite.TASKS)."""
    demos: DemoParams = field(default_factory=DemoParams)
    val: ValParams = field(default_factory=ValParams)
    """The held-out validation demos of the offline metric (val_demos@, val_keyposes@, offline@)."""
    keyposes: KeyposeParams = field(default_factory=KeyposeParams)
    device: str = "auto"
    """Where torch runs training, the eval policy and saliency: cpu, cuda, or auto (cuda when
    available).  It changes the bytes; the device used is written into each output's config."""
    seed: int = 0
    """Seed of the encoder pretraining stages (progress_encoder, backbone)."""
    language: LanguageParams = field(default_factory=LanguageParams)
    progress_encoder: VAEConfig = field(default_factory=VAEConfig)
    backbone: BackboneConfig = field(default_factory=BackboneConfig)
    scene_bounds: tuple[float, ...] = (-0.40, -0.33, -0.02, 0.26, 0.33, 0.64)
    """Workspace (x_min, y_min, z_min, x_max, y_max, z_max) in metres: the voxel grid's box,
    point-cloud crop and position normalisation."""
    model: ModelConfig = field(default_factory=ModelConfig)
    """Model sizes shared by every variant (scene_bounds, image_size, psi_dim come from above)."""
    train: TrainConfig = field(default_factory=TrainConfig)
    """Training settings shared by every variant; `variants.<name>` overrides some per variant."""
    variants: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Per-variant overrides of `train` (the paper: LAMB 5e-4 for GNFactor, Adam 1e-4 for 3DDA)."""
    train_runs: TrainRuns = field(default_factory=TrainRuns)
    train_augment_shift: float = 0.0
    """Max random scene translation (metres) per axis during training; 0 disables."""
    train_augment_yaw_deg: float = 0.0
    """Max random scene rotation (degrees) about the vertical axis through the workspace centre
    during training, before the translation; 0 disables."""
    offline: OfflineParams = field(default_factory=OfflineParams)
    """The offline keypose metric on the validation demos (offline@<variant>-<seed>)."""
    eval: EvalParams = field(default_factory=EvalParams)
    """Closed-loop evaluation of every trained run (eval@<variant>-<seed>) and the oracle."""
    report: ReportParams = field(default_factory=ReportParams)
    """The report stage and its saliency maps (which variants, tasks, claim-test settings)."""

    def validate(self, key: str = "") -> None:
        _check(len(self.tasks) > 0, "tasks", "must name at least one task")
        _check(len(set(self.tasks)) == len(self.tasks), "tasks", "lists a task twice")
        _check(self.device in DEVICES, "device", f"unknown device '{self.device}'; known: {', '.join(DEVICES)}")
        _check(self.profile.replace("_", "").isalnum(), "profile", f"must be a plain name, got {self.profile!r}")
        _check(0 <= self.train_augment_shift <= 0.5, "train_augment_shift",
               f"must be in [0, 0.5], got {self.train_augment_shift}")
        _check(0 <= self.train_augment_yaw_deg <= 180, "train_augment_yaw_deg",
               f"must be in [0, 180], got {self.train_augment_yaw_deg}")
        top = max_episode_seed(self.eval.seeds, self.eval.episodes_per_task)
        _check(top < self.demos.seed_start, "eval.seeds",
               f"episode seeds reach {top}, which overlaps the demo seeds (>= demos.seed_start = "
               f"{self.demos.seed_start})")
        _check(abs(self.val.seed_start - self.demos.seed_start) >= DEMO_SEED_SPAN, "val.seed_start",
               f"must be at least {DEMO_SEED_SPAN} away from demos.seed_start ({self.demos.seed_start}) so "
               f"validation and training demos never share a seed, got {self.val.seed_start}")
        _check(top < self.val.seed_start, "eval.seeds",
               f"episode seeds reach {top}, which overlaps the validation seeds (>= val.seed_start = "
               f"{self.val.seed_start})")
        _check(self.demos.max_attempts >= self.val.per_task, "demos.max_attempts",
               f"must be >= val.per_task ({self.val.per_task}), got {self.demos.max_attempts}")
        if self.train_runs.variants:
            self.report.check_against(self.tasks, self.train_runs)
        b = self.scene_bounds
        _check(len(b) == 6 and all(b[i] < b[i + 3] for i in range(3)), "scene_bounds",
               f"must be [x_min, y_min, z_min, x_max, y_max, z_max] with min < max, got {list(b)}")
        for paradigm in ("voxel", "pointcloud"):
            self.model_config(paradigm).validate("model")
        size = self.keyposes.image_size
        _check(size % max(self.model.voxel_image_size, 1) == 0, "model.voxel_image_size",
               f"must divide keyposes.image_size ({size}), got {self.model.voxel_image_size}")
        _check(self.backbone.crop <= size, "backbone.crop",
               f"must be at most keyposes.image_size ({size}), got {self.backbone.crop}")
        fine = size // self.backbone.stride
        _check(fine % self.model.pc_token_pool == 0, "model.pc_token_pool",
               f"must divide the point-cloud feature map's side (keyposes.image_size / backbone.stride = {fine}), "
               f"got {self.model.pc_token_pool}")
        if self.train_runs.variants:
            for name in self.train_runs.variants:
                _check(name in self.variants, f"variants.{name}", "missing: every trained variant needs "
                       "its block (use {} for no overrides)")
                self.train_config(name)  # overrides must form a valid TrainConfig

    def train_config(self, variant: str) -> TrainConfig:
        """`train` with the variant's overrides applied (errors name `variants.<variant>.<key>`)."""
        base = to_dict(self.train)
        for k in self.variants.get(variant, {}):
            _check(k in base, f"variants.{variant}.{k}", f"unknown key; known: {', '.join(sorted(base))}")
        merged = {**base, **self.variants.get(variant, {})}
        return from_dict(type(self.train), merged, f"variants.{variant}")

    def demo_params(self, split: str) -> DemoParams:
        """The demo settings of ``split``: ``train`` (params ``demos``) or ``val`` (``demos`` with
        ``val``'s count and seeds)."""
        if split == "train":
            return self.demos
        if split == "val":
            return dataclasses.replace(self.demos, per_task=self.val.per_task, seed_start=self.val.seed_start)
        raise ValueError(f"unknown demo split {split!r}; known: train, val")

    def image_size(self, paradigm: str | None = None) -> int:
        """The image size a policy of ``paradigm`` reads: ``model.voxel_image_size`` for the voxel
        paradigm when set, else the rendered ``keyposes.image_size``."""
        if paradigm == "voxel" and self.model.voxel_image_size:
            return self.model.voxel_image_size
        return self.keyposes.image_size

    def model_config(self, paradigm: str | None = None) -> ModelConfig:
        """`model` with scene_bounds, psi width and the image size of ``paradigm``
        (:meth:`image_size`) taken from their own params."""
        return dataclasses.replace(self.model, scene_bounds=tuple(self.scene_bounds),
                                   image_size=self.image_size(paradigm),
                                   psi_dim=self.progress_encoder.latent_dim)


def load_params(path: str | Path = "params.yaml", check_names: Callable[[Params], None] | None = None) -> Params:
    """Read and validate a params file against the schema.  Raises ParamsError naming the bad key.

    ``check_names`` (``hypertasr.stage.check_registries``, which knows the task and variant
    registries) runs after every section's own checks and before the cross-section ones, so that
    an unknown name is reported as itself, not as a reference to it that does not resolve."""
    params = from_dict(Params, read_yaml(path), validate=False)
    if check_names is not None:
        check_names(params)
    params.validate("")
    return params
