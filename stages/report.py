"""Stage report: every table, figure and the paper-vs-ours page under reports/.

Reads only git-tracked outputs: runs/summary/* (each run's train, eval and offline results),
runs/timing/train/* and runs/timing/stages/*, runs/oracle/, runs/saliency/* and
reports/tables/dataset.md; params `profile`, `tasks`, `train_runs`, `report`, and the
`model`, `train`, `variants`, `keyposes`, `eval` values the hyperparameter tables show.
Writes reports/index.html (self-contained), reports/README.md, reports/tables/*.{md,tex},
reports/tables/compute/ (wall-clock: machine-dependent), reports/figures/*.png,
reports/metrics.json and reports/plots/success.csv.
"""

from hypertasr import stage


def main() -> None:
    p = stage.parser(__doc__)
    p.add_argument("--root", default=".", help="folder holding runs/ (default: the repository root)")
    p.add_argument("--out", default="reports", help="output folder")
    args = p.parse_args()
    params = stage.load(args)
    # Imported once params are checked: bad input exits 2 before torch or the simulator loads.
    from hypertasr.pipeline.report import run_report

    run_report(params, args.root, args.out)


if __name__ == "__main__":
    stage.run(main)
