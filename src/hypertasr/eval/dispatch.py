"""Which episode a free worker runs next, and the jobs' results put back together.

A pool hands out one episode at a time (:func:`split` turns each job into one single-episode
job per episode), so its workers finish within about one episode of each other whatever the
tasks' lengths.  A worker stays on the task it ran last while that task has episodes left;
then it takes, of the tasks no other worker is on, the one with the most work left (longest
first; ties in job order); when every task left is another worker's, it joins the one with the
most work left.  A worker keeps the simulator of every task it has run (``eval.runner``), so a
switch back costs nothing and a new task's simulator about a second.  A task's work left is its
episodes' keypose budget times its seconds per budget keypose, as measured on its episodes so
far (the pool keeps the measurements between runs; an unmeasured task counts at the mean rate).
:func:`merge` rebuilds each job's result from its episodes' results in the jobs' order, so who
ran what, and in which order, changes no byte of the output.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

from hypertasr.eval.runner import Job, JobResult


def split(jobs: Sequence[Job]) -> list[Job]:
    """One single-episode job per episode of ``jobs``, in the jobs' order."""
    return [Job(job.task, job.block, (ep,)) for job in jobs for ep in job.episodes]


def merge(jobs: Sequence[Job], pieces: Sequence[JobResult]) -> list[JobResult]:
    """The result of each of ``jobs`` from its episodes' results ``pieces`` (in :func:`split`'s
    order): the episodes' results and CPU times in order, the first success and failure of each job."""
    it = iter(pieces)
    out = []
    for job in jobs:
        jr = JobResult(job=job, results=[])
        for k, ep in enumerate(job.episodes):
            piece = next(it)
            if piece.job.task != job.task or piece.job.episodes != (ep,):
                raise ValueError(f"result of {piece.job} is not episode {k} of {job.task} block {job.block}")
            jr.results.extend(piece.results)
            jr.cpu_times.extend(piece.cpu_times)
            if jr.first_success is None and piece.first_success is not None:
                jr.first_success = (k, piece.first_success[1])
            if jr.first_failure is None and piece.first_failure is not None:
                jr.first_failure = (k, piece.first_failure[1])
        out.append(jr)
    if next(it, None) is not None:
        raise ValueError("more episode results than episodes")
    return out


class Dispatcher:
    """Hands out the single-episode ``pieces`` to free workers (see the module docstring).

    ``held`` (one entry per worker: the task it ran last, or None) is updated as pieces go out, and ``seconds`` (task -> (seconds, budget keyposes) of its measured episodes)
    by :meth:`observe`; a pool keeps both between runs, as its workers keep their simulators."""

    def __init__(self, pieces: Sequence[Job], held: list[str | None],
                 seconds: dict[str, tuple[float, int]] | None = None):
        self.pieces = pieces
        self.held = held
        self.seconds = {} if seconds is None else seconds
        self._left: dict[str, deque[int]] = {}
        for i, p in enumerate(pieces):
            self._left.setdefault(p.task, deque()).append(i)
        self._order = {t: k for k, t in enumerate(self._left)}

    def observe(self, piece: Job, seconds: float) -> None:
        """``piece`` took ``seconds``."""
        s, b = self.seconds.get(piece.task, (0.0, 0))
        self.seconds[piece.task] = (s + seconds, b + _budget(piece))

    def work_left(self, task: str) -> float:
        """Estimated seconds of ``task``'s pieces not handed out yet."""
        rates = {t: s / b for t, (s, b) in self.seconds.items() if b > 0}
        rate = rates.get(task, sum(rates.values()) / len(rates) if rates else 1.0)
        return rate * sum(_budget(self.pieces[i]) for i in self._left.get(task, ()))

    def next(self, worker: int) -> int | None:
        """The index of the piece ``worker`` runs next, or None when none is left."""
        task = self.held[worker]
        if task is None or not self._left.get(task):
            left = [t for t, q in self._left.items() if q]
            if not left:
                return None
            others = {t for w, t in enumerate(self.held) if w != worker}
            free = [t for t in left if t not in others] or left
            task = max(free, key=lambda t: (self.work_left(t), -self._order[t]))
        i = self._left[task].popleft()
        self.held[worker] = task
        return i


def _budget(piece: Job) -> int:
    return sum(ep.max_keyposes for ep in piece.episodes)
