"""The oracle: replay each demo's ground-truth keyposes through the executor, on the demo's seed.

It measures the executor, not a policy: every failure of the oracle is a
failure of motion execution (a plan the executor cannot find, a grasp it
executes differently from the demo), so the evaluation of trained policies
is only as trustworthy as the oracle's success rate.

There is one driver, :func:`replay_demos`: the oracle stage, the benchmarks and
the tests all run demos through it, on the same worker pool as evaluation.
A demo's keypose budget is ``max(eval.max_keyposes, keyposes in the demo)``:
its own keypose count is what it took the demonstrator, and a replay cut short
of it would measure the limit, not the executor.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hypertasr.eval.interface import SIM_ERROR, EvalEnv, Keypose, Observation
from hypertasr.eval.maniskill_env import ManiSkillEvalEnv, MotionParams
from hypertasr.eval.pool import run_jobs
from hypertasr.eval.runner import EpisodeSpec, Factory, Job, JobResult
from hypertasr.io.jsonfile import read_json

log = logging.getLogger(__name__)

ORACLE_CHUNK = 5
"""Demos per oracle job (jobs are the unit the workers share)."""

Demos = Mapping[str, Sequence[dict]]
"""task -> demos as returned by :func:`load_demo_keyposes`."""


class OraclePolicy:
    """Returns one demo's keyposes in order; once they run out, it holds the last one."""

    def __init__(self, keyposes: list[Keypose]):
        if not keyposes:
            raise ValueError("an oracle needs at least one keypose")
        self.keyposes = list(keyposes)
        self._next = 0

    def reset(self, seed: int) -> None:
        self._next = 0

    def act(self, observation: Observation, instruction: str) -> Keypose:
        kp = self.keyposes[min(self._next, len(self.keyposes) - 1)]
        self._next += 1
        return kp


def load_demo_keyposes(keyposes_dir: str | Path, demos_dir: str | Path) -> list[dict]:
    """Per demo, in order: ``{"episode", "seed", "variation", "keyposes": [Keypose, ...]}``.

    Keyposes come from the keypose stage's ``target_pose`` / ``target_open`` /
    ``target_ignore_collision`` (ordered by ``keypose_index``); seeds and variations from the
    demos' ``episodes.json``, checked against the keypose stage's ``meta.json``.
    """
    keyposes_dir, demos_dir = Path(keyposes_dir), Path(demos_dir)
    meta = read_json(keyposes_dir / "meta.json")
    demos = read_json(demos_dir / "episodes.json")["episodes"]
    arr = {k: np.load(keyposes_dir / f"{k}.npy", mmap_mode="r")
           for k in ("episode", "keypose_index", "target_pose", "target_open", "target_ignore_collision")}
    out = []
    for m in meta["episodes"]:
        ep = int(m["episode"])
        demo = demos[ep]
        if int(demo["seed"]) != int(m["seed"]) or int(demo["variation"]) != int(m["variation"]):
            raise ValueError(f"{keyposes_dir}: episode {ep} has seed/variation {m['seed']}/{m['variation']} "
                             f"but {demos_dir} says {demo['seed']}/{demo['variation']}")
        rows = np.where(np.asarray(arr["episode"]) == ep)[0]
        rows = rows[np.argsort(np.asarray(arr["keypose_index"])[rows], kind="stable")]
        kps = [
            Keypose(position=arr["target_pose"][i][:3], quat_wxyz=arr["target_pose"][i][3:],
                    open=bool(arr["target_open"][i] > 0.5), ignore_collision=bool(arr["target_ignore_collision"][i] > 0.5))
            for i in rows
        ]
        out.append(dict(episode=ep, seed=int(demo["seed"]), variation=int(demo["variation"]), keyposes=kps))
    return out


def oracle_budget(demo: Mapping, max_keyposes: int) -> int:
    """Keyposes the oracle may use on ``demo``: ``max(max_keyposes, keyposes in the demo)``."""
    return max(max_keyposes, len(demo["keyposes"]))


def oracle_jobs(demos: Demos, max_keyposes: int) -> list[Job]:
    """Chunks of ``ORACLE_CHUNK`` demos per task, each demo on its own seed and budget."""
    jobs = []
    for task, ds in demos.items():
        specs = [EpisodeSpec(d["episode"], d["seed"], oracle_budget(d, max_keyposes)) for d in ds]
        for b in range(0, len(specs), ORACLE_CHUNK):
            jobs.append(Job(task=task, block=b // ORACLE_CHUNK, episodes=tuple(specs[b:b + ORACLE_CHUNK])))
    return jobs


@dataclass
class OracleFactory:
    """Environments of the suite and each demo's ground-truth keyposes (picklable: it travels to
    every worker)."""

    image_size: int
    keyposes: dict  # task -> {demo episode: [Keypose, ...]}
    motion: MotionParams | None = None

    @classmethod
    def of(cls, demos: Demos, image_size: int, motion: MotionParams | None = None) -> OracleFactory:
        return cls(image_size, {t: {d["episode"]: d["keyposes"] for d in ds} for t, ds in demos.items()}, motion)

    def make_env(self, task: str) -> EvalEnv:
        return ManiSkillEvalEnv(task, image_size=self.image_size, motion=self.motion)

    def make_policy(self, task: str, episode: EpisodeSpec) -> OraclePolicy:
        return OraclePolicy(self.keyposes[task][episode.episode])


def check_variations(results: Sequence[JobResult], demos: Demos) -> None:
    """Each replay reset to its demo's variation; otherwise the env does not reproduce the demo's
    scene (the rest of the scene would come from another RNG stream) and scoring it is refused."""
    for jr in results:
        by_ep = {d["episode"]: d for d in demos[jr.job.task]}
        for ep, res in zip(jr.job.episodes, jr.results, strict=True):
            if res.failure_reason != SIM_ERROR and res.variation != by_ep[ep.episode]["variation"]:
                raise ValueError(f"{jr.job.task} seed {ep.seed} reset to variation {res.variation}, but its demo "
                                 f"has variation {by_ep[ep.episode]['variation']}: the env does not reproduce "
                                 f"the demo's scene")


def replay_demos(demos: Demos, factory: Factory, max_keyposes: int, workers: int = 1,
                 backend: str = "local") -> list[JobResult]:
    """Replay every demo of ``demos`` (task -> demos) with ``factory``'s environments on ``workers``
    workers of ``backend``; results in canonical order (task, then demo)."""
    jobs = oracle_jobs(demos, max_keyposes)
    results = run_jobs(jobs, factory, workers, backend)
    check_variations(results, demos)
    return results
