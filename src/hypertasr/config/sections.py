"""The pipeline's own params sections: demos, keyposes, language, train_runs, eval, report.

Each is a frozen dataclass whose ``validate(key)`` checks its values against
the schema alone; names that must exist in a registry (tasks, variants) are
checked by ``hypertasr.stage.check_registries``, above the libraries that own
those registries.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from hypertasr.config.schema import check as _check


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
    max_move_steps: int = 200
    """Skip a solved seed when one planner call took more than this many control steps (0: no
    limit).  Such a move is a detour whose waypoints the arm slows down at, and the keyframe
    heuristic reads each slow-down as a stop: one pull_cube_tool demo had a 774-step move and
    60 keyframes instead of 6.  Moves of accepted demos take 6-57 steps (99th percentile)."""

    def validate(self, key: str) -> None:
        _check(self.per_task > 0, f"{key}.per_task", f"must be > 0, got {self.per_task}")
        _check(self.per_task <= 10_000, f"{key}.per_task", f"must be <= 10000, got {self.per_task}")
        _check(self.seed_start >= 1_000_000, f"{key}.seed_start",
               f"must be >= 1000000 so demo seeds never meet eval seeds, got {self.seed_start}")
        _check(self.max_attempts >= self.per_task, f"{key}.max_attempts",
               f"must be >= per_task ({self.per_task}), got {self.max_attempts}")
        _check(50 <= self.max_steps <= 5000, f"{key}.max_steps", f"must be in [50, 5000], got {self.max_steps}")
        _check(self.max_move_steps == 0 or 10 <= self.max_move_steps <= self.max_steps,
               f"{key}.max_move_steps",
               f"must be 0 (no limit) or in [10, max_steps ({self.max_steps})], got {self.max_move_steps}")


DEMO_SEED_SPAN = 1_000_000
"""A demo split's seeds live in [seed_start, seed_start + DEMO_SEED_SPAN)."""


@dataclass(frozen=True)
class ValParams:
    per_task: int = 5
    """Held-out validation demos per task (stages val_demos@ and val_keyposes@): recorded by the
    same code as the training demos, on their own seeds, for the offline metric only."""
    seed_start: int = 30_000_000
    """First validation demo seed; the validation seeds, the training demo seeds and the eval
    seeds are three disjoint ranges."""

    def validate(self, key: str) -> None:
        _check(1 <= self.per_task <= 1000, f"{key}.per_task", f"must be in [1, 1000], got {self.per_task}")
        _check(self.seed_start >= 1_000_000, f"{key}.seed_start",
               f"must be >= 1000000 so validation seeds never meet eval seeds, got {self.seed_start}")


@dataclass(frozen=True)
class OfflineParams:
    hit_cm: float = 3.0
    """A prediction is a hit within this distance of the target keypose (cm) ..."""
    hit_cm_gripper_change: float = 1.5
    """... or within this one at keyposes where the gripper opens or closes (a grasp needs it) ..."""
    hit_deg: float = 15.0
    """... with a rotation error up to this (degrees, the gripper's 180-degree symmetry allowed)
    and the right gripper state."""
    noop_cm: float = 1.0
    """A no-op: the prediction is within this distance of the current gripper position ..."""
    noop_target_cm: float = 3.0
    """... while the target is farther than this from it (the policy would not move)."""

    def validate(self, key: str) -> None:
        for name in ("hit_cm", "hit_cm_gripper_change", "hit_deg", "noop_cm", "noop_target_cm"):
            v = getattr(self, name)
            _check(0 < v <= 100, f"{key}.{name}", f"must be in (0, 100], got {v}")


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


RUN_SEEDS_LIMIT = 1000
"""Training seeds are in [0, RUN_SEEDS_LIMIT)."""


@dataclass(frozen=True)
class RunSpec:
    variant: str = ""
    """The variant trained (a key of the variant registry)."""
    seed: int = 0
    """Its training seed."""


@dataclass(frozen=True)
class TrainRuns:
    runs: dict[str, RunSpec] = field(default_factory=dict)
    """Trained runs by name, ``<variant>-<seed>: {variant: ..., seed: ...}``: the train@, offline@
    and eval@ stages iterate over it (``foreach``), so the name is the stage's and the run
    directory's.  Variants may have different numbers of seeds: the claims' variants get several,
    ablations may get one."""

    @property
    def pairs(self) -> tuple[tuple[str, int], ...]:
        """(variant, seed) of every run, in the order listed."""
        return tuple((r.variant, r.seed) for r in self.runs.values())

    @property
    def variants(self) -> tuple[str, ...]:
        """Every variant with a run, in order of first appearance."""
        return tuple(dict.fromkeys(v for v, _ in self.pairs))

    def seeds(self, variant: str) -> tuple[int, ...]:
        """Training seeds of ``variant``'s runs, ascending."""
        return tuple(sorted(s for v, s in self.pairs if v == variant))

    def validate(self, key: str) -> None:
        _check(len(self.runs) > 0, f"{key}.runs", "must name at least one run")
        for name, r in self.runs.items():
            _check(0 <= r.seed < RUN_SEEDS_LIMIT, f"{key}.runs.{name}.seed",
                   f"must be in [0, {RUN_SEEDS_LIMIT}), got {r.seed}")
            _check(name == f"{r.variant}-{r.seed}", f"{key}.runs.{name}",
                   f"a run is named '<variant>-<seed>': expected '{r.variant}-{r.seed}'")


SEEDS_LIMIT = 1000
"""Eval seeds are in [0, SEEDS_LIMIT)."""
EPISODES_PER_SEED = 1000
"""Episodes per (eval seed, task) are at most this (the size of an eval seed's block)."""
EPISODE_SEED_LIMIT = SEEDS_LIMIT * EPISODES_PER_SEED
"""Every eval episode seed is below this (``hypertasr.eval.seeds``); demo seeds start at or above it."""


def max_episode_seed(eval_seeds: Sequence[int], episodes_per_task: int) -> int:
    """An upper bound of every seed ``eval.seeds.episode_seed`` gives for these eval seeds (any task)."""
    if not eval_seeds:
        return -1
    return EPISODES_PER_SEED * max(int(s) for s in eval_seeds) + EPISODES_PER_SEED - 1


EVAL_BACKENDS = ("local", "ray")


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
    backend: str = "local"
    """local: worker processes on this machine; ray: Ray tasks on the cluster at RAY_ADDRESS (a
    local one when unset).  Results do not depend on it."""

    def validate(self, key: str) -> None:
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
        _check(self.backend in EVAL_BACKENDS, f"{key}.backend",
               f"unknown backend '{self.backend}'; known: {', '.join(EVAL_BACKENDS)}")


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
    """Training seed of the runs the maps come from (``<variant>-<seed>`` must be in train_runs.runs)."""
    rollout_variant: str = "3dda_hypertasr"
    """Variant whose rollout strips (a successful and a failed episode per task) the report shows."""
    alpha: float = 0.05
    """Significance level of the claim tests (one-sided Welch t-tests across seeds)."""
    min_effect: float = 0.05
    """Smallest success-rate difference (absolute, 0.05 = 5 points) a claimed improvement must reach;
    a claim is 'not supported' when the data rule out an effect this large."""
    equivalence_margin: float = 0.05
    """Claim 6 ('roughly equal'): equivalent when the difference is within +- this (TOST)."""
    claim_ci_target: float = 0.05
    """The 95% CI half-width (success rate, 0.05 = 5 points) the report's power calculation projects
    the training runs for."""
    commit: str = ""
    """Commit shown on the page; pass it with `dvc exp run -S report.commit=$(git rev-parse HEAD)`.
    Empty by default so that the report's bytes do not change on every commit."""

    def validate(self, key: str) -> None:
        _check(self.saliency_episode >= 0, f"{key}.saliency_episode", f"must be >= 0, got {self.saliency_episode}")
        _check(0 < self.alpha < 0.5, f"{key}.alpha", f"must be in (0, 0.5), got {self.alpha}")
        _check(0 <= self.min_effect <= 1, f"{key}.min_effect", f"must be in [0, 1], got {self.min_effect}")
        _check(0 < self.equivalence_margin <= 1, f"{key}.equivalence_margin",
               f"must be in (0, 1], got {self.equivalence_margin}")
        _check(0 < self.claim_ci_target <= 1, f"{key}.claim_ci_target",
               f"must be in (0, 1], got {self.claim_ci_target}")
        _check(all(c in "0123456789abcdef" for c in self.commit) and len(self.commit) <= 40, f"{key}.commit",
               f"must be empty or a hex commit id, got {self.commit!r}")

    def check_against(self, tasks: Sequence[str], runs: TrainRuns) -> None:
        """Cross-section checks: the report's tasks, variants and seed must be ones the pipeline runs."""
        for i, t in enumerate(self.saliency_tasks):
            _check(t in tasks, f"report.saliency_tasks[{i}]", f"task '{t}' is not in tasks")
        for i, v in enumerate(self.saliency_variants):
            _check((v, self.saliency_seed) in runs.pairs, "report.saliency_seed",
                   f"run '{v}-{self.saliency_seed}' (report.saliency_variants[{i}] at this seed) is not in "
                   "train_runs.runs")
        _check(self.rollout_variant in runs.variants, "report.rollout_variant",
               f"variant '{self.rollout_variant}' has no run in train_runs.runs")
