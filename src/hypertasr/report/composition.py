"""The dataset-composition table (paper Table 4) of the suite."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from hypertasr.io.jsonfile import read_json
from hypertasr.report.tables import write_table


@dataclass(frozen=True)
class TaskVariations:
    """What the table shows of a task's variations (read from the simulator's task classes by
    the caller: the report never imports the simulator)."""

    variation_type: str
    instructions: tuple[str, ...]
    """Each variation's instruction, in variation order."""


def composition_rows(tasks: Sequence[str], keyposes_root: str | Path,
                     variations: Mapping[str, TaskVariations]) -> list[list[str]]:
    rows = []
    for task in tasks:
        v = variations[task]
        meta = read_json(Path(keyposes_root) / task / "meta.json")
        seen = sorted({e["variation"] for e in meta["episodes"]})
        rows.append([
            task, v.variation_type, str(len(v.instructions)), str(len(seen)), str(meta["num_episodes"]),
            str(meta["num_samples"]), f"{meta['avg_keyframes']:.1f}",
            f"{meta['keyframe_agreement']['f1']:.2f}", f"\u201c{v.instructions[0]}\u201d",
        ])
    return rows


HEADER = ["Task", "Variation type", "# Variations", "# in demos", "Demos", "Samples",
          "Avg. keyframes", "Keyframe F1 vs planner", "Language example"]


def write_dataset_table(tasks: Sequence[str], keyposes_root: str | Path, variations: Mapping[str, TaskVariations],
                        out_dir: str | Path, profile: str = "") -> None:
    rows = composition_rows(tasks, keyposes_root, variations)
    total = sum(int(r[2]) for r in rows)
    caption = (f"Dataset composition of the {len(rows)}-task ManiSkill suite ({total} variations; "
               f"profile {profile}). Keyframe F1: agreement of the heuristic keyframes with the "
               "solver's own planner targets (within 5 frames).")
    write_table(out_dir, "dataset", HEADER, rows, caption=caption, label="tab:dataset")
