"""Stage dataset: the dataset-composition table (paper Table 4) over every task.

Reads data/keyposes/<task>/meta.json for each task in params `tasks`; writes
reports/tables/dataset.md and reports/tables/dataset.tex.
"""

from hypertasr import stage


def main() -> None:
    p = stage.parser(__doc__)
    p.add_argument("--keyposes", default="data/keyposes", help="keyposes root folder")
    p.add_argument("--out", default="reports/tables", help="output folder")
    args = p.parse_args()
    params = stage.load(args)
    with stage.timed("dataset"):
        # Imported once params are checked: bad input exits 2 before torch or the simulator loads.
        from hypertasr.pipeline.dataset import run_dataset

        run_dataset(params, args.keyposes, args.out)


if __name__ == "__main__":
    stage.run(main)
