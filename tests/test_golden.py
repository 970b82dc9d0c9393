"""The golden record: one entry per platform class, the host it was made on, and a failure message
that names the first differing stage in DAG order and its files."""

import json
from pathlib import Path

from hypertasr.golden import (
    dag_order,
    entry_for,
    first_difference,
    host_differences,
    host_record,
    load_golden,
    platform_class,
    write_golden,
)

ROOT = Path(__file__).resolve().parents[1]


def test_host_record_names_cpu_and_lock(tmp_path):
    rec = host_record(ROOT)
    assert rec["cpu_model"] and rec["cpu_vendor"]
    assert len(rec["lock_sha256"]) == 64  # requirements.lock is committed
    (tmp_path / "requirements.lock").write_text("a==1\n")
    assert host_record(tmp_path)["lock_sha256"] != rec["lock_sha256"]
    assert host_differences(rec, host_record(tmp_path)) == [
        f"lock_sha256: golden {rec['lock_sha256']!r}, here {host_record(tmp_path)['lock_sha256']!r}"]


def test_write_golden_keeps_one_entry_per_class(tmp_path):
    path = tmp_path / "g.json"
    a = {"platform": {"isa": "avx2"}, "host": {}, "stages": {"s": {"o": "1"}}}
    b = {"platform": {"isa": "pre-avx2"}, "host": {}, "stages": {"s": {"o": "2"}}}
    write_golden(path, a)
    write_golden(path, b)
    write_golden(path, {**a, "stages": {"s": {"o": "3"}}})
    entries = load_golden(path)
    assert len(entries) == 2
    assert entry_for(entries, {"isa": "avx2"})["stages"] == {"s": {"o": "3"}}
    assert entry_for(entries, {"isa": "other"}) is None


def test_first_difference_in_dag_order_names_files():
    tasks = ["pick_cube", "stack_cube"]
    stages = ["report", "train@gnfactor-0", "keyposes@pick_cube", "demos@stack_cube", "demos@pick_cube"]
    order = dag_order(ROOT / "dvc.yaml", stages, tasks)
    assert order == ["demos@pick_cube", "demos@stack_cube", "keyposes@pick_cube", "train@gnfactor-0", "report"]
    golden = {"stages": {s: {"out": "x"} for s in stages},
              "files": {"demos@stack_cube": {"d/trajectory.h5": "1", "d/episodes.json": "2"}}}
    now = {**golden["stages"], "demos@stack_cube": {"out": "y"}, "report": {"out": "z"}}
    msg = first_difference(golden, now, {"demos@stack_cube": {"d/trajectory.h5": "9", "d/episodes.json": "2"}},
                           order)
    assert msg.splitlines()[0].startswith("first differing stage in DAG order: demos@stack_cube (2 of 5")
    assert "differing files of demos@stack_cube: d/trajectory.h5" in msg


def test_committed_golden_has_this_format():
    entries = load_golden(ROOT / "tests" / "golden" / "toy_hashes.json")
    assert entries and all({"platform", "host", "stages"} <= set(e) for e in entries)
    assert json.dumps(platform_class())  # serialisable
