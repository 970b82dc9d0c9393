"""The worker pool: results and their bytes do not depend on the number of workers."""

from __future__ import annotations

import numpy as np
import pytest
from fake_factory import FakeFactory

from hypertasr.config import EvalParams
from hypertasr.eval.pool import run_jobs
from hypertasr.eval.records import EPISODE_COLUMNS, csv_text, episode_rows, result_settings
from hypertasr.eval.runner import EpisodeSpec, Job
from hypertasr.eval.seeds import episode_seed

TASKS = ("task_a", "task_b", "task_c")


def jobs(seeds=(0, 1), episodes=4, max_keyposes=5):
    return [Job(t, s, tuple(EpisodeSpec(e, episode_seed(s, t, e), max_keyposes) for e in range(episodes)))
            for t in TASKS for s in seeds]


def csv_bytes(results) -> bytes:
    return csv_text(EPISODE_COLUMNS, episode_rows(results, "fake", 0)).encode()


@pytest.fixture(scope="module")
def serial():
    return run_jobs(jobs(), FakeFactory(), workers=1)


def test_results_follow_the_job_order(serial):
    assert [(r.job.task, r.job.block) for r in serial] == [(j.task, j.block) for j in jobs()]
    reasons = {res.failure_reason for r in serial for res in r.results}
    assert {"", "pose unreachable", "keypose limit"} <= reasons  # the test case exercises all paths


def test_two_workers_give_the_same_bytes(serial):
    parallel = run_jobs(jobs(), FakeFactory(), workers=2)
    assert csv_bytes(parallel) == csv_bytes(serial)
    for a, b in zip(serial, parallel, strict=True):
        for ka in ("first_success", "first_failure"):
            ra, rb = getattr(a, ka), getattr(b, ka)
            assert (ra is None) == (rb is None)
            if ra is not None:
                assert ra[0] == rb[0]
                np.testing.assert_array_equal(ra[1].frames, rb[1].frames)
                np.testing.assert_array_equal(ra[1].keyposes, rb[1].keyposes)


def test_rollouts_are_the_first_of_each_kind(serial):
    for r in serial:
        ok = [i for i, res in enumerate(r.results) if res.success]
        bad = [i for i, res in enumerate(r.results) if not res.success]
        assert (r.first_success[0] if r.first_success else None) == (ok[0] if ok else None)
        assert (r.first_failure[0] if r.first_failure else None) == (bad[0] if bad else None)
        if r.first_failure:
            i, roll = r.first_failure
            k = r.results[i].keyposes_used
            assert roll.frames.shape[0] == roll.keyposes.shape[0] == k and roll.keyposes.shape[1] == 9


def test_workers_must_be_positive():
    with pytest.raises(ValueError, match="workers"):
        run_jobs(jobs(), FakeFactory(), workers=0)


def test_recorded_settings_leave_out_workers():
    a, b = result_settings(EvalParams(workers=1)), result_settings(EvalParams(workers=4))
    assert a == b and "workers" not in a and a["max_keyposes"] == 25


class CountingFactory(FakeFactory):
    """Counts the environments it builds and the ones closed."""

    def __init__(self):
        self.built: list[str] = []
        self.closed: list[str] = []

    def make_env(self, task: str):
        env = super().make_env(task)
        self.built.append(task)
        env.close = lambda: self.closed.append(task)
        return env


def test_a_worker_keeps_one_environment_per_task_until_it_closes():
    from hypertasr.eval.runner import Worker

    factory = CountingFactory()
    worker = Worker(factory)
    order = ["task_a", "task_b", "task_a", "task_c", "task_b", "task_a"]
    results = [worker.run(Job(t, 0, (EpisodeSpec(0, episode_seed(0, t, 0), 5),))) for t in order]
    assert factory.built == ["task_a", "task_b", "task_c"]  # built once each, reused after a detour
    assert factory.closed == []
    worker.close()
    assert sorted(factory.closed) == ["task_a", "task_b", "task_c"]
    # a reused environment gives the episode it gave the first time
    assert csv_bytes(results[:1]) == csv_bytes(results[2:3]) == csv_bytes(results[5:6])
