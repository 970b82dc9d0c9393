"""The oracle stage's files on the real simulator are the same bytes on a 2-node Ray cluster as
in this process (needs SAPIEN with Vulkan)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

pytestmark = pytest.mark.sim

TASK = "push_cube"
ROOT = Path(__file__).resolve().parents[2]


def test_the_oracle_writes_the_same_files_on_ray(ray_cluster, stage_pins, tmp_path):
    from hypertasr.config import DemoParams, KeyposeParams, load_params
    from hypertasr.data.demos import generate_demos
    from hypertasr.data.keyposes import extract_keyposes
    from hypertasr.pipeline.oracle import run_oracle

    generate_demos(TASK, DemoParams(per_task=1, max_attempts=10), tmp_path / "demos" / TASK)
    extract_keyposes(TASK, tmp_path / "demos" / TASK, KeyposeParams(image_size=64), tmp_path / "keyposes" / TASK)
    params = load_params(ROOT / "params.yaml")
    params = dataclasses.replace(params, keyposes=dataclasses.replace(params.keyposes, image_size=64),
                                 model=dataclasses.replace(params.model, voxel_image_size=0),
                                 backbone=dataclasses.replace(params.backbone, crop=0))
    files = {}
    for backend, workers in (("local", 1), ("ray", 1)):
        out = tmp_path / backend
        metrics = run_oracle(params, out, tmp_path / f"{backend}.csv", keyposes_root=tmp_path / "keyposes",
                             demos_root=tmp_path / "demos", tasks=[TASK], workers=workers, backend=backend)
        assert metrics["success"] == 1.0, backend
        files[backend] = {p.name: p.read_bytes() for p in sorted(out.iterdir())}
    assert set(files["local"]) == {"episodes.csv", "metrics.json", "config.json"}
    assert files["ray"] == files["local"]
    assert files["local"]["episodes.csv"].count(b"\n") == 2  # header + 1 episode
