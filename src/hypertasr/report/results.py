"""Load every upstream output the report reads into validated, typed records.

Inputs (paths relative to the repository root):

- ``runs/train/<variant>-<seed>/metrics.json`` and its dvclive curves
  ``live/plots/metrics/train/<name>.tsv`` (columns ``step``, ``<name>``);
- ``runs/timing/<variant>-<seed>.json`` (wall clock: ``s_per_1k_steps``);
- ``runs/eval/<variant>-<seed>/metrics.json``, ``episodes.csv`` and
  ``rollouts/<task>_{success,failure}/frames.npy``;
- ``runs/oracle/metrics.json``;
- ``runs/offline/<variant>-<seed>/metrics.json`` (the offline keypose metric; optional, but
  then for every run);
- ``runs/saliency/<variant>/<task>.npz`` (see :mod:`hypertasr.eval.saliency`).

A missing or malformed file raises :class:`ResultsError` naming the file and the key.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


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
    train_seeds: tuple[int, ...]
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

    # ------------------------------------------------------------- aggregation
    def task_samples(self, variant: str, task: str) -> np.ndarray:
        """Per-(train seed, eval seed) success of ``task``, pooled over train seeds. (n,)"""
        return np.array([s for seed in self.train_seeds for s in self.evals[variant, seed].tasks[task]
                         .success_per_seed], dtype=np.float64)

    def avg_samples(self, variant: str) -> np.ndarray:
        """The unit of replication of the claim tests: one eval seed's success averaged over the
        tasks, one value per (train seed, eval seed). (n,)"""
        return np.mean([self.task_samples(variant, t) for t in self.tasks], axis=0)

    def task_lengths(self, variant: str, task: str) -> np.ndarray:
        return np.array([x for seed in self.train_seeds
                         for x in _lengths(self.evals[variant, seed].tasks[task])], dtype=np.float64)

    def avg_lengths(self, variant: str) -> np.ndarray:
        return np.mean([self.task_lengths(variant, t) for t in self.tasks], axis=0)

    def offline_task(self, variant: str, task: str, key: str = "hit_rate") -> float:
        """``key`` of the offline metric on ``task``, averaged over the train seeds."""
        return float(np.mean([self.offline[variant, s].tasks[task][key] for s in self.train_seeds]))

    def has_eval(self, variant: str) -> bool:
        return all((variant, s) in self.evals for s in self.train_seeds)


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


def load_eval(path: Path, tasks: Sequence[str], episodes_csv: Path | None = None) -> EvalResult:
    data = _read_json(path)
    raw_tasks = _get(data, "tasks", path, dict)
    lengths = _episode_lengths(episodes_csv) if episodes_csv is not None and episodes_csv.is_file() else {}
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


def _episode_lengths(path: Path) -> dict[str, dict[int, float]]:
    """{task: {eval seed: mean keyposes used}} from an episodes.csv."""
    acc: dict[str, dict[int, list[int]]] = {}
    with path.open(newline="") as f:
        for row in csv.DictReader(f):
            try:
                acc.setdefault(row["task"], {}).setdefault(int(row["eval_seed"]), []).append(
                    int(row["keyposes_used"]))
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
        curves=load_curves(run_dir / "live" / "plots" / "metrics" / "train"))


def load_results(root: str | Path, profile: str, tasks: Sequence[str], variants: Sequence[str],
                 train_seeds: Sequence[int], saliency_variants: Sequence[str] = (),
                 saliency_tasks: Sequence[str] = ()) -> Results:
    """Everything under ``root/runs`` for these variants, seeds and tasks; missing runs are errors."""
    runs = Path(root) / "runs"
    train, evals, timing, rollouts = {}, {}, {}, {}
    for v in variants:
        for s in train_seeds:
            name = f"{v}-{s}"
            train[v, s] = load_train(runs / "train" / name)
            t = _read_json(runs / "timing" / f"{name}.json")
            # None: the run resumed from its final checkpoint, so it timed no steps.
            secs = _get(t, "s_per_1k_steps", runs / "timing" / f"{name}.json", (int, float, type(None)))
            timing[v, s] = None if secs is None else float(secs)
            ev = runs / "eval" / name
            evals[v, s] = load_eval(ev / "metrics.json", tasks, ev / "episodes.csv")
        for task in tasks:
            for kind in ("success", "failure"):
                p = runs / "eval" / f"{v}-{train_seeds[0]}" / "rollouts" / f"{task}_{kind}"
                if (p / "frames.npy").is_file():
                    rollouts[v, task, kind] = p
    offline_files = {(v, s): runs / "offline" / f"{v}-{s}" / "metrics.json" for v in variants for s in train_seeds}
    present = [k for k, p in offline_files.items() if p.is_file()]
    if present and len(present) < len(offline_files):
        missing = next(p for p in offline_files.values() if not p.is_file())
        raise ResultsError(f"{missing}: missing (other runs have an offline metric; every run needs one)")
    offline = {k: load_offline(offline_files[k], tasks) for k in present}
    # The oracle runs on demo seeds, not eval seeds: no per-eval-seed lengths.
    oracle = load_eval(runs / "oracle" / "metrics.json", tasks)
    saliency = {}
    for v in saliency_variants:
        for task in saliency_tasks:
            p = runs / "saliency" / v / f"{task}.npz"
            if not p.is_file():
                raise ResultsError(f"{p}: missing")
            saliency[v, task] = p
    return Results(profile=profile, tasks=tuple(tasks), variants=tuple(variants), train_seeds=tuple(train_seeds),
                   train=train, evals=evals, oracle=oracle, timing=timing, rollouts=rollouts, saliency=saliency,
                   offline=offline)
