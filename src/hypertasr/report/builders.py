"""The paper's tables, built from :class:`~hypertasr.report.results.Results` (paper numbering).

Which rows a table holds follows from the variants' spec fields (paradigm, awareness,
condition, generated parameters, distillation), never from their names.  Success is shown in
percent.  A variant's average is the mean over its training runs (each run: the mean over its eval
seeds and the tasks), ± the 95% CI half-width over runs (none with one run); a per-task cell is
the mean ± std over the eval seeds, pooled over runs (sample std, ddof=1; 0 with one replicate).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from scipy.stats import rankdata, spearmanr

from hypertasr.models.variants import VariantSpec, get_variant
from hypertasr.report.format import Cell, bold_best, params_m, pct
from hypertasr.report.paper import paper_avg, paper_numbers, paper_std
from hypertasr.report.power import mean_halfwidth
from hypertasr.report.results import Results
from hypertasr.report.tables import Table

PARADIGM_TITLES = {"voxel": "Voxel paradigm (GNFactor)", "pointcloud": "Point-cloud paradigm (3D Diffuser Actor)"}
PARADIGMS = ("voxel", "pointcloud")


def std(x: np.ndarray) -> float:
    return float(np.std(x, ddof=1)) if len(x) > 1 else 0.0


def is_main_hypertasr(s: VariantSpec) -> bool:
    """HyperTASR as the paper proposes it: hypernet on (tau, psi), generates theta only, no distillation."""
    return (s.awareness == "hypernet" and set(s.condition) == {"tau", "psi"} and not s.generate_decoder
            and not s.distillation)


def ablation_order(s: VariantSpec) -> int:
    """Baseline first, the proposed HyperTASR last, ablations between (the paper's row order)."""
    if s.awareness == "none":
        return 0
    if is_main_hypertasr(s):
        return 3
    return 1 if s.awareness == "cross_attention" else 2


def _paradigm_variants(r: Results, paradigm: str) -> list[str]:
    vs = [v for v in r.variants if get_variant(v).paradigm == paradigm and r.has_eval(v)]
    return sorted(vs, key=lambda v: (ablation_order(get_variant(v)), r.variants.index(v)))


def main_variants(r: Results) -> list[str]:
    """Table 1 rows: the baselines, then each with HyperTASR."""
    base = [v for v in r.variants if get_variant(v).awareness == "none" and r.has_eval(v)]
    ours = [v for v in r.variants if is_main_hypertasr(get_variant(v)) and r.has_eval(v)]
    key = {p: i for i, p in enumerate(PARADIGMS)}
    return (sorted(base, key=lambda v: key[get_variant(v).paradigm])
            + sorted(ours, key=lambda v: key[get_variant(v).paradigm]))


def _task_cell(r: Results, v: str, t: str) -> Cell:
    x = r.task_samples(v, t)
    return Cell(pct(float(x.mean())), pct(std(x)))


def _avg_cell(r: Results, v: str) -> Cell:
    x = r.run_success(v)
    hw = mean_halfwidth(x)
    return Cell(pct(float(x.mean())), None if hw != hw else pct(hw))


def _oracle_task_cell(r: Results, t: str) -> Cell:
    x = np.array(r.oracle.tasks[t].success_per_seed)
    return Cell(pct(float(x.mean())), pct(std(x)))


def _oracle_avg_cell(r: Results) -> Cell:
    x = np.mean([r.oracle.tasks[t].success_per_seed for t in r.tasks], axis=0)
    return Cell(pct(float(x.mean())), pct(std(x)))


def _bold_columns(rows: list[list[object]], cols: Sequence[int], higher: bool = True) -> None:
    for c in cols:
        cells = bold_best([row[c] for row in rows], higher)
        for row, cell in zip(rows, cells, strict=True):
            row[c] = cell


def _paper_cell(table: str, v: str, digits: int = 1) -> Cell:
    return Cell(paper_avg(table, v), digits=digits)


def average_ranks(r: Results, variants: Sequence[str]) -> dict[str, float]:
    """Mean over tasks of each variant's rank by mean success (1 = best; ties share the mean rank)."""
    ranks = np.array([rankdata([-r.task_samples(v, t).mean() for v in variants]) for t in r.tasks])
    return {v: float(ranks[:, i].mean()) for i, v in enumerate(variants)}


def table1(r: Results) -> Table:
    vs = main_variants(r)
    ranks = average_ranks(r, vs)
    rows = [[v, str(len(r.seeds[v])), _avg_cell(r, v), Cell(ranks[v]), *(_task_cell(r, v, t) for t in r.tasks),
             _paper_cell("table1", v)] for v in vs]
    _bold_columns(rows, range(2, 4 + len(r.tasks)))
    _bold_columns(rows, [3], higher=False)
    groups = [("", tuple(map(tuple, rows)))]
    if r.oracle is not None:
        groups.append(("Reference: ground-truth keyposes through the same executor", (
            ("oracle", "–", _oracle_avg_cell(r), "–", *(_oracle_task_cell(r, t) for t in r.tasks), "–"),)))
    return Table("table1_success", "Table 1 analogue: success rate (%) per task",
                 ("Variant", "Runs", "Avg. success ↑", "Avg. rank ↓", *r.tasks, "RLBench avg. (paper)"),
                 tuple(groups),
                 label="tab:ours_main",
                 note=_replicates(r) + " Last column: the paper's Table 1 on RLBench, a different benchmark "
                 "(reference only). The oracle is not ranked.")


def table3(r: Results) -> Table:
    groups = []
    for p in ("pointcloud", "voxel"):
        vs = _paradigm_variants(r, p)
        if not vs:
            continue
        rows = [[v, get_variant(v).paper_row, str(len(r.seeds[v])), _avg_cell(r, v),
                 Cell(paper_avg("table3", v), paper_std("table3", v), digits=2)] for v in vs]
        _bold_columns(rows, [3])
        groups.append((PARADIGM_TITLES[p], tuple(map(tuple, rows))))
    return Table("table3_ablation", "Table 3 analogue: ablation summary, average success rate (%)",
                 ("Variant", "Paper row", "Runs", "Ours", "RLBench (paper)"), tuple(groups), label="tab:ours_ablation",
                 note=_replicates(r) + " RLBench column: the paper's Table 3 (a different benchmark).")


def table_ablation_tasks(r: Results, paradigm: str) -> Table:
    num, paper_table = ("9", "table9") if paradigm == "voxel" else ("10", "table10")
    vs = _paradigm_variants(r, paradigm)
    rows = [[v, _avg_cell(r, v), *(_task_cell(r, v, t) for t in r.tasks), _paper_cell(paper_table, v)]
            for v in vs]
    _bold_columns(rows, range(1, 2 + len(r.tasks)))
    return Table(f"table{num}_ablation_{paradigm}",
                 f"Table {num} analogue: per-task ablations, {PARADIGM_TITLES[paradigm]}, success rate (%)",
                 ("Variant", "Avg. success", *r.tasks, "RLBench avg. (paper)"), (("", tuple(map(tuple, rows))),),
                 label=f"tab:ours_ablation_{paradigm}", note=_replicates(r))


def table11(r: Results) -> Table:
    groups = []
    for p in PARADIGMS:
        vs = _paradigm_variants(r, p)
        if not vs:
            continue
        rows = []
        for v in vs:
            cells = [Cell(float(r.task_lengths(v, t).mean()), std(r.task_lengths(v, t))) for t in r.tasks]
            a = r.run_lengths(v)
            hw = mean_halfwidth(a)
            rows.append([v, Cell(float(a.mean()), None if hw != hw else hw), *cells, _paper_cell("table11", v)])
        _bold_columns(rows, range(1, 2 + len(r.tasks)), higher=False)
        groups.append((PARADIGM_TITLES[p], tuple(map(tuple, rows))))
    if r.oracle is not None:
        o = [Cell(r.oracle.tasks[t].length_mean) for t in r.tasks]
        groups.append(("Reference", (("oracle", Cell(float(np.mean([c.value for c in o]))), *o, "–"),)))
    return Table("table11_length", "Table 11 analogue: episode length (keyposes, all episodes), mean ± std",
                 ("Variant", "Avg. length ↓", *r.tasks, "RLBench avg. (paper)"), tuple(groups),
                 label="tab:ours_length",
                 note="Failed episodes count with the keyposes they used (up to the keypose limit); one the executor "
                      "ended early as stuck counts as the full limit. " + _replicates(r))


def table8(r: Results) -> Table:
    """Compute cost.  The seconds come from runs/timing (wall clock): these bytes are machine-dependent."""
    rows = []
    for v in r.variants:
        tr = [r.train[k] for k in r.runs(v)]
        secs = np.array([r.timing[k] for k in r.runs(v) if r.timing[k] is not None])
        paper = paper_numbers()["tables"]["table8"]["rows"].get(v, {})
        rows.append((v, get_variant(v).paradigm, params_m(tr[0].parameters), params_m(tr[0].trainable_parameters),
                     Cell(float(secs.mean()), digits=1) if secs.size else "–",
                     f"{paper['parameters_m']:.2f}M" if paper else "–",
                     Cell(paper.get("s_per_1k_steps")) if paper else "–"))
    return Table("table8_compute", "Table 8 analogue: computation cost", (
        "Variant", "Paradigm", "Parameters", "Trainable", "s / 1k steps (this CPU)", "Params (paper)",
        "s / 1k steps (paper, GPU)"), (("", tuple(rows)),), label="tab:ours_compute",
        note="Seconds per 1k training steps are wall-clock measurements on the machine that ran the "
        "pipeline (runs/timing/), 1 thread; they change from machine to machine (– : the run resumed "
        "from its final checkpoint and timed no steps). Parameters include "
        "the frozen backbone.")


STAGE_GROUPS = (
    ("data", ("demos", "keyposes", "val_demos", "val_keyposes", "dataset", "language"), 10),
    ("training", ("progress_encoder", "backbone", "train"), 180),
    ("evaluation", ("oracle", "eval", "offline", "saliency"), 90),
)
"""Budget groups of the stage-time table: (group, stage kinds, minutes the default profile may take
on the 2-core machine); the whole DAG's budget is their sum, 280 of the issue's 5 h."""
TOTAL_BUDGET_MIN = 300


def table_stage_times(r: Results) -> Table:
    """Measured stage times (runs/timing/stages/) per stage kind and budget group, against the
    default profile's budgets.  Wall clock of one stage after another: machine-dependent bytes."""
    kinds: dict[str, list[tuple[float, float]]] = {}
    for name, t in r.stage_times.items():
        kinds.setdefault(name.split("@")[0], []).append(t)
    groups, total = [], [0.0, 0.0, 0]
    for group, members, budget in STAGE_GROUPS:
        rows, wall, cpu, n = [], 0.0, 0.0, 0
        for k in members:
            if k not in kinds:
                continue
            w, c = sum(x[0] for x in kinds[k]), sum(x[1] for x in kinds[k])
            rows.append((k, str(len(kinds[k])), Cell(w / 60), Cell(c / 60), Cell(max(x[0] for x in kinds[k]) / 60), "–"))
            wall, cpu, n = wall + w, cpu + c, n + len(kinds[k])
        if rows:
            rows.append((f"**{group}**", str(n), Cell(wall / 60), Cell(cpu / 60), "–", f"{budget}"))
            groups.append((group, tuple(rows)))
            total = [total[0] + wall, total[1] + cpu, total[2] + n]
    groups.append(("", (("**all stages**", str(total[2]), Cell(total[0] / 60), Cell(total[1] / 60), "–",
                          f"{TOTAL_BUDGET_MIN}"),)))
    return Table("stage_times", "Measured stage times (minutes)",
                 ("Stage", "Stages run", "Wall (sum)", "CPU (sum)", "Longest stage", "Budget (default profile)"),
                 tuple(groups), label="tab:ours_stage_times",
                 note="Wall and CPU seconds each stage recorded (runs/timing/stages/; CPU includes finished "
                 "child processes such as eval workers), summed as if the stages ran one after another; a stage "
                 "restored from the run-cache shows the time of the run that made it. The report stage itself is "
                 "not timed. Budgets: the default profile on a 2-core machine. Machine-dependent.")


def table_hyper(hyper: Mapping[str, Mapping[str, str]], paradigm: str) -> Table:
    """Tables 6 (voxel) and 7 (pointcloud): the params actually used beside the paper's."""
    num, paper_table = ("6", "table6") if paradigm == "voxel" else ("7", "table7")
    paper = paper_numbers()["tables"][paper_table]["rows"]
    ours = hyper[paradigm]
    rows = tuple((k, str(ours[k]), str(paper.get(k, "–"))) for k in ours)
    return Table(f"table{num}_hyper_{paradigm}", f"Table {num} analogue: hyperparameters, {PARADIGM_TITLES[paradigm]}",
                 ("Hyperparameter", "Ours (params.yaml)", "Paper"), (("", rows),), label=f"tab:ours_hyper_{paradigm}")


def table_variants(r: Results) -> Table:
    rows = []
    for v in r.variants:
        s = get_variant(v)
        rows.append((v, s.paradigm, s.awareness, "+".join(s.condition) or "–",
                     "θ, ω" if s.generate_decoder else ("θ" if s.awareness == "hypernet" else "–"),
                     "yes" if s.distillation else "no", s.paper_row))
    return Table("variants", "Variants (one registry: src/hypertasr/models/variants.py)",
                 ("Variant", "Paradigm", "Task awareness", "Condition", "Generated", "Distillation", "Paper row"),
                 (("", tuple(rows)),), label="tab:ours_variants")


def table_failures(r: Results) -> Table:
    reasons = sorted({k for ev in r.evals.values() for t in ev.tasks.values() for k in t.failures}
                     | ({k for t in r.oracle.tasks.values() for k in t.failures} if r.oracle else set()))
    rows = []
    for v in [*r.variants, *(["oracle"] if r.oracle else [])]:
        evs = [r.oracle] if v == "oracle" else [r.evals[k] for k in r.runs(v) if k in r.evals]
        if not evs:
            continue
        total = sum(t.episodes for ev in evs for t in ev.tasks.values())
        counts = [sum(t.failures.get(k, 0) for ev in evs for t in ev.tasks.values()) for k in reasons]
        rows.append((v, str(total), *(str(c) for c in counts)))
    return Table("failures", "Failure reasons (episodes, summed over tasks and seeds)",
                 ("Variant", "Episodes", *reasons), (("", tuple(rows)),), label="tab:ours_failures")


def calibration(r: Results) -> tuple[float, float, int]:
    """(Spearman rho, two-sided p, n pairs) between the offline hit rate and closed-loop success
    over every (variant, task) pair, each averaged over train seeds (and eval seeds); NaN when
    either side is constant."""
    vs = [v for v in r.variants if r.has_eval(v) and r.has_offline(v)]
    hit = [r.offline_task(v, t) for v in vs for t in r.tasks]
    succ = [float(r.task_samples(v, t).mean()) for v in vs for t in r.tasks]
    if len(hit) < 3 or len(set(hit)) < 2 or len(set(succ)) < 2:
        return float("nan"), float("nan"), len(hit)
    rho, p = spearmanr(hit, succ)
    return float(rho), float(p), len(hit)


def table_offline(r: Results) -> Table:
    """The offline keypose metric per variant: hit rate per task and its mean, open-loop demo
    success, gripper accuracy, no-op rate and median errors (task means of each; train-seed means)."""
    rows = []
    for v in r.variants:
        if not r.has_offline(v):
            continue

        def mean(key: str, v: str = v) -> float:
            return float(np.mean([r.offline_task(v, t, key) for t in r.tasks]))

        rows.append([v, Cell(pct(mean("hit_rate"))), *(Cell(pct(r.offline_task(v, t))) for t in r.tasks),
                     Cell(pct(mean("open_loop_success"))), Cell(pct(mean("gripper_accuracy"))),
                     Cell(pct(mean("noop_rate"))), Cell(mean("pos_err_cm_median"), digits=2),
                     Cell(mean("rot_err_deg_median"), digits=1)])
    n = len(r.tasks)
    _bold_columns(rows, range(1, n + 4))  # rates: higher is better
    _bold_columns(rows, range(n + 4, n + 7), higher=False)  # no-op rate and errors: lower is better
    rho, p, n = calibration(r)
    cal = ("calibration not computable (constant or too few pairs)" if rho != rho else
           f"Spearman ρ = {rho:.2f} (p = {p:.3f}) between offline hit rate and closed-loop success over "
           f"{n} (variant, task) pairs")
    return Table("offline", "Offline keypose metric on the held-out validation demos",
                 ("Variant", "Hit (avg)", *r.tasks, "Open-loop demo", "Gripper", "No-op", "Pos. err. (cm)",
                  "Rot. err. (°)"), (("", tuple(tuple(row) for row in rows)),), label="tab:ours_offline",
                 note=f"Rates in %, means over train seeds; errors are per-task medians, averaged. {cal}.")


def _replicates(r: Results) -> str:
    ev = next(iter(r.evals.values()))
    runs = sorted({len(s) for s in r.seeds.values()})
    return (f"Avg.: the mean over a variant's training runs ({' or '.join(map(str, runs))} per variant), ± its "
            f"95% CI half-width over runs (none with one run). Per task: mean ± std over "
            f"{len(ev.eval_seeds)} eval seeds per run, pooled over runs; {ev.episodes_per_task} episodes per task "
            f"and eval seed.")


def table_claims(verdicts) -> Table:
    rows = []
    for v in verdicts:
        c = v.claim
        unit = 100.0 if c.metric == "success" else 1.0
        u = " pts" if c.metric == "success" else " kp"
        known = v.ci[0] == v.ci[0]
        rows.append((c.id, c.text, f"{c.treatment} vs {c.control}", f"{_signed(unit * v.diff)}{u}",
                     f"[{_signed(unit * v.ci[0])}, {_signed(unit * v.ci[1])}]" if known else "–",
                     f"{unit * (v.ci[1] - v.ci[0]) / 2:.1f}" if known else "–",
                     "–" if v.hedges_g != v.hedges_g else _signed(v.hedges_g, 2),
                     "–" if v.p != v.p else f"{v.p:.3f}", f"{v.n_treatment}/{v.n_control}", v.verdict,
                     "–" if v.paper_diff is None else _signed(v.paper_diff)))
    opposite = " ".join(_contradiction(v) for v in verdicts if v.verdict == "contradicted")
    return Table("claims", "The paper's claims checked against our results",
                 ("#", "Claim", "Comparison", "Δ (ours)", "95% CI", "± (half-width)", "Hedges g", "p", "n runs",
                  "Verdict", "Δ RLBench (paper)"), (("", tuple(rows)),), label="tab:ours_claims",
                 note="Δ = treatment − control (success in points, length in keyposes), over training runs "
                 "(n runs: treatment/control). p: the one-sided Welch test for the claimed direction (TOST for "
                 "claim 6). Δ RLBench: the same difference in the paper's numbers (a different benchmark)."
                 + (f" {opposite}" if opposite else ""))


def _contradiction(v) -> str:
    """A contradicted claim in plain words: what the data show instead."""
    c = v.claim
    unit = 100.0 if c.metric == "success" else 1.0
    if c.metric == "success":
        what = f"success is {abs(unit * v.diff):.1f} points {'lower' if v.diff < 0 else 'higher'}"
    else:
        what = f"episodes are {abs(v.diff):.1f} keyposes {'shorter' if v.diff < 0 else 'longer'}"
    return (f"Claim {c.id} is contradicted: {c.treatment}'s {what} than {c.control}'s "
            f"(95% CI [{_signed(unit * v.ci[0])}, {_signed(unit * v.ci[1])}]).")


def table_power(verdicts, target: float, alpha: float, episodes_per_task: int, eval_seeds: int) -> Table:
    """The power calculation of the success claims: the between-run spread split into training and
    eval-episode noise, the half-width now, the runs per arm that reach ``target``, and the
    projected half-width for other numbers of runs and episodes."""
    rows = []
    factors = (1, 4)
    ns = (3, 5, 10)
    for v in verdicts:
        pw = v.power
        if pw is None:
            continue
        t, c = pw.treatment, pw.control

        def sd(x: float) -> str:
            return "–" if x != x else f"{100 * np.sqrt(x):.1f}"

        known = t.var == t.var and c.var == c.var

        def runs(n: int | None, known: bool = known) -> str:
            return "–" if not known else (f"{n}" if n is not None else "> 1000")

        proj = [pw.projected(n, f) for f in factors for n in ns]
        rows.append((v.claim.id, f"{t.n}/{c.n}", f"{sd(t.var)} / {sd(c.var)}", f"{sd(t.eval_var)} / {sd(c.eval_var)}",
                     f"{sd(t.train_var)} / {sd(c.train_var)}",
                     "–" if pw.half_width != pw.half_width else f"{100 * pw.half_width:.1f}",
                     runs(pw.runs_needed), runs(pw.runs_needed_no_eval_noise),
                     *("–" if x != x else f"{100 * x:.1f}" for x in proj),
                     "–" if pw.power_paper != pw.power_paper else f"{100 * pw.power_paper:.0f}%"))
    cols = tuple(f"± at {n} runs, {f * episodes_per_task} ep." for f in factors for n in ns)
    return Table("power", f"Power calculation of the success claims (target: 95% CI half-width ≤ "
                 f"{100 * target:.0f} points)",
                 ("#", "n runs", "SD of runs (pts)", "of which eval noise", "of which training",
                  "± now", "runs/arm for target", "… with ∞ episodes", *cols, "power vs paper Δ"),
                 (("", tuple(rows)),), label="tab:ours_power",
                 note=f"Per arm (treatment / control). SD of runs: the spread of the runs' average success; eval "
                 f"noise: its binomial part, from each run's per-task success over {episodes_per_task} episodes × "
                 f"{eval_seeds} eval seeds per task, which more episodes shrink; training: the rest (seed, "
                 f"initialisation, data order), which only more runs average out. '… with ∞ episodes' is the "
                 f"floor more episodes cannot lower. ± at n runs, e episodes: the projected half-width with e "
                 f"episodes per (task, eval seed). Power: of the one-sided Welch test at α = {alpha} to detect "
                 f"the paper's RLBench difference with the current runs. – : needs ≥ 2 runs per arm.")


def _signed(x: float, digits: int = 1) -> str:
    """'+1.5', '-0.3'; never '-0.0' (a rounding artefact would change bytes without meaning)."""
    text = f"{x:+.{digits}f}"
    return "+" + text[1:] if float(text) == 0 else text
