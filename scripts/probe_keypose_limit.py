"""What per-task keypose limits would cost and save, read from the committed evaluations.

Every evaluated episode may ask for ``eval.max_keyposes`` (25) keyposes, whatever its task. The
demos of a task all take the same few (pick_cube 3, stack_pyramid 12), and a failed episode
usually runs on to the limit or until the executor stops it as stuck, so failures use most of the
evaluation's keyposes. This probe replays the committed ``runs/summary/*/eval/episodes.csv`` under
a per-task limit ``min(max_keyposes, ceil(factor * L_task) + extra)``, where ``L_task`` is the
longest training demo of the task in keyposes (``data/keyposes/<task>``), and prints for each
(factor, extra):

- the successes it would lose: episodes that succeeded after more keyposes than the limit, in
  points of success over all episodes;
- the keyposes the evaluation would still ask for, against what it asked for.

A diagnostic for a protocol decision, not a stage; it plays nothing and reads no eval seed's
observations, only the recorded episode lengths.

    python scripts/probe_keypose_limit.py --factor 1.5 2 --extra 0 2 4
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from hypertasr.config import load_params


def demo_lengths(keyposes_root: Path, tasks: Sequence[str]) -> dict[str, int]:
    """Per task, the keyposes of its longest demo (``keypose_index`` max + 1 over episodes)."""
    out = {}
    for t in tasks:
        folder = keyposes_root / t
        if not (folder / "keypose_index.npy").is_file():
            raise FileNotFoundError(f"{folder}/keypose_index.npy is missing (run dvc repro keyposes@{t})")
        out[t] = int(np.load(folder / "keypose_index.npy").max()) + 1
    return out


def limit_table(episodes: pd.DataFrame, lengths: Mapping[str, int], max_keyposes: int,
                factors: Sequence[float], extras: Sequence[int]) -> pd.DataFrame:
    """One row per (factor, extra): successes lost (count and points) and keyposes kept."""
    missing = sorted(set(episodes["task"]) - set(lengths))
    if missing:
        raise ValueError(f"episodes of tasks with no demo length: {missing}")
    used = episodes["keyposes_used"].to_numpy()
    won = episodes["success"].to_numpy().astype(bool)
    rows = []
    for f in factors:
        for a in extras:
            limit = np.minimum(max_keyposes, episodes["task"].map(
                lambda t, f=f, a=a: math.ceil(f * lengths[t]) + a).to_numpy())
            lost = int((won & (used > limit)).sum())
            kept = int(np.minimum(used, limit).sum())
            rows.append({"factor": f, "extra": a, "successes": int(won.sum()), "lost": lost,
                         "lost_pts": 100.0 * lost / len(episodes), "keyposes": int(used.sum()),
                         "kept": kept, "kept_pct": 100.0 * kept / used.sum()})
    return pd.DataFrame(rows)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    parser.add_argument("--factor", type=float, nargs="+", default=[1.5, 2.0], help="multiples of L_task")
    parser.add_argument("--extra", type=int, nargs="+", default=[0, 2, 4], help="keyposes added to the multiple")
    parser.add_argument("--summaries", type=Path, default=Path("runs/summary"), help="the summary@ outputs")
    args = parser.parse_args(argv)
    if min(args.factor) <= 0 or min(args.extra) < 0:
        parser.error("--factor must be > 0 and --extra >= 0")
    params = load_params("params.yaml")
    files = sorted(args.summaries.glob("*/eval/episodes.csv"))
    if not files:
        parser.error(f"no {args.summaries}/*/eval/episodes.csv (run dvc repro summary)")
    episodes = pd.concat([pd.read_csv(f) for f in files], ignore_index=True)
    lengths = demo_lengths(Path("data/keyposes"), params.tasks)
    print(f"{len(files)} runs, {len(episodes)} episodes; longest demo per task: {lengths}")
    table = limit_table(episodes, lengths, params.eval.max_keyposes, args.factor, args.extra)
    for r in table.itertuples():
        print(f"limit min({params.eval.max_keyposes}, ceil({r.factor:g} L) + {r.extra}): "
              f"loses {r.lost} of {r.successes} successes ({r.lost_pts:.2f} pts); "
              f"keyposes {r.kept} of {r.keyposes} ({r.kept_pct:.0f}%)")


if __name__ == "__main__":
    main()
