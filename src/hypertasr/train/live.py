"""Training curves as dvclive files, with nothing in them but the logged values.

The curves are rewritten from the full logged history (kept in every checkpoint)
rather than appended to, so a resumed run's files are byte-identical to an
uninterrupted run's; no timestamps are written.
"""

from __future__ import annotations

import csv
from pathlib import Path

from dvclive import Live


class IsolatedLive(Live):
    """dvclive's writer without its repository and Studio integration.

    Stock ``Live()`` looks for a DVC repo and, inside a Git repo without
    one, runs ``dvc init`` and stages files in Git; in an empty Git repo it
    crashes.  Its Studio hook may post metrics over the network.  The
    training loop needs none of that: only the metric files, which must
    depend on the logged values alone.
    """

    def _init_dvc(self) -> None:
        self._dvc_file = self._init_dvc_file()

    def _init_studio(self) -> None:
        self._studio_events_to_skip.update({"start", "data", "done"})



def write_live(live_dir: Path, history: list[dict[str, float]]) -> None:
    """(Re)write dvclive curves from the full logged history.

    Rewriting from history (kept in every checkpoint) rather than appending
    makes a resumed run's files byte-identical to an uninterrupted run's.
    """
    live = IsolatedLive(str(live_dir), save_dvc_exp=False, dvcyaml=None, report=None,
                                monitor_system=False)
    for row in history:
        live.step = int(row["step"])
        for k, v in row.items():
            if k != "step":
                live.log_metric(f"train/{k}", v)
    live.end()
    strip_timestamps(live_dir)


def strip_timestamps(live_dir: Path) -> None:
    """Drop any ``timestamp`` column from dvclive .tsv files (dvclive 3 adds one on request)."""
    for tsv in sorted(Path(live_dir).rglob("*.tsv")):
        with open(tsv, newline="") as f:
            rows = list(csv.reader(f, delimiter="\t"))
        if not rows or "timestamp" not in rows[0]:
            continue
        j = rows[0].index("timestamp")
        with open(tsv, "w", newline="") as f:
            csv.writer(f, delimiter="\t", lineterminator="\n").writerows([r[:j] + r[j + 1:] for r in rows])
