"""Shared fixtures of the evaluation tests: the stage pins, and one small Ray cluster per session.

The cluster (2 nodes x 1 CPU, no dashboard, 80 MB object stores) starts only when a test asks
for it, and stops at the end of the session.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from hypertasr.io.platform import read_stage_pins

ROOT = Path(__file__).resolve().parents[2]
OBJECT_STORE_BYTES = 80 * 2**20


@pytest.fixture
def stage_pins(monkeypatch) -> dict[str, str]:
    """This process's environment with the stage commands' pins set, as under ``dvc repro``."""
    pins = read_stage_pins(ROOT / "dvc.yaml")
    for k, v in pins.items():
        monkeypatch.setenv(k, v)
    return pins


@pytest.fixture(scope="session")
def ray_cluster():
    """The address of a 2-node Ray cluster (1 CPU each) this process is connected to; the fake env
    and factory travel to its workers by value (they do not have tests/eval on their path)."""
    import fake_env
    import fake_factory
    import ray

    from hypertasr.eval.ray_backend import local_cluster

    for mod in (fake_env, fake_factory):
        ray.cloudpickle.register_pickle_by_value(sys.modules[mod.__name__])
    with local_cluster(2, OBJECT_STORE_BYTES) as address:
        yield address
