"""The dataset-composition table (paper Table 4) of the suite."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from hypertasr.io import read_json
from hypertasr.report.tables import write_table
from hypertasr.sim.registry import env_class


def composition_rows(tasks: Sequence[str], keyposes_root: str | Path) -> list[list[str]]:
    rows = []
    for task in tasks:
        cls = env_class(task)
        meta = read_json(Path(keyposes_root) / task / "meta.json")
        variations = cls.variations()
        seen = sorted({e["variation"] for e in meta["episodes"]})
        rows.append([
            task, cls.VARIATION_TYPE, str(len(variations)), str(len(seen)), str(meta["num_episodes"]),
            str(meta["num_samples"]), f"{meta['avg_keyframes']:.1f}",
            f"{meta['keyframe_agreement']['f1']:.2f}", f"\u201c{variations[0].instruction}\u201d",
        ])
    return rows


HEADER = ["Task", "Variation type", "# Variations", "# in demos", "Demos", "Samples",
          "Avg. keyframes", "Keyframe F1 vs planner", "Language example"]


def write_dataset_table(tasks: Sequence[str], keyposes_root: str | Path, out_dir: str | Path,
                        profile: str = "") -> None:
    rows = composition_rows(tasks, keyposes_root)
    total = sum(int(r[2]) for r in rows)
    caption = (f"Dataset composition of the {len(rows)}-task ManiSkill suite ({total} variations; "
               f"profile {profile}). Keyframe F1: agreement of the heuristic keyframes with the "
               "solver's own planner targets (within 5 frames).")
    write_table(out_dir, "dataset", HEADER, rows, caption=caption, label="tab:dataset")
