"""Small hand-computed checks of the formatting, the claim tests and the input validation."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from report_fixture import FIXTURE, fixture_results

from hypertasr.report.claims import Claim, check_claim, check_claims
from hypertasr.report.format import Cell, bold_best
from hypertasr.report.results import ResultsError, load_eval


def test_cell_formats():
    c = Cell(81.28, 0.82, bold=True)
    assert c.markdown() == "**81.3** ±0.8"
    assert c.latex() == r"\textbf{81.3}$_{\pm 0.8}$"
    assert c.html() == "<b>81.3</b><sub>±0.8</sub>"
    assert Cell(None).markdown() == "–" and Cell(float("nan")).latex() == "--"


def test_bold_best_ties_and_direction():
    cells = bold_best([Cell(50.04), Cell(50.0), Cell(20.0)])
    assert [c.bold for c in cells] == [True, True, False]  # equal as printed
    assert [c.bold for c in bold_best([Cell(3.0), Cell(2.0)], higher_is_better=False)] == [False, True]
    # an all-way tie (every variant at 0.0 on a task) has no best: nothing bold
    assert [c.bold for c in bold_best([Cell(0.0), Cell(0.0), Cell(0.04)])] == [False, False, False]
    assert [c.bold for c in bold_best([Cell(0.0), Cell(None), Cell(1.0)])] == [False, False, True]


def _claim(kind):
    return Claim("x", "x", "a", "b", kind, paper_table="table3")


def test_directional_verdicts():
    data = {"a": np.array([0.6, 0.7, 0.65, 0.7, 0.6]), "b": np.array([0.2, 0.3, 0.25, 0.3, 0.2])}
    v = check_claim(_claim("greater"), data.__getitem__, 0.05, 0.05, 0.05)
    assert v.verdict == "supported" and math.isclose(v.diff, 0.4)
    # hand check: se = sqrt(2 * var/5), var = 0.0025 -> t = 0.4 / 0.0316 = 12.6
    assert v.p < 1e-4
    # the data show the opposite of a "less" claim: contradicted, with its own p-value
    opp = check_claim(_claim("less"), data.__getitem__, 0.05, 0.05, 0.05)
    assert opp.verdict == "contradicted" and opp.p_opposite < 1e-4 and opp.p > 0.99
    # a clear zero effect rules out +5 points without being the opposite: not supported
    zero = {"a": np.array([0.50, 0.51, 0.49, 0.50, 0.50]), "b": np.array([0.50, 0.49, 0.51, 0.50, 0.50])}
    v0 = check_claim(_claim("greater"), zero.__getitem__, 0.05, 0.05, 0.05)
    assert v0.verdict == "not supported" and v0.p_opposite > 0.05 and v0.p_against < 0.05
    noisy = {"a": np.array([0.1, 0.9, 0.5, 0.2, 0.8]), "b": np.array([0.5, 0.4, 0.6, 0.3, 0.6])}
    assert check_claim(_claim("greater"), noisy.__getitem__, 0.05, 0.05, 0.05).verdict == "inconclusive"
    one = {"a": np.array([0.5]), "b": np.array([0.1])}
    assert check_claim(_claim("greater"), one.__getitem__, 0.05, 0.05, 0.05).verdict == "inconclusive"


def test_equivalence_verdicts():
    same = {"a": np.array([0.50, 0.51, 0.49, 0.50, 0.50]), "b": np.array([0.50, 0.49, 0.51, 0.50, 0.50])}
    assert check_claim(_claim("equivalent"), same.__getitem__, 0.05, 0.05, 0.05).verdict == "supported"
    apart = {"a": np.array([0.80, 0.81, 0.79, 0.80, 0.80]), "b": np.array([0.50, 0.49, 0.51, 0.50, 0.50])}
    assert check_claim(_claim("equivalent"), apart.__getitem__, 0.05, 0.05, 0.05).verdict == "not supported"


def test_fixture_has_each_verdict():
    verdicts = {v.claim.id: v.verdict for v in check_claims(fixture_results(), 0.05, 0.05, 0.05)}
    assert verdicts["1"] == "supported"
    assert verdicts["3v"] == "contradicted"
    assert verdicts["2"] == "inconclusive"
    assert verdicts["6"] == "inconclusive"  # one 3dda_transformer run: nothing to test across


def test_unit_of_replication_is_the_training_run():
    r = fixture_results()
    # seed 0: pick 0.28, stack 0.08; seed 1: stack 0.2 higher; seed 2: pick 0.2 lower (clipped)
    np.testing.assert_allclose(r.run_success("gnfactor"), [0.18, 0.28, 0.08])
    (v,) = [v for v in check_claims(r, 0.05, 0.05, 0.05) if v.claim.id == "1"]
    assert (v.n_treatment, v.n_control) == (3, 3)
    assert v.diff == pytest.approx(r.run_success("gnfactor_hypertasr").mean() - 0.18)


def test_bad_eval_file_names_file_and_key(tmp_path):
    data = json.loads((FIXTURE / "runs" / "summary" / "3dda-0" / "eval" / "metrics.json").read_text())
    del data["tasks"]["stack_cube"]["success_per_seed"]
    p = tmp_path / "metrics.json"
    p.write_text(json.dumps(data))
    with pytest.raises(ResultsError, match=r"metrics.json: key 'success_per_seed' missing"):
        load_eval(p, ("pick_cube", "stack_cube"))
    data["tasks"]["stack_cube"]["success_per_seed"] = [1.5, 0, 0, 0, 0]
    p.write_text(json.dumps(data))
    with pytest.raises(ResultsError, match="rates in"):
        load_eval(p, ("pick_cube", "stack_cube"))
    with pytest.raises(ResultsError, match="missing"):
        load_eval(tmp_path / "nope.json", ("pick_cube",))


def test_a_stuck_episode_counts_as_the_keypose_limit_in_lengths(tmp_path):
    src = FIXTURE / "runs" / "summary" / "3dda-0" / "eval"
    rows = (src / "episodes.csv").read_text().splitlines()
    header = rows[0].split(",")
    i_reason, i_used, i_task, i_seed = (header.index(k) for k in ("failure_reason", "keyposes_used", "task",
                                                                    "eval_seed"))
    cells = rows[1].split(",")
    task, seed, used = cells[i_task], int(cells[i_seed]), int(cells[i_used])
    cells[i_reason], cells[i_used] = "stuck", "4"
    csv_path = tmp_path / "episodes.csv"
    csv_path.write_text("\n".join([rows[0], ",".join(cells), *rows[2:]]) + "\n")
    tasks = ("pick_cube", "stack_cube")
    plain = load_eval(src / "metrics.json", tasks, csv_path)
    limited = load_eval(src / "metrics.json", tasks, csv_path, stuck=("stuck", 25))
    n = sum(1 for r in rows[1:] if r.split(",")[i_task] == task and int(r.split(",")[i_seed]) == seed)
    k = list(plain.eval_seeds).index(seed)
    assert limited.tasks[task].length_per_seed[k] - plain.tasks[task].length_per_seed[k] == pytest.approx(21 / n)
    before = load_eval(src / "metrics.json", tasks, src / "episodes.csv").tasks[task].length_per_seed[k]
    assert plain.tasks[task].length_per_seed[k] == pytest.approx(before + (4 - used) / n)
    # Other seeds and tasks are untouched.
    assert limited.tasks["stack_cube"].length_per_seed == plain.tasks["stack_cube"].length_per_seed


def test_report_params_errors_name_the_key(tmp_path):
    import yaml

    from hypertasr.config import ParamsError, load_params

    base = yaml.safe_load((Path(__file__).parents[2] / "params.yaml").read_text())
    for key, value, msg in (("saliency_tasks", ["nope"], "report.saliency_tasks[0]"),
                            ("rollout_variant", "nope", "report.rollout_variant"),
                            ("alpha", 0.9, "report.alpha"), ("saliency_seed", 7, "report.saliency_seed")):
        bad = {**base, "report": {**base["report"], key: value}}
        path = tmp_path / "p.yaml"
        path.write_text(yaml.safe_dump(bad))
        with pytest.raises(ParamsError, match=msg.replace("[", r"\[").replace("]", r"\]")):
            load_params(path)


def test_run_without_timed_steps_shows_a_dash(tmp_path):
    """A train run resumed from its final checkpoint times no steps (s_per_1k_steps null)."""
    import shutil

    from make_fixture import RUNS
    from report_fixture import SALIENCY, TASKS, VARIANTS

    from hypertasr.report.builders import table8
    from hypertasr.report.results import load_results

    root = tmp_path / "root"
    shutil.copytree(FIXTURE, root)
    for seed in RUNS[VARIANTS[0]]:  # every run of the variant: none timed
        t = root / "runs" / "timing" / "train" / f"{VARIANTS[0]}-{seed}.json"
        t.write_text(json.dumps({**json.loads(t.read_text()), "s_per_1k_steps": None}))
    runs = [(v, s) for v in VARIANTS for s in RUNS[v]]
    table = table8(load_results(root, "fixture", TASKS, runs, SALIENCY, TASKS))
    rows = {row[0]: row for row in table.rows()}
    assert rows[VARIANTS[0]][4] == "–"
    assert rows[VARIANTS[1]][4] != "–"


def test_stage_times_sum_per_kind_and_group():
    from make_fixture import RUNS, SECONDS

    from hypertasr.report.builders import table_stage_times

    r = fixture_results()
    assert r.stage_times["demos@pick_cube"] == (12.5, 11.0)
    rows = {row[0]: row for row in table_stage_times(r).rows()}
    n_runs = sum(map(len, RUNS.values()))
    assert rows["demos"][1] == "2" and rows["demos"][2].value == pytest.approx(25.0 / 60)
    train_wall = sum((SECONDS[v] + 2.0 * s) * 0.04 for v in RUNS for s in RUNS[v])
    assert rows["train"][1] == str(n_runs) and rows["train"][2].value == pytest.approx(train_wall / 60)
    assert rows["**data**"][2].value == pytest.approx((25.0 + 12.0) / 60) and rows["**data**"][5] == "10"
    assert rows["**all stages**"][1] == str(4 + 1 + 2 * n_runs)


def test_rollout_strip_wraps_long_episodes(tmp_path):
    """A 25-keypose failure wraps onto rows of STRIP_COLUMNS frames; the figure's width does not grow
    with the episode's length, so each frame keeps its size at the page's width."""
    from PIL import Image

    from hypertasr.report.figures import STRIP_COLUMNS, rollout_strip

    frame = np.zeros((8, 8, 3), np.uint8)
    short = rollout_strip({"success": np.stack([frame] * 3), "failure": None}, "t", "v", tmp_path / "a.png")
    long = rollout_strip({"success": np.stack([frame] * 4), "failure": np.stack([frame] * 25)}, "t", "v",
                         tmp_path / "b.png")
    (w_short, h_short), (w_long, h_long) = Image.open(short).size, Image.open(long).size
    assert w_long <= 100 * (1.6 * STRIP_COLUMNS + 0.6) + 1  # at most STRIP_COLUMNS frames across
    rows = 1 + math.ceil(25 / STRIP_COLUMNS)  # success on one row, the failure on four
    assert h_long == round(100 * (1.75 * rows + 0.4))
    assert h_short == round(100 * (1.75 * 2 + 0.4))  # one row each, the absent failure included
    assert w_short < w_long


def test_folded_figures_open_under_their_summary(tmp_path):
    """A figure with ``fold`` sits in a <details> block under its summary, on the page and in the
    Markdown; one without stays a plain figure."""
    from hypertasr.report.page import Figure, Section, render_html, render_markdown

    png = tmp_path / "figures" / "a.png"
    png.parent.mkdir()
    png.write_bytes(b"\x89PNG\r\n\x1a\n")
    sec = Section("s", "S", (), (Figure(png, "cap a", fold="pick_cube"), Figure(png, "cap b")))
    page = render_html("t", (), "b", [sec])
    assert page.count("<details>") == 1 and "<summary>pick_cube</summary><figure>" in page
    assert page.count("<figure>") == 2
    md = render_markdown("t", (), "b", [sec], tmp_path)
    assert "<details><summary>pick_cube</summary>\n\n![cap a](figures/a.png)" in md
    assert md.count("</details>") == 1 and "![cap b](figures/a.png)" in md
