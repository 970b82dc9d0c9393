"""Every backend writes the same bytes: episodes.csv, metrics.json and the rollouts of 1 local
worker, 2 local workers (a persistent pool, run twice) and 2 Ray workers on a 2-node cluster;
remote workers get the driver's pins and refuse to run on another platform."""

from __future__ import annotations

import multiprocessing as mp
import os
from pathlib import Path

import pytest
from eval_files import result_files
from fake_factory import FakeFactory

from hypertasr.config import EvalParams
from hypertasr.eval.local_backend import Processes, WorkerError
from hypertasr.eval.pool import WorkerPool, run_jobs
from hypertasr.eval.records import result_settings
from hypertasr.eval.runner import EpisodeSpec, Job
from hypertasr.eval.seeds import episode_seed
from hypertasr.io.platform import PlatformMismatch, fingerprint

TASKS = ("task_a", "task_b", "task_c")
SEEDS = (0, 1)


def jobs(episodes: int = 4) -> list[Job]:
    return [Job(t, s, tuple(EpisodeSpec(e, episode_seed(s, t, e), 5) for e in range(episodes)))
            for t in TASKS for s in SEEDS]


def outputs(results, out: Path) -> dict[str, bytes]:
    return result_files(results, out, TASKS, SEEDS)


@pytest.fixture(scope="module")
def one_local(tmp_path_factory) -> dict[str, bytes]:
    files = outputs(run_jobs(jobs(), FakeFactory(), 1), tmp_path_factory.mktemp("local1"))
    assert {"episodes.csv", "metrics.json"} <= set(files)
    assert any(f.startswith("rollouts/task_a_success/") for f in files)
    assert any(f.startswith("rollouts/task_a_failure/") for f in files)
    return files


def test_a_persistent_pool_of_two_local_workers_writes_the_same_files(one_local, tmp_path):
    with WorkerPool(FakeFactory(), 2) as pool:
        workers = {p.pid for p in mp.active_children()}
        first = outputs(pool.run(jobs()), tmp_path / "first")
        again = outputs(pool.run(jobs()), tmp_path / "again")
        assert {p.pid for p in mp.active_children()} == workers and len(workers) >= 2  # not restarted
    assert first == one_local
    assert again == one_local
    with pytest.raises(RuntimeError, match="closed"):
        pool.run(jobs())


def test_a_ray_cluster_of_two_nodes_writes_the_same_files(one_local, ray_cluster, stage_pins, tmp_path):
    with WorkerPool(FakeFactory(), 2, "ray") as pool:
        nodes = {place.rsplit("node ", 1)[1] for place in pool.places}
        files = outputs(pool.run(jobs()), tmp_path)
    assert len(nodes) == 2, pool.places
    assert files == one_local


def test_pins_set_after_the_cluster_started_reach_its_workers(ray_cluster, stage_pins, monkeypatch):
    """The nodes' processes started before this value existed: only runtime_env can bring it, and
    without it the workers' fingerprint check would refuse."""
    monkeypatch.setenv("PYTHONHASHSEED", "4242")
    (jr,) = run_jobs(jobs(episodes=1)[:1], FakeFactory(), 1, "ray")
    assert len(jr.results) == 1


def test_a_worker_refuses_another_platform(ray_cluster, stage_pins):
    from hypertasr.eval.ray_backend import RayWorkers

    doctored = {**fingerprint(), "cpu_vendor": "OtherVendor"}
    with pytest.raises(PlatformMismatch, match=r"refuses to run.*cpu_vendor: driver 'OtherVendor', worker '") as e:
        RayWorkers(FakeFactory(), 1, driver=doctored)
    assert "lock_sha256" not in str(e.value)  # only what differs is named


class ExitingFactory(FakeFactory):
    def make_env(self, task):
        os._exit(3)


class FailingFactory(FakeFactory):
    def make_env(self, task):
        raise FileNotFoundError(f"no simulator for {task}")


@pytest.mark.parametrize("factory,message", [(ExitingFactory(), r"died \(exit code 3\) on task_a block 0"),
                                             (FailingFactory(), r"FileNotFoundError: no simulator for task_a")])
def test_a_failing_worker_process_fails_the_run(factory, message):
    """A crash or an exception in a worker process is an error naming the episode, not a hang."""
    backend = Processes(factory, 1)
    try:
        backend.submit(0, 0, jobs(episodes=1)[0])
        with pytest.raises(WorkerError, match=message):
            backend.wait()
    finally:
        backend.close()


def test_recorded_settings_leave_out_the_backend():
    a, b = result_settings(EvalParams(backend="local")), result_settings(EvalParams(backend="ray"))
    assert a == b and "backend" not in a and a["max_keyposes"] == 25
