"""The worker pool on the real simulator: 1 task x 2 episodes, workers=1 and workers=2 give
the same CSV bytes and rollouts (needs SAPIEN with Vulkan)."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.sim

TASK = "push_cube"


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    from hypertasr.config import DemoParams, KeyposeParams
    from hypertasr.data.demos import generate_demos
    from hypertasr.data.keyposes import extract_keyposes
    from hypertasr.eval.oracle import load_demo_keyposes

    root = tmp_path_factory.mktemp("pool")
    generate_demos(TASK, DemoParams(per_task=2, max_attempts=10), root / "demos")
    extract_keyposes(TASK, root / "demos", KeyposeParams(image_size=64), root / "keyposes")
    return load_demo_keyposes(root / "keyposes", root / "demos")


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
