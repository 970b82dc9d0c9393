"""Everything under reports/ from loaded results: tables, figures, metrics, the page.

Pure with respect to its inputs: the same results, hyperparameters and settings give the same
bytes (no time, host or absolute path is written; the commit appears only if passed in).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hypertasr.io import write_json
from hypertasr.models.variants import get_variant
from hypertasr.report import builders as B
from hypertasr.report import figures as F
from hypertasr.report.claims import VERDICTS, check_claims, criteria_text
from hypertasr.report.format import fmt_float
from hypertasr.report.page import Figure, Section, render_html, render_markdown
from hypertasr.report.paper import paper_numbers
from hypertasr.report.power import mean_halfwidth
from hypertasr.report.results import Results
from hypertasr.report.tables import Table, write_report_table

DEVIATIONS = (
    "Benchmark: RLBench/CoppeliaSim becomes ManiSkill3/SAPIEN with our own 10-task language-conditioned "
    "Panda suite; the paper's RLBench numbers are shown as reference only and are never tested against ours.",
    "Language: CLIP text features become frozen MiniLM (all-MiniLM-L6-v2, offline) embeddings (tau).",
    "The frozen SD VAE encoder (psi_t) and the CLIP RN50 backbone become a small VAE and a masked-autoencoder "
    "CNN that the pipeline pretrains itself, then freezes.",
    "Voxel grid, model widths and iteration counts are scaled down by profile (see the hyperparameter tables); "
    "the paper profile restores the paper's values where the hardware allows.",
    "PerAct and Act3D rows are not reproduced; they appear only in the paper's reference column.",
    "Seconds per 1k steps are measured on CPU with one thread (the paper: one GPU).",
)


@dataclass(frozen=True)
class ReportSettings:
    """What the report needs besides results (from params `report`)."""

    saliency_variants: tuple[str, ...] = ()
    saliency_tasks: tuple[str, ...] = ()
    rollout_variant: str = ""
    alpha: float = 0.05
    min_effect: float = 0.05
    equivalence_margin: float = 0.05
    ci_target: float = 0.05
    """The 95% CI half-width the power calculation aims claims at (success rate)."""
    commit: str = ""


def load_saliency(path: Path) -> dict:
    with np.load(path, allow_pickle=False) as z:
        return {"rgb": z["rgb"], "saliency": z["saliency"], "keypose_index": z["keypose_index"],
                "instruction": str(z["instruction"])}


def _load_frames(path: Path | None) -> np.ndarray | None:
    if path is None:
        return None
    return np.load(Path(path) / "frames.npy", allow_pickle=False)


def _nan_none(x: float) -> float | None:
    return None if x != x else fmt_float(x)


def _metrics(r: Results, verdicts) -> dict:
    out: dict = {"profile": r.profile, "variants": {}}
    for v in r.variants:
        if not r.has_eval(v):
            continue
        a, ln = r.run_success(v), r.run_lengths(v)
        out["variants"][v] = {"success": fmt_float(float(a.mean())), "success_ci95": _nan_none(mean_halfwidth(a)),
                              "runs": len(a), "length": fmt_float(float(ln.mean())),
                              "tasks": {t: fmt_float(float(r.task_samples(v, t).mean())) for t in r.tasks}}
    if r.oracle is not None:
        out["oracle"] = {"success": fmt_float(float(np.mean([r.oracle.tasks[t].success_mean for t in r.tasks]))),
                         "tasks": {t: fmt_float(r.oracle.tasks[t].success_mean) for t in r.tasks}}
    if r.offline:
        rho, _, n = B.calibration(r)
        out["offline"] = {"calibration_spearman": _nan_none(rho), "pairs": n,
                          "variants": {v: fmt_float(float(np.mean([r.offline_task(v, t) for t in r.tasks])))
                                       for v in r.variants if r.has_offline(v)}}
    out["claims"] = {v.claim.id: {"verdict": v.verdict, "diff": fmt_float(v.diff), "p": _nan_none(v.p),
                                  "ci95_halfwidth": _nan_none((v.ci[1] - v.ci[0]) / 2),
                                  "runs": [v.n_treatment, v.n_control]} for v in verdicts}
    return out


def _success_csv(r: Results) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["variant", "paradigm", "success", "ci95", "runs"])
    for v in r.variants:
        if r.has_eval(v):
            a = r.run_success(v)
            hw = mean_halfwidth(a)
            w.writerow([v, get_variant(v).paradigm, f"{100 * a.mean():.2f}", "" if hw != hw else f"{100 * hw:.2f}",
                        len(a)])
    if r.oracle is not None:
        w.writerow(["oracle", "-", f"{100 * np.mean([r.oracle.tasks[t].success_mean for t in r.tasks]):.2f}", "", ""])
    return buf.getvalue()


def _without_timing(t: Table) -> Table:
    keep = [i for i, h in enumerate(t.header) if "s / 1k" not in h]
    groups = tuple((g, tuple(tuple(row[i] for i in keep) for row in rows)) for g, rows in t.groups)
    return Table(t.name, t.caption, tuple(t.header[i] for i in keep), groups, t.label,
                 "Parameters include the frozen backbone. Seconds per 1k steps are wall-clock and "
                 "machine-dependent, so they live only in tables/compute/table8_compute.md (and .tex), "
                 "outside this page, whose bytes stay reproducible.")


def build_report(r: Results, hyper: Mapping[str, Mapping[str, str]], s: ReportSettings, out_dir: str | Path,
                 dataset_md: str | None = None) -> list[Path]:
    """Write every table, figure, metrics file and the page under ``out_dir``; returns the files."""
    out = Path(out_dir)
    figs, tabs = out / "figures", out / "tables"
    written: list[Path] = []
    verdicts = check_claims(r, s.alpha, s.min_effect, s.equivalence_margin, s.ci_target)

    t1, t3 = B.table1(r), B.table3(r)
    t_abl = [B.table_ablation_tasks(r, p) for p in ("voxel", "pointcloud") if B._paradigm_variants(r, p)]
    t11, t8 = B.table11(r), B.table8(r)
    t_hyp = [B.table_hyper(hyper, p) for p in ("voxel", "pointcloud") if p in hyper]
    t_claims, t_var, t_fail = B.table_claims(verdicts), B.table_variants(r), B.table_failures(r)
    ev = next(iter(r.evals.values()))
    t_power = B.table_power(verdicts, s.ci_target, s.alpha, ev.episodes_per_task, len(ev.eval_seeds))
    t_off = [B.table_offline(r)] if r.offline else []
    for t in (t1, t3, *t_abl, t11, *t_hyp, t_claims, t_power, t_var, t_fail, *t_off):
        written += write_report_table(tabs, t)
    written += write_report_table(tabs / "compute", t8)
    if r.stage_times:
        written += write_report_table(tabs / "compute", B.table_stage_times(r))

    f_bars = F.success_bars(r, figs / "success_bars.png")
    f_curves = F.training_curves(r, figs / "training_curves.png")
    written += [f_bars, f_curves]
    sal_figs: list[Figure] = []
    if r.saliency:
        maps = {k: load_saliency(p) for k, p in sorted(r.saliency.items())}
        by_paradigm = {p: [v for v in s.saliency_variants if get_variant(v).paradigm == p] for p in B.PARADIGMS}
        order = [v for p in B.PARADIGMS for v in by_paradigm[p]]
        written.append(F.saliency_compare(maps, order, s.saliency_tasks, figs / "attention_compare.png"))
        sal_figs.append(Figure(written[-1], "Attention maps (Figure 3 analogue): |∂ representation / ∂ RGB| at "
                               "the first keypose, baseline next to HyperTASR, both paradigms."))
        for p in B.PARADIGMS:
            if len(by_paradigm[p]) >= 1:
                t = s.saliency_tasks[-1]
                written.append(F.saliency_keyposes(maps, by_paradigm[p], t, figs / f"attention_keyposes_{p}.png"))
                sal_figs.append(Figure(written[-1], f"Attention across the keyposes of one {t} episode, "
                                       f"{B.PARADIGM_TITLES[p]}: how the focus shifts as the task progresses."))
    roll_figs = []
    if s.rollout_variant and r.has_eval(s.rollout_variant):
        for t in r.tasks:
            frames = {k: _load_frames(r.rollouts.get((s.rollout_variant, t, k))) for k in ("success", "failure")}
            written.append(F.rollout_strip(frames, t, s.rollout_variant, figs / f"rollout_{t}.png"))
            roll_figs.append(Figure(written[-1], f"{t}: RGB at the keyposes of one successful and one failed "
                                    f"episode ({s.rollout_variant}).", fold=t))

    (out / "plots").mkdir(parents=True, exist_ok=True)
    (out / "plots" / "success.csv").write_text(_success_csv(r))
    write_json(out / "metrics.json", _metrics(r, verdicts))
    written += [out / "plots" / "success.csv", out / "metrics.json"]

    counts = {k: sum(v.verdict == k for v in verdicts) for k in VERDICTS}
    bench = paper_numbers()["benchmark"]
    title = "HyperTASR on ManiSkill3: reproduction report"
    subtitle = (f"Profile **{r.profile}** · tasks: {len(r.tasks)} · variants: {len(r.variants)} · training runs: "
                f"{sum(map(len, r.seeds.values()))}",
                f"Commit: `{s.commit}`" if s.commit else
                "Commit: not pinned (the page holds no commit so that its bytes stay reproducible; "
                "`git log -1 -- reports/` names the commit that holds it, and "
                "`dvc exp run -S report.commit=$(git rev-parse HEAD)` writes one in).")
    banner = (f"Numbers are ours, on ManiSkill3/SAPIEN. Columns marked “paper” are the paper's numbers on a "
              f"**different benchmark** ({bench}), shown as reference only. Claims: "
              + ", ".join(f"{counts[k]} {k}" for k in VERDICTS) + ".")
    if r.profile == "toy":
        banner += " This is the **toy** profile (CI sizes): the numbers check the pipeline, not the method."
    sections = [
        Section("claims", "Claims", (criteria_text(s.alpha, s.min_effect, s.equivalence_margin),
                                     "The power calculation below splits the spread of the training runs into "
                                     "what more eval episodes would remove and what only more runs average out, "
                                     f"and projects the runs per variant that give a 95% CI half-width of at "
                                     f"most {100 * s.ci_target:.0f} points."), (t_claims, t_power)),
        Section("main", "Main results (Table 1)", (), (t1, Figure(f_bars, "Success per task and on average, every "
                                                                     "variant; error bars: per task, std over "
                                                                     "eval seeds; average, 95% CI over training "
                                                                     "runs; black marks: the oracle."))),
        Section("ablation", "Ablations (Tables 3, 9, 10)", (), (t3, *t_abl)),
        *[Section("offline", "Offline keypose metric", (
            "Each trained policy predicts the next keypose of every sample of the held-out validation demos "
            "(their own seeds, disjoint from the training demos and the eval episodes) from the sample's "
            "observation; a hit is within `offline.hit_cm_gripper_change` where the gripper opens or closes "
            "(`offline.hit_cm` elsewhere) and `offline.hit_deg`, with the right gripper state; open-loop demo "
            "success counts the validation demos whose every keypose is a hit. The calibration says how far the offline "
            "hit rate, the cheap signal to develop against, predicts closed-loop success.",), tuple(t_off))
          for _ in t_off[:1]],
        Section("attention", "Attention maps (Figure 3)", (
            "Saliency = |∂ ‖z*‖² / ∂ RGB| summed over colour channels, where z* is the scene representation "
            "the policy acts on (z*_t after HyperTASR, z_t for baselines); each map is scaled by its own 99th "
            "percentile.",), tuple(sal_figs)),
        Section("length", "Episode length (Table 11)", (), (t11,)),
        Section("rollouts", "Rollouts", ((f"One successful and one failed episode per task of {s.rollout_variant} "
                                          "(params `report.rollout_variant`); open a task to see its strip."),)
                if roll_figs else (), tuple(roll_figs)),
        Section("training", "Training curves", ("Also declared as DVC plots: `dvc plots show`.",),
                (Figure(f_curves, "Total training loss against step."),)),
        Section("compute", "Compute cost (Table 8)", (
            "Measured stage times and the budget they are held to: `tables/compute/stage_times.md` "
            "(wall clock, machine-dependent, so outside this page).",), (_without_timing(t8),)),
        Section("hyper", "Hyperparameters (Tables 6, 7)", ("Rendered from the params this report was built "
                                                           "with.",), tuple(t_hyp)),
        Section("dataset", "Dataset (Table 4)", ("Written by the `dataset` stage: `reports/tables/dataset.md`.",),
                (dataset_md,) if dataset_md else ()),
        Section("variants", "Variants and failures", (), (t_var, t_fail)),
        Section("deviations", "Deviations from the paper", (), (), DEVIATIONS),
        Section("regenerate", "Regenerate", (
            "Every table is written by the `report` stage from the upstream outputs: `dvc repro report` "
            "(after `source .venv/bin/activate`). Tables are in `reports/tables/<name>.md` and `.tex` "
            "(booktabs, ready for `\\input`); figures in `reports/figures/`. `dvc metrics show` reads "
            "`reports/metrics.json`.",)),
    ]
    html_path, md_path = out / "index.html", out / "README.md"
    html_path.write_text(render_html(title, subtitle, banner, sections))
    md_path.write_text(render_markdown(title, subtitle, banner, sections, out))
    return [*written, html_path, md_path]
