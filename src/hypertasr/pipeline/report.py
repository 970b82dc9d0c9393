"""Body of the ``report`` stage: read every upstream output, write reports/."""

from __future__ import annotations

from pathlib import Path

from hypertasr.config.params import Params
from hypertasr.eval.interface import STUCK
from hypertasr.report.assemble import ReportSettings, build_report
from hypertasr.report.hyperparameters import hyperparameters
from hypertasr.report.results import load_results


def run_report(params: Params, root: str | Path = ".", out_dir: str | Path = "reports") -> list[Path]:
    c = params.report
    results = load_results(root, params.profile, params.tasks, params.train_runs.pairs,
                           c.saliency_variants, c.saliency_tasks, stuck=(STUCK, params.eval.max_keyposes))
    settings = ReportSettings(saliency_variants=c.saliency_variants, saliency_tasks=c.saliency_tasks,
                              rollout_variant=c.rollout_variant, alpha=c.alpha, min_effect=c.min_effect,
                              equivalence_margin=c.equivalence_margin, ci_target=c.claim_ci_target,
                              commit=c.commit)
    dataset_md = Path(out_dir) / "tables" / "dataset.md"
    return build_report(results, hyperparameters(params), settings, out_dir,
                        dataset_md.read_text() if dataset_md.is_file() else None)
