"""The work of an evaluation and one worker's code: jobs of episodes, and what comes back.

The work is a list of :class:`Job` (one task, a block of episodes run in
order).  A :class:`Factory` (picklable; it travels to every worker) builds a
worker's environment for a task and the policy of an episode.  A
:class:`Worker` keeps the environment of every task it has run until it
closes (building one again costs 12-15 s on the CPU renderer: closing a
worker's last environment tears down the render context, whose first picture
recomputes the renderer's lookup tables) and the factory's cached state (e.g.
the loaded model).  An episode
depends only on its task, seed and policy: the environment rebuilds its PhysX
scene and reseeds the planners on every reset, the policy adapter reseeds
torch.  So which worker ran an episode, and what it ran before, does not
matter: ``eval.pool`` spreads the episodes over its workers (this process,
local processes or Ray actors) and gives the results back in canonical order.

Per job, the worker keeps the observed RGB frames and the keyposes of the
first successful and the first failed episode (the rollouts the report
shows); the caller picks the first of each over a task's jobs.
"""

from __future__ import annotations

import gc
import logging
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import torch

from hypertasr.eval.executor import EpisodeResult, run_episode
from hypertasr.eval.interface import EvalEnv, Keypose, Observation, Policy

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class EpisodeSpec:
    episode: int
    """Episode number within its (task, eval seed), or the demo's episode index for the oracle."""
    seed: int
    """Environment seed of the episode."""
    max_keyposes: int
    """Keypose budget of this episode."""


@dataclass(frozen=True)
class Job:
    task: str
    block: int
    """The eval seed (the oracle: a chunk number); with the task, the job's place in the output."""
    episodes: tuple[EpisodeSpec, ...]


@dataclass
class Rollout:
    """What the policy saw and did in one episode."""

    frames: np.ndarray
    """(K, H, W, 3) uint8: the observation before each keypose."""
    keyposes: np.ndarray
    """(K, 9) float64: position (3), quaternion wxyz (4), open, ignore_collision."""


@dataclass
class JobResult:
    job: Job
    results: list[EpisodeResult]
    first_success: tuple[int, Rollout] | None = None
    """(index into results, rollout) of the job's first successful episode."""
    first_failure: tuple[int, Rollout] | None = None
    cpu_times: list[float] = field(default_factory=list)
    """CPU seconds of each episode in the worker (wall time counts other processes' load too)."""


class Factory(Protocol):
    """Builds what a worker needs; must be picklable (plain data, top-level class)."""

    def make_env(self, task: str) -> EvalEnv: ...

    def make_policy(self, task: str, episode: EpisodeSpec) -> Policy: ...


class _Recorder:
    """Passes a policy through and keeps what it saw and did."""

    def __init__(self, policy: Policy):
        self.policy = policy
        self.frames: list[np.ndarray] = []
        self.keyposes: list[np.ndarray] = []

    def reset(self, seed: int) -> None:
        self.frames, self.keyposes = [], []
        self.policy.reset(seed)

    def act(self, observation: Observation, instruction: str) -> Keypose:
        kp = self.policy.act(observation, instruction)
        self.frames.append(np.asarray(observation.rgb, dtype=np.uint8).copy())
        self.keyposes.append(np.concatenate([kp.position, kp.quat_wxyz, [float(kp.open), float(kp.ignore_collision)]]))
        return kp

    def rollout(self) -> Rollout:
        if not self.frames:
            return Rollout(np.zeros((0, 0, 0, 3), np.uint8), np.zeros((0, 9)))
        return Rollout(np.stack(self.frames), np.stack(self.keyposes).astype(np.float64))


class Worker:
    """One worker's state: the factory, and an environment per task it has run (kept until
    :meth:`close`; a suite has at most a few dozen tasks, and an environment beyond the first
    holds a few MB)."""

    def __init__(self, factory: Factory):
        self.factory = factory
        self.task: str | None = None
        """The task of the job this worker ran last."""
        self.envs: dict[str, EvalEnv] = {}

    def run(self, job: Job) -> JobResult:
        if job.task not in self.envs:
            self.envs[job.task] = self.factory.make_env(job.task)
            # What is alive now (modules, the simulator, the policy once loaded) lives as long as
            # this worker.  ManiSkill's reconfigure, on every reset (each episode rebuilds its
            # scene), runs a full gc.collect() that would walk all of it, about half of a
            # reset's time; frozen, a collection walks only what came after.  The cost: the
            # scene this env was built with, and any cycle already garbage, are never freed.
            gc.freeze()
        env, self.task = self.envs[job.task], job.task
        out = JobResult(job=job, results=[])
        for i, ep in enumerate(job.episodes):
            rec = _Recorder(self.factory.make_policy(job.task, ep))
            cpu = time.process_time()
            res = run_episode(env, rec, ep.seed, ep.max_keyposes)
            out.cpu_times.append(time.process_time() - cpu)
            out.results.append(res)
            if res.success and out.first_success is None:
                out.first_success = (i, rec.rollout())
            if not res.success and out.first_failure is None:
                out.first_failure = (i, rec.rollout())
            log.info("%s block %d episode %d seed %d: %s in %d keyposes%s (%.1f s)", job.task, job.block,
                     ep.episode, ep.seed, "success" if res.success else "failure", res.keyposes_used,
                     f" ({res.failure_reason})" if res.failure_reason else "", res.wall_time)
        return out

    def close(self) -> None:
        """Close every environment this worker built."""
        envs, self.envs, self.task = self.envs, {}, None
        for env in envs.values():
            if hasattr(env, "close"):
                env.close()


def worker_setup(own_process: bool = True) -> None:
    """What a worker sets before its first job: one torch thread (as the stage pins); in a process
    of its own, also log lines that name the process."""
    torch.set_num_threads(1)
    if own_process:
        logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s[%(process)d]: %(message)s")


def iter_results(job_results: Sequence[JobResult]) -> Iterator[tuple[Job, EpisodeSpec, EpisodeResult]]:
    for jr in job_results:
        for ep, res in zip(jr.job.episodes, jr.results, strict=True):
            yield jr.job, ep, res
