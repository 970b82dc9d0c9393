"""The paper's RLBench numbers (paper_numbers.yaml), as reference beside ours."""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import Any

import yaml

PAPER_NUMBERS = Path(__file__).with_name("paper_numbers.yaml")


@cache
def paper_numbers(path: str | Path = PAPER_NUMBERS) -> dict[str, Any]:
    data = yaml.safe_load(Path(path).read_text())
    for name, t in data["tables"].items():
        if "label" not in t or "rows" not in t:
            raise ValueError(f"{path}: table '{name}' needs 'label' and 'rows'")
    return data


def paper_avg(table: str, variant: str) -> float | None:
    """The paper's average success (or length) of ``variant``'s row in ``table``; None without a row."""
    row = paper_numbers()["tables"][table]["rows"].get(variant)
    if row is None:
        return None
    if isinstance(row, list):
        return float(row[0])
    return float(row["avg"])


def paper_std(table: str, variant: str) -> float | None:
    row = paper_numbers()["tables"][table]["rows"].get(variant)
    return float(row[1]) if isinstance(row, list) else None
