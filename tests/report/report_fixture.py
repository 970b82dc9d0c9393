"""The hand-written fixture results and how the tests build a report from them."""

from pathlib import Path

FIXTURE = Path(__file__).parent / "fixtures" / "root"
GOLDEN = Path(__file__).parent / "golden"
TASKS = ("pick_cube", "stack_cube")
VARIANTS = ("gnfactor", "gnfactor_hypertasr", "gnfactor_hypertasr_tau", "3dda", "3dda_transformer", "3dda_hypertasr")
SALIENCY = ("gnfactor", "gnfactor_hypertasr", "3dda", "3dda_hypertasr")
HYPER = {"voxel": {"training iterations": "40", "batch size": "2", "optimizer": "LAMB", "learning rate": "0.0005",
                   "input voxel size": "12x12x12"},
         "pointcloud": {"training iterations": "40", "batch size": "2", "optimizer": "Adam", "learning rate": "0.0001",
                        "embedding dim": "12", "max keyposes": "6"}}


def fixture_results():
    from make_fixture import RUNS

    from hypertasr.report.results import load_results

    return load_results(FIXTURE, "fixture", TASKS, [(v, s) for v in VARIANTS for s in RUNS[v]], SALIENCY, TASKS)


def build(out: Path) -> list[Path]:
    from hypertasr.report.assemble import ReportSettings, build_report

    settings = ReportSettings(SALIENCY, TASKS, "3dda_hypertasr", alpha=0.05, min_effect=0.05, equivalence_margin=0.05)
    return build_report(fixture_results(), HYPER, settings, out, (FIXTURE / "dataset.md").read_text())
