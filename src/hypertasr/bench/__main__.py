"""`python -m hypertasr.bench [data|stages|all]`."""

from __future__ import annotations

import argparse


def main() -> None:
    p = argparse.ArgumentParser(prog="hypertasr.bench", description=__doc__)
    p.add_argument("what", nargs="?", default="data", choices=["data", "stages", "solvers", "all"],
                   help="data: throughput and recording overhead; stages: timed dvc repro of the data "
                        "stages (toy and default) and the no-op repro; solvers: solver success over "
                        "50 seeds per task")
    p.add_argument("--repeats", type=int, default=3, help="repeats for medians")
    args = p.parse_args()
    from hypertasr.bench import data

    if args.what in ("data", "all"):
        data.bench_throughput(args.repeats)
    if args.what in ("solvers", "all"):
        data.bench_solver_rates()
    if args.what in ("stages", "all"):
        data.bench_stages(args.repeats)


if __name__ == "__main__":
    main()
