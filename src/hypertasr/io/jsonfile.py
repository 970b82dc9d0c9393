"""The one JSON format of every output: sorted keys, two-space indent, trailing newline.

Same data, same bytes: numpy scalars and arrays become plain numbers and lists,
and files are written atomically.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from hypertasr.io.atomic import atomic_write_text


def _default(o: Any):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def dumps_json(data: Any) -> str:
    """``data`` as the project's JSON text."""
    return json.dumps(data, indent=2, sort_keys=True, default=_default) + "\n"


def write_json(path: str | Path, data: Any) -> None:
    """Write ``data`` to ``path`` as the project's JSON, atomically."""
    atomic_write_text(path, dumps_json(data))


def read_json(path: str | Path) -> Any:
    return json.loads(Path(path).read_text())
