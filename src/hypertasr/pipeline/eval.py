"""Bodies of the ``eval@<variant>-<seed>`` and ``oracle`` stages.

Both run episodes through the same executor (``eval.executor.run_episode``) on
``eval.workers`` worker processes (``eval.runner``) and write, into their
output folder, only what is a function of params and data: ``episodes.csv``
(one row per episode, canonical order: task as in ``tasks``, then eval seed,
then episode), ``metrics.json`` (``eval.metrics``), ``config.json`` (the
resolved settings) and, for the eval stage, ``rollouts/<task>_{success,failure}/``
(frames.npy (K, H, W, 3) uint8 observed before each keypose, keyposes.npy
(K, 9) position, wxyz, open, ignore_collision, meta.json) of the first
successful and the first failed episode of each task in that order.  Wall
and phase times go to a separate CSV under ``runs/timing/``.

Every input is checked before the first episode (:func:`check_eval_inputs`):
a missing checkpoint, an unknown task or an instruction missing from the
language table is an :class:`EvalInputError` naming it.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import logging
import shutil
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hypertasr.config import Params, ParamsError, from_dict, to_dict
from hypertasr.eval.metrics import summarise
from hypertasr.eval.runner import EpisodeSpec, Job, JobResult, iter_results, run_jobs
from hypertasr.eval.seeds import episode_seed
from hypertasr.io import write_json

log = logging.getLogger(__name__)

EPISODE_COLUMNS = ("variant", "train_seed", "eval_seed", "task", "episode", "seed", "variation", "instruction",
                   "success", "keyposes_used", "failure_reason", "detail")
TIMING_COLUMNS = ("variant", "train_seed", "eval_seed", "task", "episode", "seed", "keyposes_used", "wall_time",
                  "cpu_time", "render", "policy", "planning", "simulation", "planners")
ORACLE_CHUNK = 5
"""Demos per oracle job (jobs are the unit the workers share)."""


class EvalInputError(ValueError):
    """An evaluation input that is missing or does not fit; the message names it."""


# ------------------------------------------------------------------ factories (picklable)
@dataclass
class TrainedPolicyFactory:
    """Environments of the suite and the adapter around one trained run, built in each worker."""

    params: Params
    variant: str
    run_dir: str
    encoders_root: str
    language_dir: str
    _cache: dict = field(default_factory=dict, repr=False)

    def make_env(self, task: str):
        from hypertasr.eval.maniskill_env import ManiSkillEvalEnv

        return ManiSkillEvalEnv(task, image_size=self.params.keyposes.image_size)

    def make_policy(self, task: str, episode: EpisodeSpec):
        from hypertasr.encoders.language import EmbeddingTable
        from hypertasr.eval.policy_adapter import PolicyAdapter, load_trained_policy

        if "model" not in self._cache:
            self._cache["model"], self._cache["progress"] = load_trained_policy(
                self.params, self.variant, self.run_dir, self.encoders_root)
            self._cache["table"] = EmbeddingTable(self.language_dir)
        if task not in self._cache:
            self._cache[task] = PolicyAdapter(self._cache["model"], self._cache["table"], self._cache["progress"],
                                              self.params.scene_bounds, self.params.tasks.index(task))
        return self._cache[task]

    def __getstate__(self):
        return {**self.__dict__, "_cache": {}}  # workers load the model themselves


@dataclass
class OracleFactory:
    """Environments of the suite and each demo's ground-truth keyposes."""

    image_size: int
    keyposes: dict  # task -> {demo episode: [Keypose, ...]}

    def make_env(self, task: str):
        from hypertasr.eval.maniskill_env import ManiSkillEvalEnv

        return ManiSkillEvalEnv(task, image_size=self.image_size)

    def make_policy(self, task: str, episode: EpisodeSpec):
        from hypertasr.eval.oracle import OraclePolicy

        return OraclePolicy(self.keyposes[task][episode.episode])


# ------------------------------------------------------------------ checks
def with_eval_overrides(params: Params, **overrides) -> Params:
    """``params`` with some ``eval`` keys replaced (validated like the params file)."""
    if not overrides:
        return params
    data = {**to_dict(params.eval), **{k: v for k, v in overrides.items() if v is not None}}
    ev = from_dict(type(params.eval), {k: list(v) if isinstance(v, tuple) else v for k, v in data.items()}, "eval")
    new = dataclasses.replace(params, eval=ev)
    new.validate("")
    return new


def check_tasks(params: Params, tasks: Sequence[str] | None) -> list[str]:
    tasks = list(params.tasks if tasks is None else tasks)
    for t in tasks:
        if t not in params.tasks:
            raise EvalInputError(f"unknown task '{t}': not in params tasks ({', '.join(params.tasks)})")
    if not tasks:
        raise EvalInputError("no tasks to evaluate")
    return tasks


def check_eval_inputs(params: Params, run_dir: str | Path, language_dir: str | Path, encoders_root: str | Path,
                      tasks: Sequence[str] | None = None) -> list[str]:
    """Everything an eval run reads, checked before the first episode; returns the tasks."""
    from hypertasr.encoders.language import EmbeddingTable
    from hypertasr.pipeline.encoders import suite_instructions

    tasks = check_tasks(params, tasks)
    run_dir = Path(run_dir)
    for name in ("model.safetensors", "fingerprint.txt"):
        if not (run_dir / name).is_file():
            raise EvalInputError(f"checkpoint {run_dir / name} is missing (run the train stage of {run_dir.name})")
    for name in ("backbone", "progress_encoder"):
        if not (Path(encoders_root) / name / "model").is_dir():
            raise EvalInputError(f"frozen encoder {Path(encoders_root) / name / 'model'} is missing")
    if not (Path(language_dir) / "index.json").is_file():
        raise EvalInputError(f"language table {Path(language_dir) / 'index.json'} is missing")
    table = EmbeddingTable(language_dir)
    missing = [s for s in suite_instructions(tasks) if s not in table.rows]
    if missing:
        raise EvalInputError(f"instruction {missing[0]!r} (and {len(missing) - 1} more) is not in the language "
                             f"table {language_dir}; rerun the language stage")
    return tasks


# ------------------------------------------------------------------ eval
def eval_jobs(params: Params, tasks: Sequence[str]) -> list[Job]:
    ev = params.eval
    return [Job(task=t, block=s, episodes=tuple(EpisodeSpec(e, episode_seed(s, t, e), ev.max_keyposes)
                                                for e in range(ev.episodes_per_task)))
            for t in tasks for s in ev.seeds]


def run_eval(params: Params, variant: str, seed: int, run_dir: str | Path, out_dir: str | Path,
             timing_path: str | Path, *, language_dir: str | Path = "data/language",
             encoders_root: str | Path = "data/encoders", tasks: Sequence[str] | None = None,
             **eval_overrides) -> dict:
    """Evaluate the trained run ``run_dir`` of ``variant`` (train seed ``seed``); returns metrics.

    ``tasks`` (a subset of params ``tasks``) and ``eval_overrides`` (``seeds``,
    ``episodes_per_task``, ``max_keyposes``, ``workers``) are for experiments from Python.
    """
    try:
        params = with_eval_overrides(params, **eval_overrides)
    except ParamsError as exc:
        raise EvalInputError(str(exc)) from None
    tasks = check_eval_inputs(params, run_dir, language_dir, encoders_root, tasks)
    ev = params.eval
    factory = TrainedPolicyFactory(params, variant, str(run_dir), str(encoders_root), str(language_dir))
    jobs = eval_jobs(params, tasks)
    log.info("eval %s-%d: %d tasks x %d seeds x %d episodes on %d workers", variant, seed, len(tasks),
             len(ev.seeds), ev.episodes_per_task, ev.workers)
    results = run_jobs(jobs, factory, ev.workers, chunksize=len(ev.seeds))

    out_dir = Path(out_dir)
    if out_dir.exists():
        shutil.rmtree(out_dir)
    out_dir.mkdir(parents=True)
    rows = _rows(results, variant, seed)
    _write_csv(out_dir / "episodes.csv", EPISODE_COLUMNS, rows)
    _write_timing(timing_path, results, variant, seed)
    metrics = {"variant": variant, "train_seed": int(seed), "profile": params.profile,
               "eval_seeds": list(ev.seeds), "episodes_per_task": ev.episodes_per_task,
               **summarise(rows, tasks, list(ev.seeds))}
    write_json(out_dir / "metrics.json", metrics)
    write_json(out_dir / "config.json", {"variant": variant, "train_seed": int(seed), "profile": params.profile,
                                         "tasks": tasks, "eval": _result_settings(ev), "run_dir": str(run_dir),
                                         "checkpoint_fingerprint": (Path(run_dir) / "fingerprint.txt").read_text().strip(),
                                         "image_size": params.keyposes.image_size})
    _write_rollouts(out_dir / "rollouts", results, tasks)
    return metrics


# ------------------------------------------------------------------ oracle
def oracle_jobs(demos: dict[str, list[dict]], max_keyposes: int) -> list[Job]:
    """Chunks of ``ORACLE_CHUNK`` demos per task.  The oracle's keypose budget is
    ``max(max_keyposes, keyposes in the demo)``: a demo's own keypose count is what it took
    the demonstrator, and a replay cut short of it says nothing about the executor."""
    jobs = []
    for task, ds in demos.items():
        specs = [EpisodeSpec(d["episode"], d["seed"], max(max_keyposes, len(d["keyposes"]))) for d in ds]
        for b in range(0, len(specs), ORACLE_CHUNK):
            jobs.append(Job(task=task, block=b // ORACLE_CHUNK, episodes=tuple(specs[b:b + ORACLE_CHUNK])))
    return jobs


def run_oracle_stage(params: Params, out_dir: str | Path, timing_path: str | Path, *,
                     keyposes_root: str | Path = "data/keyposes", demos_root: str | Path = "data/demos",
                     tasks: Sequence[str] | None = None, episodes: int | None = None, **eval_overrides) -> dict:
    """Replay every demo's ground-truth keyposes through the executor on the demo's seed."""
    from hypertasr.eval.oracle import load_demo_keyposes

    try:
        params = with_eval_overrides(params, **eval_overrides)
    except ParamsError as exc:
        raise EvalInputError(str(exc)) from None
    tasks = check_tasks(params, tasks)
    demos = {}
    for t in tasks:
        for root in (keyposes_root, demos_root):
            if not (Path(root) / t).is_dir():
                raise EvalInputError(f"task '{t}': {Path(root) / t} is missing (run the demos and keyposes stages)")
        demos[t] = load_demo_keyposes(Path(keyposes_root) / t, Path(demos_root) / t)[:episodes]
    ev = params.eval
    factory = OracleFactory(params.keyposes.image_size,
                            {t: {d["episode"]: d["keyposes"] for d in ds} for t, ds in demos.items()})
    jobs = oracle_jobs(demos, ev.max_keyposes)
    results = run_jobs(jobs, factory, ev.workers, chunksize=max(1, len(jobs) // len(tasks)))
    for jr in results:
        by_ep = {d["episode"]: d for d in demos[jr.job.task]}
        for ep, res in zip(jr.job.episodes, jr.results, strict=True):
            if res.failure_reason != "simulator error" and res.variation != by_ep[ep.episode]["variation"]:
                raise ValueError(f"{jr.job.task} seed {ep.seed} reset to variation {res.variation}, but its demo "
                                 f"has variation {by_ep[ep.episode]['variation']}: the env does not reproduce "
                                 f"the demo's scene")

    out_dir = Path(out_dir)
    if out_dir.exists():
        shutil.rmtree(out_dir)
    out_dir.mkdir(parents=True)
    rows = _rows(results, "oracle", None)
    for r in rows:
        r["block"] = 0  # one "seed": all demos
    _write_csv(out_dir / "episodes.csv", EPISODE_COLUMNS, rows)
    _write_timing(timing_path, results, "oracle", None)
    summary = summarise(rows, tasks, [0])
    for t in tasks:
        summary["tasks"][t]["success_std"] = 0.0
        summary["tasks"][t]["demos_over_max_keyposes"] = sum(len(d["keyposes"]) > ev.max_keyposes for d in demos[t])
    metrics = {"variant": "oracle", "profile": params.profile, "max_keyposes": ev.max_keyposes, **summary}
    write_json(out_dir / "metrics.json", metrics)
    write_json(out_dir / "config.json", {"profile": params.profile, "tasks": tasks, "eval": _result_settings(ev),
                                         "image_size": params.keyposes.image_size,
                                         "keypose_budget": "max(eval.max_keyposes, keyposes in the demo)"})
    return metrics


# ------------------------------------------------------------------ writers
def _result_settings(ev) -> dict:
    """The eval settings results depend on: not ``workers``, so that the output folder's bytes
    (and DVC hash) are the same for any number of workers."""
    return {k: v for k, v in to_dict(ev).items() if k != "workers"}


def _rows(results: Sequence[JobResult], variant: str, train_seed: int | None) -> list[dict]:
    rows = []
    for job, ep, res in iter_results(results):
        rows.append({
            "variant": variant, "train_seed": "" if train_seed is None else int(train_seed),
            "eval_seed": "" if train_seed is None else job.block, "task": job.task, "episode": ep.episode,
            "seed": res.seed, "variation": res.variation, "instruction": res.instruction,
            "success": int(res.success), "keyposes_used": res.keyposes_used,
            "failure_reason": res.failure_reason, "detail": res.detail, "block": job.block,
        })
    return rows


def _csv_text(columns: Sequence[str], rows: Sequence[dict]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def _write_csv(path: Path, columns: Sequence[str], rows: Sequence[dict]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(_csv_text(columns, rows))


def _write_timing(path: str | Path, results: Sequence[JobResult], variant: str, train_seed: int | None) -> None:
    rows = []
    cpu = [c for jr in results for c in jr.cpu_times]
    for (job, ep, res), c in zip(iter_results(results), cpu, strict=True):
        rows.append({"variant": variant, "train_seed": "" if train_seed is None else train_seed,
                     "eval_seed": "" if train_seed is None else job.block, "task": job.task,
                     "episode": ep.episode, "seed": res.seed, "keyposes_used": res.keyposes_used,
                     "wall_time": f"{res.wall_time:.4f}", "cpu_time": f"{c:.4f}", **{k: f"{v:.4f}" for k, v in res.times.items()},
                     "planners": ";".join(res.planners)})
    _write_csv(Path(path), TIMING_COLUMNS, rows)


def _write_rollouts(root: Path, results: Sequence[JobResult], tasks: Sequence[str]) -> None:
    """The first successful and first failed episode of each task, in canonical order."""
    for task in tasks:
        for kind in ("success", "failure"):
            for jr in results:
                if jr.job.task != task:
                    continue
                hit = jr.first_success if kind == "success" else jr.first_failure
                if hit is None:
                    continue
                i, roll = hit
                ep, res = jr.job.episodes[i], jr.results[i]
                folder = root / f"{task}_{kind}"
                folder.mkdir(parents=True)
                np.save(folder / "frames.npy", roll.frames)
                np.save(folder / "keyposes.npy", roll.keyposes)
                write_json(folder / "meta.json", {
                    "task": task, "eval_seed": jr.job.block, "episode": ep.episode, "seed": res.seed,
                    "variation": res.variation, "instruction": res.instruction, "success": res.success,
                    "failure_reason": res.failure_reason, "keyposes_used": res.keyposes_used,
                    "planners": res.planners,
                    "keypose_columns": ["x", "y", "z", "qw", "qx", "qy", "qz", "open", "ignore_collision"]})
                break
