"""The worker pool on the real simulator: 1 task x 2 episodes, workers=1 and workers=2 give
the same CSV bytes and rollouts; a worker's kept environments give the same episodes after it
ran another task's as fresh ones do (needs SAPIEN with Vulkan)."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.sim

TASK = "push_cube"
OTHER = "pull_cube"


def _demos(root, task):
    from hypertasr.config import DemoParams, KeyposeParams
    from hypertasr.data.demos import generate_demos
    from hypertasr.data.keyposes import extract_keyposes
    from hypertasr.eval.oracle import load_demo_keyposes

    generate_demos(task, DemoParams(per_task=2, max_attempts=10), root / task / "demos")
    extract_keyposes(task, root / task / "demos", KeyposeParams(image_size=64), root / task / "keyposes")
    return load_demo_keyposes(root / task / "keyposes", root / task / "demos")


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    return _demos(tmp_path_factory.mktemp("pool"), TASK)


def test_worker_count_does_not_change_the_bytes(demos):
    from hypertasr.eval.oracle import OracleFactory, oracle_jobs
    from hypertasr.eval.pool import run_jobs
    from hypertasr.eval.records import EPISODE_COLUMNS, csv_text, episode_rows

    factory = OracleFactory.of({TASK: demos}, 64)
    jobs = oracle_jobs({TASK: demos}, 25)
    # One job per episode, so that the two workers really split them.
    jobs = [type(j)(j.task, i, (ep,)) for j in jobs for i, ep in enumerate(j.episodes)]
    one, two = run_jobs(jobs, factory, 1), run_jobs(jobs, factory, 2)
    a, b = (csv_text(EPISODE_COLUMNS, episode_rows(r, "oracle", None)) for r in (one, two))
    assert a == b
    assert all(res.success for jr in one for res in jr.results), a
    for x, y in zip(one, two, strict=True):
        np.testing.assert_array_equal(x.first_success[1].frames, y.first_success[1].frames)
        np.testing.assert_array_equal(x.first_success[1].keyposes, y.first_success[1].keyposes)


def test_a_kept_environment_replays_an_episode_as_a_fresh_one(demos, tmp_path):
    """One worker runs TASK, then OTHER, then TASK again on the environment it kept; each episode
    equals the same episode run by a worker of its own on a fresh environment."""
    from hypertasr.eval.oracle import OracleFactory, oracle_jobs
    from hypertasr.eval.records import EPISODE_COLUMNS, csv_text, episode_rows
    from hypertasr.eval.runner import Worker

    both = {TASK: demos, OTHER: _demos(tmp_path, OTHER)}
    factory = OracleFactory.of(both, 64)
    pieces = {t: [type(j)(j.task, i, (ep,)) for j in oracle_jobs({t: both[t]}, 25) for i, ep in enumerate(j.episodes)]
              for t in both}
    order = [pieces[TASK][0], pieces[OTHER][0], pieces[TASK][1], pieces[OTHER][1]]
    kept = Worker(factory)
    try:
        reused = [kept.run(p) for p in order]
        assert set(kept.envs) == {TASK, OTHER}
    finally:
        kept.close()
    fresh = []
    for p in order:
        w = Worker(factory)
        try:
            fresh.append(w.run(p))
        finally:
            w.close()
    a, b = (csv_text(EPISODE_COLUMNS, episode_rows(r, "oracle", None)) for r in (reused, fresh))
    assert a == b
    for x, y in zip(reused, fresh, strict=True):
        rx, ry = x.first_success or x.first_failure, y.first_success or y.first_failure
        np.testing.assert_array_equal(rx[1].frames, ry[1].frames)
        np.testing.assert_array_equal(rx[1].keyposes, ry[1].keyposes)
