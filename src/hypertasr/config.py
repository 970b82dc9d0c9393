"""Typed, validated params.

Every params section is a frozen dataclass.  ``load_params`` reads
``params.yaml`` (or any profile), rejects unknown keys and out-of-range values
with an error that names the offending key, and returns a :class:`Params`.
It runs before any simulator or model is built, so a bad file never touches
existing outputs.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import yaml

from hypertasr.errors import InputError

if TYPE_CHECKING:
    from hypertasr.encoders.backbone import BackboneConfig
    from hypertasr.encoders.vae import VAEConfig
    from hypertasr.models.config import ModelConfig
    from hypertasr.train.config import TrainConfig

T = TypeVar("T")


class ParamsError(InputError, ValueError):
    """A params file that does not fit the schema.  The message names the key."""


def _check(cond: bool, key: str, msg: str) -> None:
    if not cond:
        raise ParamsError(f"params key '{key}': {msg}")


@dataclass(frozen=True)
class DemoParams:
    per_task: int = 20
    """Successful demonstrations to record per task (the paper uses 20)."""
    seed_start: int = 10_000_000
    """First demo seed.  Demo seeds live in [seed_start, seed_start + 1e6); eval seeds below 1e6."""
    max_attempts: int = 200
    """Give up on a task after this many solver attempts (failed seeds are skipped and recorded)."""
    max_steps: int = 400
    """Control-step limit per episode during demo generation."""

    def validate(self, key: str) -> None:
        _check(self.per_task > 0, f"{key}.per_task", f"must be > 0, got {self.per_task}")
        _check(self.per_task <= 10_000, f"{key}.per_task", f"must be <= 10000, got {self.per_task}")
        _check(self.seed_start >= 1_000_000, f"{key}.seed_start",
               f"must be >= 1000000 so demo seeds never meet eval seeds, got {self.seed_start}")
        _check(self.max_attempts >= self.per_task, f"{key}.max_attempts",
               f"must be >= per_task ({self.per_task}), got {self.max_attempts}")
        _check(50 <= self.max_steps <= 5000, f"{key}.max_steps", f"must be in [50, 5000], got {self.max_steps}")


@dataclass(frozen=True)
class KeyposeParams:
    image_size: int = 128
    """Square front-camera resolution for RGB-D at keyframes (GNFactor uses 128)."""
    stop_velocity: float = 0.1
    """Joint-speed threshold of the PerAct/GNFactor stopped test (rad/s)."""
    stop_buffer: int = 4
    """Frames a stop must be separated from the previous keyframe."""
    depth_max: float = 2.0
    """Depth beyond this (metres) is treated as background and dropped from point clouds."""

    def validate(self, key: str) -> None:
        _check(16 <= self.image_size <= 512 and self.image_size % 8 == 0, f"{key}.image_size",
               f"must be a multiple of 8 in [16, 512], got {self.image_size}")
        _check(0 < self.stop_velocity <= 10, f"{key}.stop_velocity", f"must be in (0, 10], got {self.stop_velocity}")
        _check(0 <= self.stop_buffer <= 100, f"{key}.stop_buffer", f"must be in [0, 100], got {self.stop_buffer}")
        _check(0.1 <= self.depth_max <= 20, f"{key}.depth_max", f"must be in [0.1, 20], got {self.depth_max}")


@dataclass(frozen=True)
class LanguageParams:
    max_length: int = 32
    """Tokens kept per instruction (MiniLM wordpieces, incl. [CLS]/[SEP])."""

    def validate(self, key: str) -> None:
        _check(4 <= self.max_length <= 256, f"{key}.max_length", f"must be in [4, 256], got {self.max_length}")


@dataclass(frozen=True)
class TrainRuns:
    variants: tuple[str, ...] = ()
    """Variants to train and evaluate (the train@/eval@ matrix's first axis)."""
    seeds: tuple[int, ...] = (0,)
    """Training seeds (the matrix's second axis)."""

    def validate(self, key: str) -> None:
        from hypertasr.models.variants import variant_names

        known = variant_names()
        _check(len(self.variants) > 0, f"{key}.variants", "must name at least one variant")
        for i, v in enumerate(self.variants):
            _check(v in known, f"{key}.variants[{i}]", f"unknown variant '{v}'; known: {', '.join(known)}")
        _check(len(set(self.variants)) == len(self.variants), f"{key}.variants", "lists a variant twice")
        _check(len(self.seeds) > 0 and len(set(self.seeds)) == len(self.seeds), f"{key}.seeds",
               "must be a non-empty list of distinct seeds")
        for i, s in enumerate(self.seeds):
            _check(0 <= s < 1000, f"{key}.seeds[{i}]", f"must be in [0, 1000), got {s}")


EPISODE_SEED_LIMIT = 1_000_000
"""Every eval episode seed is below this (``hypertasr.eval.seeds``); demo seeds start at or above it."""


@dataclass(frozen=True)
class EvalParams:
    seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    """Eval seeds; per-task success is reported as mean and std over them (the paper uses 5)."""
    episodes_per_task: int = 25
    """Episodes per task and eval seed (the paper uses 25)."""
    max_keyposes: int = 25
    """Keyposes an episode may use before it fails with "keypose limit" (the paper: 25)."""
    workers: int = 1
    """Parallel worker processes, one simulator and one policy each; results do not depend on it."""

    def validate(self, key: str) -> None:
        from hypertasr.eval.seeds import EPISODES_PER_SEED, SEEDS_LIMIT

        _check(len(self.seeds) > 0, f"{key}.seeds", "must list at least one eval seed")
        _check(len(set(self.seeds)) == len(self.seeds), f"{key}.seeds", f"lists a seed twice: {list(self.seeds)}")
        for i, s in enumerate(self.seeds):
            _check(0 <= s < SEEDS_LIMIT, f"{key}.seeds[{i}]",
                   f"must be in [0, {SEEDS_LIMIT}) so that episode seeds stay below {EPISODE_SEED_LIMIT} "
                   f"and never meet the demo seeds (>= demos.seed_start), got {s}")
        _check(1 <= self.episodes_per_task <= EPISODES_PER_SEED, f"{key}.episodes_per_task",
               f"must be in [1, {EPISODES_PER_SEED}], got {self.episodes_per_task}")
        _check(1 <= self.max_keyposes <= 200, f"{key}.max_keyposes", f"must be in [1, 200], got {self.max_keyposes}")
        _check(1 <= self.workers <= 64, f"{key}.workers", f"must be in [1, 64], got {self.workers}")


@dataclass(frozen=True)
class ReportParams:
    saliency_variants: tuple[str, ...] = ("gnfactor", "gnfactor_hypertasr", "3dda", "3dda_hypertasr")
    """Variants whose attention maps (saliency@<variant>) the report shows; each paradigm's baseline
    is drawn beside its HyperTASR variants."""
    saliency_tasks: tuple[str, ...] = ("pick_cube", "stack_cube")
    """Tasks of the attention maps (paper Figure 3 shows two)."""
    saliency_episode: int = 0
    """Demo episode (index in data/keyposes/<task>) whose keyposes the maps are computed on."""
    saliency_seed: int = 0
    """Training seed of the runs the maps come from (one of train_runs.seeds)."""
    rollout_variant: str = "3dda_hypertasr"
    """Variant whose rollout strips (a successful and a failed episode per task) the report shows."""
    alpha: float = 0.05
    """Significance level of the claim tests (one-sided Welch t-tests across seeds)."""
    min_effect: float = 0.05
    """Smallest success-rate difference (absolute, 0.05 = 5 points) a claimed improvement must reach;
    a claim is 'not supported' when the data rule out an effect this large."""
    equivalence_margin: float = 0.05
    """Claim 6 ('roughly equal'): equivalent when the difference is within +- this (TOST)."""
    commit: str = ""
    """Commit shown on the page; pass it with `dvc exp run -S report.commit=$(git rev-parse HEAD)`.
    Empty by default so that the report's bytes do not change on every commit."""

    def validate(self, key: str) -> None:
        from hypertasr.models.variants import variant_names

        for i, v in enumerate(self.saliency_variants):
            _check(v in variant_names(), f"{key}.saliency_variants[{i}]",
                   f"unknown variant '{v}'; known: {', '.join(variant_names())}")
        _check(self.rollout_variant in variant_names(), f"{key}.rollout_variant",
               f"unknown variant '{self.rollout_variant}'; known: {', '.join(variant_names())}")
        _check(self.saliency_episode >= 0, f"{key}.saliency_episode", f"must be >= 0, got {self.saliency_episode}")
        _check(0 < self.alpha < 0.5, f"{key}.alpha", f"must be in (0, 0.5), got {self.alpha}")
        _check(0 <= self.min_effect <= 1, f"{key}.min_effect", f"must be in [0, 1], got {self.min_effect}")
        _check(0 < self.equivalence_margin <= 1, f"{key}.equivalence_margin",
               f"must be in (0, 1], got {self.equivalence_margin}")
        _check(all(c in "0123456789abcdef" for c in self.commit) and len(self.commit) <= 40, f"{key}.commit",
               f"must be empty or a hex commit id, got {self.commit!r}")

    def check_against(self, params: Params) -> None:
        """Cross-section checks: the report's tasks, variants and seed must be ones the pipeline runs."""
        for i, t in enumerate(self.saliency_tasks):
            _check(t in params.tasks, f"report.saliency_tasks[{i}]", f"task '{t}' is not in tasks")
        for i, v in enumerate(self.saliency_variants):
            _check(v in params.train_runs.variants, f"report.saliency_variants[{i}]",
                   f"variant '{v}' is not in train_runs.variants")
        _check(self.rollout_variant in params.train_runs.variants, "report.rollout_variant",
               f"variant '{self.rollout_variant}' is not in train_runs.variants")
        _check(self.saliency_seed in params.train_runs.seeds, "report.saliency_seed",
               f"seed {self.saliency_seed} is not in train_runs.seeds")


def _vae_default():
    from hypertasr.encoders.vae import VAEConfig

    return VAEConfig()


def _backbone_default():
    from hypertasr.encoders.backbone import BackboneConfig

    return BackboneConfig()


def _model_default():
    from hypertasr.models.config import ModelConfig

    return ModelConfig()


def _train_default():
    from hypertasr.train.config import TrainConfig

    return TrainConfig()


@dataclass(frozen=True)
class Params:
    profile: str = "default"
    """Name of the profile these params came from; recorded in every output."""
    tasks: tuple[str, ...] = ()
    """Tasks of the suite to run (see hypertasr.sim.suite.TASKS)."""
    demos: DemoParams = field(default_factory=DemoParams)
    keyposes: KeyposeParams = field(default_factory=KeyposeParams)
    seed: int = 0
    """Seed of the encoder pretraining stages (progress_encoder, backbone)."""
    language: LanguageParams = field(default_factory=LanguageParams)
    progress_encoder: VAEConfig = field(default_factory=_vae_default)
    backbone: BackboneConfig = field(default_factory=_backbone_default)
    scene_bounds: tuple[float, ...] = (-0.40, -0.33, -0.02, 0.26, 0.33, 0.64)
    """Workspace (x_min, y_min, z_min, x_max, y_max, z_max) in metres: the voxel grid's box,
    point-cloud crop and position normalisation."""
    model: ModelConfig = field(default_factory=_model_default)
    """Model sizes shared by every variant (scene_bounds, image_size, psi_dim come from above)."""
    train: TrainConfig = field(default_factory=_train_default)
    """Training settings shared by every variant; `variants.<name>` overrides some per variant."""
    variants: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Per-variant overrides of `train` (the paper: LAMB 5e-4 for GNFactor, Adam 1e-4 for 3DDA)."""
    train_runs: TrainRuns = field(default_factory=TrainRuns)
    train_augment_shift: float = 0.0
    """Max random scene translation (metres) per axis during training; 0 disables."""
    eval: EvalParams = field(default_factory=EvalParams)
    """Closed-loop evaluation of every trained run (eval@<variant>-<seed>) and the oracle."""
    report: ReportParams = field(default_factory=ReportParams)
    """The report stage and its saliency maps (which variants, tasks, claim-test settings)."""

    def validate(self, key: str) -> None:
        from hypertasr.sim.registry import TASK_NAMES

        _check(len(self.tasks) > 0, "tasks", "must name at least one task")
        for i, t in enumerate(self.tasks):
            _check(t in TASK_NAMES, f"tasks[{i}]", f"unknown task '{t}'; known: {', '.join(TASK_NAMES)}")
        _check(len(set(self.tasks)) == len(self.tasks), "tasks", "lists a task twice")
        _check(self.profile.replace("_", "").isalnum(), "profile", f"must be a plain name, got {self.profile!r}")
        _check(0 <= self.train_augment_shift <= 0.5, "train_augment_shift",
               f"must be in [0, 0.5], got {self.train_augment_shift}")
        from hypertasr.eval.seeds import max_episode_seed

        top = max_episode_seed(self.eval.seeds, self.eval.episodes_per_task)
        _check(top < self.demos.seed_start, "eval.seeds",
               f"episode seeds reach {top}, which overlaps the demo seeds (>= demos.seed_start = "
               f"{self.demos.seed_start})")
        if self.train_runs.variants:
            self.report.check_against(self)
        b = self.scene_bounds
        _check(len(b) == 6 and all(b[i] < b[i + 3] for i in range(3)), "scene_bounds",
               f"must be [x_min, y_min, z_min, x_max, y_max, z_max] with min < max, got {list(b)}")
        if self.train_runs.variants:
            from hypertasr.models.variants import variant_names

            for name in self.variants:
                _check(name in variant_names(), f"variants.{name}",
                       f"unknown variant; known: {', '.join(variant_names())}")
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
        try:
            return from_dict(type(self.train), merged, "train")
        except ParamsError as exc:
            raise ParamsError(str(exc).replace("'train.", f"'variants.{variant}.", 1)) from None

    def model_config(self) -> ModelConfig:
        """`model` with scene_bounds, image size and psi width taken from their own params."""
        return dataclasses.replace(self.model, scene_bounds=tuple(self.scene_bounds),
                                   image_size=self.keyposes.image_size,
                                   psi_dim=self.progress_encoder.latent_dim)


def _coerce(value: Any, tp: Any, key: str) -> Any:
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        _check(isinstance(value, Mapping), key, f"must be a mapping, got {type(value).__name__}")
        return from_dict(tp, value, key)
    if origin is tuple:
        _check(isinstance(value, (list, tuple)), key, f"must be a list, got {type(value).__name__}")
        (item_tp, _ellipsis) = typing.get_args(tp)
        return tuple(_coerce(v, item_tp, f"{key}[{i}]") for i, v in enumerate(value))
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _coerce(value, args[0], key)
    if tp is float:
        _check(isinstance(value, (int, float)) and not isinstance(value, bool), key,
               f"must be a number, got {value!r}")
        return float(value)
    if tp is int:
        _check(isinstance(value, int) and not isinstance(value, bool), key, f"must be an integer, got {value!r}")
        return value
    if tp is bool:
        _check(isinstance(value, bool), key, f"must be true or false, got {value!r}")
        return value
    if tp is str:
        _check(isinstance(value, str), key, f"must be a string, got {value!r}")
        return value
    if origin is dict:
        _check(isinstance(value, Mapping), key, f"must be a mapping, got {type(value).__name__}")
        _k_tp, v_tp = typing.get_args(tp)
        return {k: _coerce(v if v is not None else {}, v_tp, f"{key}.{k}") for k, v in value.items()}
    return value


def _section_types() -> dict[str, type]:
    """Section classes defined beside the code that uses them (imported lazily: they import us)."""
    from hypertasr.encoders.backbone import BackboneConfig
    from hypertasr.encoders.vae import VAEConfig
    from hypertasr.models.config import ModelConfig
    from hypertasr.train.config import TrainConfig

    return {"VAEConfig": VAEConfig, "BackboneConfig": BackboneConfig, "TrainConfig": TrainConfig,
            "ModelConfig": ModelConfig}


def from_dict(cls: type[T], data: Mapping[str, Any], key: str = "") -> T:
    """Build dataclass ``cls`` from ``data``; unknown keys and bad values raise ParamsError."""
    hints = typing.get_type_hints(cls, localns=_section_types())
    names = {f.name for f in dataclasses.fields(cls)}
    for k in data:
        full = f"{key}.{k}" if key else str(k)
        _check(k in names, full, f"unknown key; known keys here: {', '.join(sorted(names))}")
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.name in data:
            full = f"{key}.{f.name}" if key else f.name
            kwargs[f.name] = _coerce(data[f.name], hints[f.name], full)
    try:
        obj = cls(**kwargs)
    except ParamsError as exc:
        raise ParamsError(_qualify(str(exc), key)) from None
    except ValueError as exc:  # a section class's own check (e.g. ModelConfigError)
        raise ParamsError(f"params key '{key}': {exc}") from None
    validate = getattr(obj, "validate", None)
    if validate is not None:
        validate(key)
    return obj


def _qualify(message: str, key: str) -> str:
    """Prefix the key a nested section's own check names ('train.lr') with where it sits
    ('progress_encoder.train.lr')."""
    prefix = "params key '"
    if not key or not message.startswith(prefix):
        return message
    inner = message[len(prefix):].split("'", 1)[0]
    if inner.startswith(key):
        return message
    head, _, last = key.rpartition(".")
    if inner.split(".")[0] == last:
        full = f"{head}.{inner}" if head else inner
        return message.replace(f"{prefix}{inner}'", f"{prefix}{full}'", 1)
    return message


def load_params(path: str | Path = "params.yaml") -> Params:
    """Read and validate a params file.  Raises ParamsError naming the bad key."""
    path = Path(path)
    if not path.is_file():
        raise ParamsError(f"params file '{path}' does not exist")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f": line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None)
        raise ParamsError(f"params file '{path}' is not valid YAML{where}" + (f" ({problem})" if problem else "")) from None
    _check(isinstance(data, Mapping), "<root>", "params file must be a mapping")
    return from_dict(Params, data)


def to_dict(obj: Any) -> Any:
    """Plain-data view of a params dataclass (tuples become lists), for writing YAML/JSON."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_dict(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_dict(v) for k, v in obj.items()}
    return obj
