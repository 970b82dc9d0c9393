"""Numbers as the paper prints them: percent with one decimal, a +- std subscript, the best in bold.

A cell is a :class:`Cell` (value, optional std, bold flag); each output format renders it:
Markdown ``**81.3** ±0.8``, LaTeX ``\\textbf{81.3}$_{\\pm 0.8}$``, HTML ``<b>81.3</b><sub>±0.8</sub>``.
Fixed formatting (no locale, no repr) keeps the bytes stable.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace


@dataclass(frozen=True)
class Cell:
    value: float | None
    """The number shown (already scaled, e.g. percent); None prints as a dash."""
    std: float | None = None
    bold: bool = False
    digits: int = 1

    def _num(self, x: float) -> str:
        return f"{x:.{self.digits}f}"

    def markdown(self) -> str:
        if self.value is None or math.isnan(self.value):
            return "–"
        v = f"**{self._num(self.value)}**" if self.bold else self._num(self.value)
        return v if self.std is None else f"{v} ±{self._num(self.std)}"

    def latex(self) -> str:
        if self.value is None or math.isnan(self.value):
            return "--"
        v = rf"\textbf{{{self._num(self.value)}}}" if self.bold else self._num(self.value)
        return v if self.std is None else rf"{v}$_{{\pm {self._num(self.std)}}}$"

    def html(self) -> str:
        if self.value is None or math.isnan(self.value):
            return "–"
        v = f"<b>{self._num(self.value)}</b>" if self.bold else self._num(self.value)
        return v if self.std is None else f"{v}<sub>±{self._num(self.std)}</sub>"


_LATEX_ESCAPES = {"&": r"\&", "%": r"\%", "_": r"\_", "#": r"\#", "$": r"\$", "{": r"\{", "}": r"\}"}


def latex_escape(text: str) -> str:
    return "".join(_LATEX_ESCAPES.get(c, c) for c in str(text))


def render(cell: object, fmt: str) -> str:
    """A table cell (Cell or plain text) in ``fmt`` ('markdown', 'latex', 'html')."""
    if isinstance(cell, Cell):
        return getattr(cell, fmt)()
    text = str(cell)
    if fmt == "html":
        return html.escape(text)
    if fmt == "latex":
        return latex_escape(text)
    return text.replace("|", "\\|")


def bold_best(cells: Sequence[Cell], higher_is_better: bool = True) -> list[Cell]:
    """Bold every cell whose shown value equals the best shown value (ties all bold, as printed).

    Nothing is bold where every shown value is the same (say 0.0 for every variant
    on a task nobody solves): there is no best to point at."""
    shown = [None if c.value is None or math.isnan(c.value) else round(c.value, c.digits) for c in cells]
    valid = [s for s in shown if s is not None]
    if len(set(valid)) < 2:
        return list(cells)
    best = max(valid) if higher_is_better else min(valid)
    return [replace(c, bold=s is not None and s == best) for c, s in zip(cells, shown, strict=True)]


def pct(x: float | None) -> float | None:
    return None if x is None else 100.0 * x


def fmt_float(x: float, digits: int = 4) -> float:
    """Round for JSON outputs so that last-bit noise never reaches the bytes."""
    return float(f"{x:.{digits}f}")


def params_m(n: int) -> str:
    return f"{n / 1e6:.2f}M" if n >= 1e5 else f"{n / 1e3:.1f}k"
