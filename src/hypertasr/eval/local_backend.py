"""The local backend: this process (one worker), or worker processes on this machine.

Worker processes are started with 'spawn' (a fresh interpreter each: no forked SAPIEN/Vulkan or
torch thread state) when the pool opens.  Each builds one :class:`~hypertasr.eval.runner.Worker`
and serves episodes from its own queue until the pool closes, so it loads the policy once and
keeps its simulators between runs; results come back on one shared queue.  A process that dies
(a crash in the simulator) fails the run with its exit code instead of hanging it.
"""

from __future__ import annotations

import multiprocessing as mp
import queue
import traceback
from collections import deque

from hypertasr.eval.runner import Factory, Job, JobResult, Worker, worker_setup

POLL_S = 1.0
"""How often a waiting pool checks that its busy workers are alive."""
CLOSE_S = 30.0
"""How long a closing pool waits for an idle worker to close its simulators and exit."""


class WorkerError(RuntimeError):
    """A worker process failed: its traceback, or its exit code if it died."""


class InProcess:
    """One worker, in this process, with the same code as the worker processes."""

    size = 1

    def __init__(self, factory: Factory):
        worker_setup(own_process=False)
        self._worker = Worker(factory)
        self._queued: deque[tuple[int, Job]] = deque()
        self.places = ["this process"]

    def submit(self, worker: int, index: int, job: Job) -> None:
        self._queued.append((index, job))

    def wait(self) -> tuple[int, int, JobResult]:
        index, job = self._queued.popleft()
        return 0, index, self._worker.run(job)

    def close(self) -> None:
        self._worker.close()


class Processes:
    """``workers`` spawned worker processes that live until :meth:`close`."""

    def __init__(self, factory: Factory, workers: int):
        ctx = mp.get_context("spawn")
        self.size = workers
        self._results = ctx.Queue()
        self._inboxes = [ctx.SimpleQueue() for _ in range(workers)]
        self._procs = [ctx.Process(target=_serve, args=(factory, inbox, self._results, w), daemon=True,
                                   name=f"eval-worker-{w}") for w, inbox in enumerate(self._inboxes)]
        for p in self._procs:
            p.start()
        self._busy: dict[int, Job] = {}
        self.places = [f"local process {p.pid}" for p in self._procs]

    def submit(self, worker: int, index: int, job: Job) -> None:
        self._busy[worker] = job
        self._inboxes[worker].put((index, job))

    def wait(self) -> tuple[int, int, JobResult]:
        while True:
            try:
                worker, index, result, error = self._results.get(timeout=POLL_S)
            except queue.Empty:
                self._check_alive()
                continue
            job = self._busy.pop(worker)
            if error is not None:
                raise WorkerError(f"{self.places[worker]} failed on {_name(job)}:\n{error}")
            return worker, index, result

    def _check_alive(self) -> None:
        for w, job in self._busy.items():
            if not self._procs[w].is_alive():
                raise WorkerError(f"{self.places[w]} died (exit code {self._procs[w].exitcode}) on {_name(job)}")

    def close(self) -> None:
        """Idle workers close their simulators and exit; busy ones (a run that failed) are stopped."""
        for inbox, p in zip(self._inboxes, self._procs, strict=True):
            if p.is_alive() and not self._busy:
                inbox.put(None)
        for p in self._procs:
            p.join(timeout=CLOSE_S if not self._busy else 0)
            if p.is_alive():
                p.terminate()
                p.join()
        self._results.close()


def _serve(factory: Factory, inbox, results, worker: int) -> None:
    """A worker process: run each (index, job) of ``inbox`` until None; every outcome goes to
    ``results`` as (worker, index, result, error traceback)."""
    worker_setup()
    w = Worker(factory)
    try:
        while (msg := inbox.get()) is not None:
            index, job = msg
            try:
                results.put((worker, index, w.run(job), None))
            except Exception:
                results.put((worker, index, None, traceback.format_exc()))
    finally:
        w.close()


def _name(job: Job) -> str:
    return f"{job.task} block {job.block} episode {', '.join(str(ep.episode) for ep in job.episodes)}"
