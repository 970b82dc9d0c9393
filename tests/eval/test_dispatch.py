"""Episodes go out one at a time, a worker stays on its task, longest task first; the jobs'
results are rebuilt exactly, and workers finish close together whatever the tasks' lengths."""

from __future__ import annotations

import heapq

import pytest
from eval_files import result_files
from fake_factory import FakeFactory

from hypertasr.eval.dispatch import Dispatcher, merge, split
from hypertasr.eval.runner import EpisodeSpec, Job, Worker


def job(task: str, block: int, episodes: int, budget: int = 5) -> Job:
    return Job(task, block, tuple(EpisodeSpec(e, 100 * block + e, budget) for e in range(episodes)))


def test_split_then_merge_gives_each_jobs_own_result(tmp_path):
    jobs = [job(t, b, 4) for t in ("a", "b") for b in (0, 1)]
    whole = [Worker(FakeFactory()).run(j) for j in jobs]
    pieces = [Worker(FakeFactory()).run(p) for p in split(jobs)]
    assert len(pieces) == 16 and all(len(p.job.episodes) == 1 for p in pieces)
    merged = merge(jobs, pieces)
    assert [jr.job for jr in merged] == jobs and all(len(jr.cpu_times) == 4 for jr in merged)
    files = result_files(whole, tmp_path / "whole", ("a", "b"), (0, 1))
    assert {"rollouts/a_success/frames.npy", "rollouts/b_failure/meta.json"} <= set(files)
    assert result_files(merged, tmp_path / "merged", ("a", "b"), (0, 1)) == files


def test_merge_refuses_results_out_of_order():
    jobs = [job("a", 0, 2)]
    pieces = [Worker(FakeFactory()).run(p) for p in split(jobs)]
    with pytest.raises(ValueError, match="not episode 0 of a block 0"):
        merge(jobs, pieces[::-1])
    with pytest.raises(ValueError, match="more episode results"):
        merge(jobs, pieces + pieces[:1])


def test_longest_task_first_then_stay_then_join():
    pieces = split([job("short", 0, 1), job("long", 0, 3, budget=9), job("mid", 0, 2)])
    held: list[str | None] = [None, None]
    plan = Dispatcher(pieces, held)
    task = lambda i: pieces[i].task  # noqa: E731
    assert task(plan.next(0)) == "long" and task(plan.next(1)) == "mid"  # by budget left, not job order
    assert task(plan.next(1)) == "mid"  # stays on the simulator it holds
    assert task(plan.next(1)) == "short"  # "long" is held by worker 0: a task of its own first
    assert task(plan.next(1)) == "long"  # nothing unheld is left: it joins the longest
    assert task(plan.next(0)) == "long"
    assert plan.next(0) is None and plan.next(1) is None
    assert held == ["long", "long"]


def test_measured_seconds_put_the_slowest_task_first():
    pieces = split([job("fast", 0, 2), job("unmeasured", 0, 2), job("slow", 0, 2)])
    plan = Dispatcher(pieces, [None, None, None], {"fast": (1.0, 5), "slow": (20.0, 5)})
    assert plan.work_left("slow") == 40.0 and plan.work_left("unmeasured") == 21.0  # at the mean rate
    assert [pieces[plan.next(w)].task for w in range(3)] == ["slow", "unmeasured", "fast"]
    plan.observe(pieces[0], 3.0)
    assert plan.seconds["fast"] == (4.0, 10)


def simulate(pieces: list[Job], seconds: dict[str, float], workers: int, build: float,
             measured: dict | None = None) -> tuple[float, int]:
    """(makespan, simulator builds) of ``pieces`` on ``workers`` workers: an episode of task t takes
    ``seconds[t]``, a worker switching to another task first builds its simulator (``build``);
    ``measured``: the dispatcher's measurements, kept between calls as a pool keeps them."""
    plan = Dispatcher(pieces, [None] * workers, measured)
    clock = [(0.0, w) for w in range(workers)]
    builds, end, last = 0, 0.0, [None] * workers
    while clock:
        t, w = heapq.heappop(clock)
        i = plan.next(w)
        if i is None:
            end = max(end, t)
            continue
        task = pieces[i].task
        builds += task != last[w]
        t += (build if task != last[w] else 0.0) + seconds[task]
        plan.observe(pieces[i], seconds[task])
        last[w] = task
        heapq.heappush(clock, (t, w))
    return end, builds


def test_two_workers_finish_within_an_episode_of_each_other():
    """The eval stage's shape (10 tasks x 5 seeds x 3 episodes) with tasks of very different
    lengths: the makespan is within one episode (and one build) of half the work."""
    seconds = {f"t{k}": s for k, s in enumerate((2.0, 2.0, 9.0, 3.0, 2.5, 12.0, 4.0, 2.0, 6.0, 3.0))}
    pieces = split([job(t, s, 3) for t in seconds for s in range(5)])
    build = 3.0
    end, builds = simulate(pieces, seconds, 2, build)
    work = 15 * sum(seconds.values()) + len(seconds) * build
    assert end <= work / 2 + max(seconds.values()) + build
    assert builds <= len(seconds) + 2  # each task's simulator is built about once


def test_a_measured_round_balances_few_long_episodes():
    """The benchmark's round (4 tasks x 2 episodes, one task twice as slow): with equal budgets the
    first round cannot know which task is slow; the next, with the first round's measurements, ends
    within the shortest episode of half the work."""
    seconds = {"pick": 5.5, "stack": 10.5, "push": 0.9, "place": 5.5}
    pieces = split([job(t, 0, 2, budget=25) for t in seconds])
    measured: dict = {}
    first, _ = simulate(pieces, seconds, 2, 0.0, measured)
    second, _ = simulate(pieces, seconds, 2, 0.0, measured)
    half = sum(seconds.values())
    assert second <= half + min(seconds.values()) < first
