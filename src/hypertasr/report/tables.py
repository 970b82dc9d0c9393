"""Render one table as Markdown and as booktabs LaTeX from the same rows."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

_LATEX_ESCAPES = {"&": r"\&", "%": r"\%", "_": r"\_", "#": r"\#", "$": r"\$", "{": r"\{", "}": r"\}"}


def latex_escape(text: str) -> str:
    return "".join(_LATEX_ESCAPES.get(c, c) for c in str(text))


def to_markdown(header: Sequence[str], rows: Sequence[Sequence[str]], caption: str = "") -> str:
    lines = [f"**{caption}**", ""] if caption else []
    lines.append("| " + " | ".join(header) + " |")
    lines.append("|" + "|".join("---" for _ in header) + "|")
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def to_latex(header: Sequence[str], rows: Sequence[Sequence[str]], caption: str = "", label: str = "",
             align: str | None = None, raw: bool = False) -> str:
    """A booktabs ``table`` ready for ``\\input``.  ``raw`` cells are already LaTeX."""
    esc = (lambda c: str(c)) if raw else latex_escape
    align = align or "l" + "c" * (len(header) - 1)
    out = [r"\begin{table}[t]", r"\centering", rf"\begin{{tabular}}{{{align}}}", r"\toprule",
           " & ".join(latex_escape(h) for h in header) + r" \\", r"\midrule"]
    out += [" & ".join(esc(c) for c in r) + r" \\" for r in rows]
    out += [r"\bottomrule", r"\end{tabular}"]
    if caption:
        out.append(rf"\caption{{{latex_escape(caption)}}}")
    if label:
        out.append(rf"\label{{{label}}}")
    out.append(r"\end{table}")
    return "\n".join(out) + "\n"


def write_table(out_dir: str | Path, name: str, header: Sequence[str], rows: Sequence[Sequence[str]],
                caption: str = "", label: str = "") -> None:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / f"{name}.md").write_text(to_markdown(header, rows, caption))
    (out_dir / f"{name}.tex").write_text(to_latex(header, rows, caption, label))
