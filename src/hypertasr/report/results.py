"""Load every upstream output the report reads into validated, typed records.

Inputs (paths relative to the repository root), every one a git-tracked (``cache: false``) output,
so that the report can be rebuilt from a commit without the DVC cache:

- ``runs/summary/<variant>-<seed>/`` (:mod:`hypertasr.report.summary`): the run's
  ``train/metrics.json`` and dvclive curves ``train/live/plots/metrics/train/<name>.tsv``
  (columns ``step``, ``<name>``);
  ``eval/metrics.json``, ``eval/episodes.csv``, ``offline/metrics.json`` (the offline keypose
  metric; optional, but then for every run), and for the one run that
  ``summary@`` gave them (``<report.rollout_variant>-<report.saliency_seed>``) ``eval/rollouts/<task>_{success,failure}/frames.npy``;
- ``runs/timing/train/<variant>-<seed>.json`` (wall clock: ``s_per_1k_steps``; summary@ copies it);
- ``runs/oracle/metrics.json``;
- ``runs/saliency/<variant>/<task>.npz`` (see :mod:`hypertasr.eval.saliency`);
- ``runs/timing/stages/<stage>.json`` (every stage's wall and CPU seconds; optional).

A missing or malformed file raises :class:`ResultsError` naming the file and the key.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hypertasr.report.summary import CURVES


class ResultsError(ValueError):
    """An upstream output is missing or does not fit its schema; the message names the file."""


@dataclass(frozen=True)
class TaskResult:
    success_mean: float
    success_std: float
    success_per_seed: tuple[float, ...]
    """Success rate in [0, 1] per eval seed (the order of ``EvalResult.eval_seeds``)."""
    length_mean: float
    length_success_mean: float | None
    episodes: int
    failures: dict[str, int]
    length_per_seed: tuple[float, ...] = ()
    """Mean keyposes used per eval seed (from episodes.csv; empty when it is absent)."""


@dataclass(frozen=True)
class EvalResult:
    variant: str
    train_seed: int | None
    profile: str
    eval_seeds: tuple[int, ...]
    episodes_per_task: int
    tasks: dict[str, TaskResult]


@dataclass(frozen=True)
class TrainResult:
    variant: str
    seed: int
    paradigm: str
    parameters: int
    trainable_parameters: int
    steps: int
    final_losses: dict[str, float]
    curves: dict[str, tuple[tuple[int, float], ...]]
    """Training curves by name: ((step, value), ...)."""


OFFLINE_KEYS = ("hit_rate", "open_loop_success", "gripper_accuracy", "noop_rate", "pos_err_cm_median",
                "rot_err_deg_median")


@dataclass(frozen=True)
class OfflineResult:
    variant: str
    train_seed: int
    tasks: dict[str, dict[str, float]]
    """task -> OFFLINE_KEYS (rates in [0, 1], errors in cm and degrees)."""


@dataclass(frozen=True)
class Results:
    profile: str
    tasks: tuple[str, ...]
    variants: tuple[str, ...]
    seeds: dict[str, tuple[int, ...]]
    """variant -> its training seeds (the runs of train_runs.runs), ascending."""
    train: dict[tuple[str, int], TrainResult]
    evals: dict[tuple[str, int], EvalResult]
    oracle: EvalResult | None
    timing: dict[tuple[str, int], float | None] = field(default_factory=dict)
    """Seconds per 1k training steps (wall clock; machine-dependent)."""
    rollouts: dict[tuple[str, str, str], Path] = field(default_factory=dict)
    """(variant, task, 'success' | 'failure') -> npz of keypose frames (train seed: the first)."""
    saliency: dict[tuple[str, str], Path] = field(default_factory=dict)
    """(variant, task) -> npz of attention maps."""
    offline: dict[tuple[str, int], OfflineResult] = field(default_factory=dict)
    """(variant, train seed) -> the offline keypose metric; empty when no run has one."""
    stage_times: dict[str, tuple[float, float]] = field(default_factory=dict)
    """Stage name -> (wall, CPU) seconds from runs/timing/stages/ (machine-dependent; empty when
    none was recorded)."""

    # ------------------------------------------------------------- aggregation
    def runs(self, variant: str) -> list[tuple[str, int]]:
        """The (variant, seed) keys of ``variant``'s runs."""
        return [(variant, s) for s in self.seeds.get(variant, ())]

    def task_samples(self, variant: str, task: str) -> np.ndarray:
        """Per-(train seed, eval seed) success of ``task``, pooled over train seeds. (n,)"""
        return np.array([s for k in self.runs(variant) for s in self.evals[k].tasks[task].success_per_seed],
                        dtype=np.float64)

    def run_success(self, variant: str) -> np.ndarray:
        """The claims' unit of replication: each training run's success, averaged over its eval seeds
        and the tasks (every task weighs the same). (n runs,)"""
        return np.array([np.mean([self.evals[k].tasks[t].success_mean for t in self.tasks])
                         for k in self.runs(variant)], dtype=np.float64)

    def run_lengths(self, variant: str) -> np.ndarray:
        """Each training run's mean episode length (keyposes), averaged the same way. (n runs,)"""
        return np.array([np.mean([np.mean(_lengths(self.evals[k].tasks[t])) for t in self.tasks])
                         for k in self.runs(variant)], dtype=np.float64)

    def run_eval_variance(self, variant: str) -> np.ndarray:
        """Per run: the binomial variance of its success (as ``run_success`` averages it) that the
        eval episodes alone add, sum_t p_t (1 - p_t) / (episodes_t T^2), with p_t the run's success
        on task t; the part of the between-run variance that more episodes would remove. (n runs,)"""
        out = []
        for k in self.runs(variant):
            ts = self.evals[k].tasks
            out.append(sum(ts[t].success_mean * (1 - ts[t].success_mean) / ts[t].episodes for t in self.tasks)
                       / len(self.tasks) ** 2)
        return np.array(out, dtype=np.float64)

    def task_lengths(self, variant: str, task: str) -> np.ndarray:
        return np.array([x for k in self.runs(variant) for x in _lengths(self.evals[k].tasks[task])],
                        dtype=np.float64)

    def offline_task(self, variant: str, task: str, key: str = "hit_rate") -> float:
        """``key`` of the offline metric on ``task``, averaged over the train seeds."""
        return float(np.mean([self.offline[k].tasks[task][key] for k in self.runs(variant)]))

    def has_offline(self, variant: str) -> bool:
        return variant in self.seeds and all(k in self.offline for k in self.runs(variant))

    def has_eval(self, variant: str) -> bool:
        return variant in self.seeds and all(k in self.evals for k in self.runs(variant))


def _lengths(t: TaskResult) -> tuple[float, ...]:
    return t.length_per_seed or tuple(t.length_mean for _ in t.success_per_seed)


def _read_json(path: Path) -> dict:
    if not path.is_file():
        raise ResultsError(f"{path}: missing")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ResultsError(f"{path}: not JSON ({exc})") from None
    if not isinstance(data, dict):
        raise ResultsError(f"{path}: must hold a JSON object")
    return data


def _get(data: dict, key: str, path: Path, kind: type | tuple[type, ...]):
    if key not in data:
        raise ResultsError(f"{path}: key '{key}' missing")
    v = data[key]
    if not isinstance(v, kind) or isinstance(v, bool) and kind is not bool:
        raise ResultsError(f"{path}: key '{key}' must be {kind}, got {v!r}")
    return v


def load_eval(path: Path, tasks: Sequence[str], episodes_csv: Path | None = None,
              stuck: tuple[str, int] | None = None) -> EvalResult:
    """A run's eval metrics; per-eval-seed episode lengths from ``episodes_csv`` if given (see
    :func:`load_results` for ``stuck``)."""
    data = _read_json(path)
    raw_tasks = _get(data, "tasks", path, dict)
    lengths = (_episode_lengths(episodes_csv, stuck) if episodes_csv is not None and episodes_csv.is_file()
               else {})
    eval_seeds = tuple(int(s) for s in data.get("eval_seeds", []))
    out = {}
    for t in tasks:
        if t not in raw_tasks:
            raise ResultsError(f"{path}: key 'tasks.{t}' missing")
        r = raw_tasks[t]
        per_seed = tuple(float(x) for x in _get(r, "success_per_seed", path, list))
        if not per_seed or any(not 0 <= x <= 1 for x in per_seed):
            raise ResultsError(f"{path}: 'tasks.{t}.success_per_seed' must be rates in [0, 1], got {per_seed}")
        if eval_seeds and len(per_seed) != len(eval_seeds):
            raise ResultsError(f"{path}: 'tasks.{t}.success_per_seed' has {len(per_seed)} values for "
                               f"{len(eval_seeds)} eval seeds")
        ls = r.get("length_success_mean")
        out[t] = TaskResult(
            success_mean=float(_get(r, "success_mean", path, (int, float))),
            success_std=float(_get(r, "success_std", path, (int, float))),
            success_per_seed=per_seed,
            length_mean=float(_get(r, "length_mean", path, (int, float))),
            length_success_mean=None if ls is None else float(ls),
            episodes=int(_get(r, "episodes", path, int)),
            failures={str(k): int(v) for k, v in sorted(r.get("failures", {}).items())},
            length_per_seed=tuple(lengths[t][s] for s in eval_seeds) if t in lengths and eval_seeds else (),
        )
    seed = data.get("train_seed")
    return EvalResult(variant=str(_get(data, "variant", path, str)), train_seed=None if seed is None else int(seed),
                      profile=str(data.get("profile", "")), eval_seeds=eval_seeds,
                      episodes_per_task=int(data.get("episodes_per_task", 0)), tasks=out)


def _episode_lengths(path: Path, stuck: tuple[str, int] | None = None) -> dict[str, dict[int, float]]:
    """{task: {eval seed: mean episode length}} from an episodes.csv: the keyposes used, or, for an
    episode that ended for the reason ``stuck[0]``, ``stuck[1]`` keyposes."""
    acc: dict[str, dict[int, list[int]]] = {}
    with path.open(newline="") as f:
        for row in csv.DictReader(f):
            try:
                used = int(row["keyposes_used"])
                if stuck is not None and row["failure_reason"] == stuck[0]:
                    used = max(used, int(stuck[1]))
                acc.setdefault(row["task"], {}).setdefault(int(row["eval_seed"]), []).append(used)
            except (KeyError, ValueError) as exc:
                raise ResultsError(f"{path}: bad row {row} ({exc})") from None
    return {t: {s: float(np.mean(v)) for s, v in by.items()} for t, by in acc.items()}


def load_offline(path: Path, tasks: Sequence[str]) -> OfflineResult:
    data = _read_json(path)
    raw = _get(data, "tasks", path, dict)
    out = {}
    for t in tasks:
        if t not in raw:
            raise ResultsError(f"{path}: key 'tasks.{t}' missing")
        out[t] = {k: float(_get(raw[t], k, path, (int, float))) for k in OFFLINE_KEYS}
    return OfflineResult(variant=str(_get(data, "variant", path, str)),
                         train_seed=int(_get(data, "train_seed", path, int)), tasks=out)


def load_curves(live_dir: Path) -> dict[str, tuple[tuple[int, float], ...]]:
    out = {}
    for tsv in sorted(live_dir.glob("*.tsv")):
        with tsv.open(newline="") as f:
            rows = list(csv.DictReader(f, delimiter="\t"))
        out[tsv.stem] = tuple((int(r["step"]), float(r[tsv.stem])) for r in rows)
    return out


def load_train(run_dir: Path) -> TrainResult:
    path = run_dir / "metrics.json"
    data = _read_json(path)
    return TrainResult(
        variant=str(_get(data, "variant", path, str)), seed=int(_get(data, "seed", path, int)),
        paradigm=str(_get(data, "paradigm", path, str)), parameters=int(_get(data, "parameters", path, int)),
        trainable_parameters=int(_get(data, "trainable_parameters", path, int)),
        steps=int(_get(data, "steps", path, int)),
        final_losses={k: float(v) for k, v in sorted(_get(data, "final_losses", path, dict).items())},
        curves=load_curves(run_dir / CURVES))


def load_stage_times(folder: Path) -> dict[str, tuple[float, float]]:
    """``<stage>.json`` files of :func:`hypertasr.stage.timed` -> {stage: (wall_s, cpu_s)}."""
    out = {}
    for path in sorted(Path(folder).glob("*.json")):
        data = _read_json(path)
        out[str(_get(data, "stage", path, str))] = (float(_get(data, "wall_s", path, (int, float))),
                                                   float(_get(data, "cpu_s", path, (int, float))))
    return out


def load_results(root: str | Path, profile: str, tasks: Sequence[str], runs: Sequence[tuple[str, int]],
                 saliency_variants: Sequence[str] = (), saliency_tasks: Sequence[str] = (),
                 stuck: tuple[str, int] | None = None) -> Results:
    """Everything under ``root/runs`` for these (variant, train seed) runs and tasks; missing runs
    are errors.

    ``stuck``: (failure reason, keypose limit).  An episode the executor ended early for that reason
    counts as the full limit in the episode lengths (Table 11, the length claims), as if it had run
    on: the early end saves evaluation time, and must not make a policy that stops making progress
    look fast."""
    root_runs = Path(root) / "runs"
    seeds: dict[str, tuple[int, ...]] = {}
    for v, s in runs:
        seeds[v] = tuple(sorted({*seeds.get(v, ()), s}))
    train, evals, timing, rollouts = {}, {}, {}, {}
    for v, s in runs:
        name = f"{v}-{s}"
        summary = root_runs / "summary" / name
        if not summary.is_dir():
            raise ResultsError(f"{summary}: missing (run `dvc repro summary@{name}`)")
        train[v, s] = load_train(summary / "train")
        t_path = root_runs / "timing" / "train" / f"{name}.json"
        t = _read_json(t_path)
        # None: the run resumed from its final checkpoint, so it timed no steps.
        secs = _get(t, "s_per_1k_steps", t_path, (int, float, type(None)))
        timing[v, s] = None if secs is None else float(secs)
        ev = summary / "eval"
        evals[v, s] = load_eval(ev / "metrics.json", tasks, ev / "episodes.csv", stuck)
    for v, s in runs:  # only <report.rollout_variant>-<report.saliency_seed>'s summary carries them
        for task in tasks:
            for kind in ("success", "failure"):
                p = root_runs / "summary" / f"{v}-{s}" / "eval" / "rollouts" / f"{task}_{kind}"
                if (p / "frames.npy").is_file():
                    rollouts.setdefault((v, task, kind), p)
    offline_files = {(v, s): root_runs / "summary" / f"{v}-{s}" / "offline" / "metrics.json" for v, s in runs}
    present = [k for k, p in offline_files.items() if p.is_file()]
    if present and len(present) < len(offline_files):
        missing = next(p for p in offline_files.values() if not p.is_file())
        raise ResultsError(f"{missing}: missing (other runs have an offline metric; every run needs one)")
    offline = {k: load_offline(offline_files[k], tasks) for k in present}
    # The oracle runs on demo seeds, not eval seeds: no per-eval-seed lengths.
    oracle = load_eval(root_runs / "oracle" / "metrics.json", tasks)
    saliency = {}
    for v in saliency_variants:
        for task in saliency_tasks:
            p = root_runs / "saliency" / v / f"{task}.npz"
            if not p.is_file():
                raise ResultsError(f"{p}: missing")
            saliency[v, task] = p
    return Results(profile=profile, tasks=tuple(tasks), variants=tuple(seeds), seeds=seeds, train=train,
                   evals=evals, oracle=oracle, timing=timing, rollouts=rollouts, saliency=saliency,
                   offline=offline, stage_times=load_stage_times(root_runs / "timing" / "stages"))
