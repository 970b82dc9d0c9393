"""Golden-file tests of every table and figure renderer on the hand-written fixture
(tests/report/fixtures/root, written by make_fixture.py).

Text outputs (Markdown, LaTeX, CSV, JSON) must equal tests/report/golden/<path> byte for byte;
binary and large ones (PNG, index.html) must match the sha256 in golden/manifest.json.
Regenerate on purpose with ``UPDATE_GOLDEN=1 pytest tests/report`` and review the diff.
"""

import hashlib
import json
import os
import shutil
from pathlib import Path

import pytest
from report_fixture import GOLDEN, build

TEXT = (".md", ".tex", ".csv", ".json")


def _files(root):
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file())


def _sha(p):
    return hashlib.sha256(p.read_bytes()).hexdigest()


def test_update_golden(report_dir):
    if os.environ.get("UPDATE_GOLDEN") != "1":
        pytest.skip("set UPDATE_GOLDEN=1 to rewrite tests/report/golden")
    if GOLDEN.exists():
        shutil.rmtree(GOLDEN)
    manifest = {}
    for rel in _files(report_dir):
        src = report_dir / rel
        manifest[rel] = _sha(src)
        if rel.endswith(TEXT) and rel != "README.md":
            (GOLDEN / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(src, GOLDEN / rel)
    (GOLDEN / "manifest.json").write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")


def test_same_files_as_golden(report_dir):
    manifest = json.loads((GOLDEN / "manifest.json").read_text())
    assert _files(report_dir) == sorted(manifest)


def _golden_names():
    m = GOLDEN / "manifest.json"
    return sorted(json.loads(m.read_text())) if m.is_file() else []


@pytest.mark.parametrize("rel", _golden_names())
def test_output_matches_golden(report_dir, rel):
    out = report_dir / rel
    golden_text = GOLDEN / rel
    if golden_text.is_file():
        assert out.read_text() == golden_text.read_text(), f"{rel} differs from tests/report/golden/{rel}"
    manifest = json.loads((GOLDEN / "manifest.json").read_text())
    assert _sha(out) == manifest[rel], f"{rel}: bytes differ from the golden manifest"


def test_second_build_identical(report_dir, tmp_path):
    build(tmp_path)
    assert {r: _sha(tmp_path / r) for r in _files(tmp_path)} == {r: _sha(report_dir / r) for r in _files(report_dir)}


def test_pngs_have_no_software_or_time_metadata(report_dir):
    for png in (report_dir / "figures").glob("*.png"):
        head = png.read_bytes()[:4096]
        assert b"Software" not in head and b"tIME" not in head, png.name


def test_page_states_deviations_and_paper_benchmark(report_dir):
    page = (report_dir / "index.html").read_text()
    assert "Deviations from the paper" in page and "different benchmark" in page
    assert "s / 1k steps (this CPU)" not in page  # wall clock lives only in tables/compute/
    assert "s / 1k steps (this CPU)" in (report_dir / "tables" / "compute" / "table8_compute.md").read_text()
    md = (report_dir / "README.md").read_text()
    assert "](figures/success_bars.png)" in md and "/tmp" not in md and "/tmp" not in page


def test_report_stage_declares_every_file_it_writes(report_dir):
    """Every file build_report writes is an output of the report stage in dvc.yaml (a file or a folder
    above it): an undeclared table would be neither tracked nor compared by the golden hashes."""
    import yaml

    stage = yaml.safe_load((Path(__file__).parents[2] / "dvc.yaml").read_text())["stages"]["report"]
    outs = [next(iter(o)) if isinstance(o, dict) else o for o in stage["outs"]]
    declared = [o.removeprefix("reports/") for o in outs]
    undeclared = [f for f in _files(report_dir)
                  if not any(f == d or f.startswith(d.rstrip("/") + "/") for d in declared)]
    assert not undeclared, f"written by the report but not outs of its stage in dvc.yaml: {undeclared}"
