"""Many episodes over a pool of workers, with results that do not depend on the pool.

A :class:`WorkerPool` starts its workers when it opens and keeps them, each with its loaded
policy and the simulator of every task it has run, for every :meth:`WorkerPool.run` until it
closes (a stage keeps one for its whole run; the benchmark reuses one over its rounds).  The backend (``eval.backend``):

- ``local``: one worker runs in this process, more run as processes on this machine
  (``eval.local_backend``);
- ``ray``: Ray actors on the cluster at ``RAY_ADDRESS``, a local one when unset; each first
  checks that its platform is the driver's (``eval.ray_backend``).

Episodes go out one at a time as workers free up (``eval.dispatch``: a worker stays on its
task's simulator; the longest task, as measured so far, goes first), and results come back in
the canonical order of the jobs whatever order they finish in.  An episode depends only on its task, seed and policy
(``eval.runner``), so the outputs' bytes are the same for any backend and number of workers.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Protocol

from hypertasr.config.sections import EVAL_BACKENDS
from hypertasr.eval.dispatch import Dispatcher, merge, split
from hypertasr.eval.local_backend import InProcess, Processes
from hypertasr.eval.ray_backend import RayWorkers
from hypertasr.eval.runner import Factory, Job, JobResult

log = logging.getLogger(__name__)


class Backend(Protocol):
    """Workers ``0 .. size - 1``: each runs the jobs submitted to it in order, one at a time."""

    size: int
    places: list[str]
    """Where each worker runs, for the log."""

    def submit(self, worker: int, index: int, job: Job) -> None: ...

    def wait(self) -> tuple[int, int, JobResult]:
        """(worker, index, result) of a finished job."""
        ...

    def close(self) -> None: ...


def open_backend(factory: Factory, workers: int, backend: str) -> Backend:
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if backend == "ray":
        return RayWorkers(factory, workers)
    if backend == "local":
        return InProcess(factory) if workers == 1 else Processes(factory, workers)
    raise ValueError(f"unknown eval backend '{backend}'; known: {', '.join(EVAL_BACKENDS)}")


class WorkerPool:
    """``workers`` workers on ``backend``, kept until :meth:`close` (or the end of a ``with``)."""

    def __init__(self, factory: Factory, workers: int = 1, backend: str = "local"):
        self._backend = open_backend(factory, workers, backend)
        self._held: list[str | None] = [None] * self._backend.size
        self._seconds: dict[str, tuple[float, int]] = {}
        self._closed = False
        log.info("eval pool: %d %s workers (%s)", self._backend.size, backend, ", ".join(self._backend.places))

    @property
    def places(self) -> list[str]:
        return list(self._backend.places)

    def run(self, jobs: Sequence[Job]) -> list[JobResult]:
        """Run ``jobs``; the results are in the order of ``jobs`` for any backend and workers.
        A failure closes the pool (its workers may be mid-episode) and is raised."""
        if self._closed:
            raise RuntimeError("the worker pool is closed")
        jobs = list(jobs)
        pieces = split(jobs)
        plan = Dispatcher(pieces, self._held, self._seconds)
        done: list[JobResult | None] = [None] * len(pieces)
        try:
            busy = sum(self._give(plan, w, pieces) for w in range(self._backend.size))
            while busy:
                w, i, done[i] = self._backend.wait()
                plan.observe(pieces[i], sum(r.wall_time for r in done[i].results))
                busy += self._give(plan, w, pieces) - 1
        except BaseException:
            self.close()
            raise
        return merge(jobs, done)  # type: ignore[arg-type]

    def _give(self, plan: Dispatcher, worker: int, pieces: list[Job]) -> int:
        """Submit ``worker``'s next piece; 1 if there was one."""
        i = plan.next(worker)
        if i is None:
            return 0
        self._backend.submit(worker, i, pieces[i])
        return 1

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._backend.close()

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def run_jobs(jobs: Sequence[Job], factory: Factory, workers: int = 1, backend: str = "local") -> list[JobResult]:
    """Run ``jobs`` on a pool of its own (at most one worker per episode); results in job order."""
    jobs = list(jobs)
    episodes = sum(len(j.episodes) for j in jobs)
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    with WorkerPool(factory, min(workers, max(1, episodes)), backend) as pool:
        return pool.run(jobs)
