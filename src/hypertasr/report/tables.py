"""Render one table as Markdown and as booktabs LaTeX from the same rows."""

from __future__ import annotations

import html
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from hypertasr.report.format import latex_escape, render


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


# --------------------------------------------------------------------------- report tables
@dataclass(frozen=True)
class Table:
    """One report table: a header and groups of rows (a group may have a title, drawn as a
    spanning row; groups are separated by a rule).  Cells are :class:`~hypertasr.report.format.Cell`
    or plain text."""

    name: str
    """File stem under reports/tables/ and the HTML anchor."""
    caption: str
    header: tuple[str, ...]
    groups: tuple[tuple[str, tuple[tuple[object, ...], ...]], ...]
    label: str = ""
    note: str = ""
    """A line under the table (what the numbers are, which params)."""

    def rows(self) -> list[tuple[object, ...]]:
        return [r for _, rows in self.groups for r in rows]


def table_markdown(t: Table) -> str:
    out = [f"**{t.caption}**", "", "| " + " | ".join(render(h, "markdown") for h in t.header) + " |",
           "|" + "|".join("---" if i == 0 else ":---:" for i in range(len(t.header))) + "|"]
    for title, rows in t.groups:
        if title:
            out.append(f"| *{render(title, 'markdown')}* |" + " |" * (len(t.header) - 1))
        out += ["| " + " | ".join(render(c, "markdown") for c in r) + " |" for r in rows]
    if t.note:
        out += ["", f"<sub>{t.note}</sub>"]
    return "\n".join(out) + "\n"


def table_latex(t: Table) -> str:
    n = len(t.header)
    out = [r"\begin{table}[t]", r"\centering", r"\resizebox{\linewidth}{!}{%",
           rf"\begin{{tabular}}{{l{'c' * (n - 1)}}}", r"\toprule",
           " & ".join(latex_escape(h) for h in t.header) + r" \\"]
    for title, rows in t.groups:
        out.append(r"\midrule")
        if title:
            out.append(rf"\multicolumn{{{n}}}{{l}}{{\textit{{{latex_escape(title)}}}}} \\")
        out += [" & ".join(render(c, "latex") for c in r) + r" \\" for r in rows]
    out += [r"\bottomrule", r"\end{tabular}}"]
    cap = latex_escape(t.caption) + (f". {latex_escape(t.note)}" if t.note else "")
    out.append(rf"\caption{{{cap}}}")
    out.append(rf"\label{{{t.label or 'tab:' + t.name}}}")
    out.append(r"\end{table}")
    return "\n".join(out) + "\n"


def header_html(text: str) -> str:
    """A header cell's text as HTML, breakable after each underscore: task names such as
    ``pull_cube_tool`` then wrap onto lines, so a wide table fits the page instead of scrolling."""
    return html.escape(text).replace("_", "_<wbr>")


def table_html(t: Table) -> str:
    n = len(t.header)
    out = [f'<table id="{t.name}">', f"<caption>{html.escape(t.caption)}</caption>",
           "<thead><tr>" + "".join(f"<th>{header_html(h)}</th>" for h in t.header) + "</tr></thead>", "<tbody>"]
    for title, rows in t.groups:
        if title:
            out.append(f'<tr class="group"><td colspan="{n}">{html.escape(title)}</td></tr>')
        for r in rows:
            out.append("<tr>" + "".join(f"<td>{render(c, 'html')}</td>" for c in r) + "</tr>")
    out.append("</tbody></table>")
    if t.note:
        out.append(f'<p class="note">{html.escape(t.note)}</p>')
    return "\n".join(out) + "\n"


def write_report_table(out_dir: str | Path, t: Table) -> list[Path]:
    """reports/tables/<name>.md and .tex."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    md, tex = out_dir / f"{t.name}.md", out_dir / f"{t.name}.tex"
    md.write_text(table_markdown(t))
    tex.write_text(table_latex(t))
    return [md, tex]
