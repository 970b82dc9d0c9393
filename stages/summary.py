"""Stage summary@<variant>-<seed>: the small part of one run's outputs the report reads, for git.

Copies, byte for byte, runs/train/<run>/metrics.json and its training curves
(live/plots/metrics/train/*.tsv), runs/eval/<run>/metrics.json and episodes.csv, and
runs/offline/<run>/metrics.json into runs/summary/<run>/ (for run
<report.rollout_variant>-<report.saliency_seed> also the rollout frames,
runs/eval/<run>/rollouts/*/frames.npy), and runs/timing/<run>.json (wall clock) to
runs/timing/train/<run>.json.  Both are committed (cache: false), so the report can be rebuilt
from a commit with `dvc repro --single-item report` on a clone that has no DVC cache.
Reads params `report.rollout_variant` and `report.saliency_seed`.
"""

from hypertasr import stage


def main() -> None:
    args, params, name = stage.load_run(__doc__)
    with stage.timed(f"summary@{name}"):
        from hypertasr.pipeline.summary import run_summary

        run_summary(params, args.variant, args.seed, f"runs/summary/{name}", f"runs/timing/train/{name}.json")


if __name__ == "__main__":
    stage.run(main)
