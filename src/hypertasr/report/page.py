"""The report page: a self-contained reports/index.html (inline CSS, images as data URIs, tables as
HTML) and the same content as reports/README.md (image links).  Built from ``Section`` blocks so the
two never drift apart."""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from hypertasr.report.tables import Table, header_html, table_html, table_markdown


@dataclass(frozen=True)
class Figure:
    path: Path
    """The PNG (absolute or relative to the cwd); linked relative to the reports/ folder."""
    caption: str
    fold: str = ""
    """When set, the figure sits folded under this one-line summary (a ``<details>`` block), so a
    section of many large figures (one per task) reads as a list to open."""


@dataclass(frozen=True)
class Section:
    anchor: str
    title: str
    text: tuple[str, ...] = ()
    """Paragraphs (plain text; `code` spans allowed)."""
    items: tuple[Table | Figure | str, ...] = ()
    """Tables, figures or raw Markdown table text (e.g. the dataset stage's table)."""
    bullets: tuple[str, ...] = field(default=())


_CSS = """
:root{--fg:#1d232a;--muted:#5b6672;--line:#dde3ea;--accent:#1f5fa8;--bg:#fbfcfd}
*{box-sizing:border-box}
body{font:15px/1.55 "DejaVu Sans",system-ui,sans-serif;color:var(--fg);background:var(--bg);margin:0}
header{background:linear-gradient(120deg,#0d2b4f,#1f5fa8);color:#fff;padding:28px 40px}
header h1{margin:0 0 6px;font-size:24px} header p{margin:2px 0;opacity:.9}
nav{position:sticky;top:0;background:#fff;border-bottom:1px solid var(--line);padding:8px 40px;z-index:2;
 font-size:13px;overflow-x:auto;white-space:nowrap} nav a{color:var(--accent);margin-right:14px;text-decoration:none}
main{max-width:1280px;margin:0 auto;padding:12px 40px 60px}
section{background:#fff;border:1px solid var(--line);border-radius:8px;padding:18px 22px;margin:18px 0}
h2{margin:0 0 10px;font-size:19px;color:#0d2b4f}
.banner{background:#fff7e6;border:1px solid #f5c26b;border-radius:6px;padding:8px 12px;margin:8px 0}
table{border-collapse:collapse;margin:10px 0;font-size:12.5px;display:block;overflow-x:auto}
caption{caption-side:top;text-align:left;font-weight:bold;padding:4px 0;color:#0d2b4f}
th,td{padding:4px 8px;border-bottom:1px solid var(--line);text-align:center;white-space:nowrap}
th{border-bottom:2px solid #0d2b4f;background:#f3f6f9;white-space:normal;vertical-align:bottom}
td:first-child,th:first-child{text-align:left}
tr.group td{background:#eef3f8;font-style:italic;text-align:left;color:#0d2b4f}
sub{color:var(--muted);font-size:75%} .note{color:var(--muted);font-size:12px;margin:2px 0 12px}
figure{margin:12px 0} figure img{max-width:100%;border:1px solid var(--line);border-radius:4px}
figcaption{color:var(--muted);font-size:13px}
details{border-bottom:1px solid var(--line);padding:4px 0} details figure{margin:6px 0 10px}
summary{cursor:pointer;color:var(--accent);font-weight:bold}
code{background:#f1f3f5;padding:1px 4px;border-radius:3px;font-size:90%}
header code{background:rgba(255,255,255,.18);color:#fff}
#claims td:nth-child(2){text-align:left}
#claims td:nth-child(2),#claims td:nth-child(3){white-space:normal;min-width:160px}
.v-supported{color:#1a7f37;font-weight:bold}.v-not{color:#b42318;font-weight:bold}.v-inc{color:#9a6700;font-weight:bold}
.v-contra{color:#fff;background:#b42318;font-weight:bold}
"""


def _inline(text: str) -> str:
    """Plain text with `code` spans and **bold** to HTML."""
    t = html.escape(text)
    t = re.sub(r"`([^`]+)`", r"<code>\1</code>", t)
    return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", t)


def _verdict_html(cell_html: str) -> str:
    cls = {"supported": "v-supported", "contradicted": "v-contra", "not supported": "v-not", "inconclusive": "v-inc"}
    for k in ("not supported", "inconclusive", "contradicted", "supported"):
        cell_html = cell_html.replace(f"<td>{k}</td>", f'<td class="{cls[k]}">{k}</td>')
    return cell_html


def markdown_table_html(md: str) -> str:
    """A pipe table written by another stage (e.g. dataset.md) as HTML."""
    lines = [ln for ln in md.splitlines() if ln.strip()]
    caption = lines[0].strip("*") if lines and lines[0].startswith("**") else ""
    rows = [[c.strip() for c in ln.strip().strip("|").split("|")] for ln in lines if ln.startswith("|")]
    rows = [r for r in rows if not all(set(c) <= set("-: ") for c in r)]
    if not rows:
        return f"<pre>{html.escape(md)}</pre>"
    out = ["<table>", f"<caption>{html.escape(caption)}</caption>" if caption else "",
           "<thead><tr>" + "".join(f"<th>{header_html(c)}</th>" for c in rows[0]) + "</tr></thead><tbody>"]
    out += ["<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows[1:]]
    out.append("</tbody></table>")
    return "\n".join(x for x in out if x)


def _data_uri(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(Path(path).read_bytes()).decode()


def render_html(title: str, subtitle: Sequence[str], banner: str, sections: Sequence[Section]) -> str:
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           '<meta name="viewport" content="width=device-width, initial-scale=1">',
           f"<title>{html.escape(title)}</title>", f"<style>{_CSS}</style></head><body>",
           f"<header><h1>{html.escape(title)}</h1>" + "".join(f"<p>{_inline(s)}</p>" for s in subtitle)
           + "</header>", "<nav>" + "".join(f'<a href="#{s.anchor}">{html.escape(s.title)}</a>' for s in sections)
           + "</nav>", "<main>", f'<div class="banner">{_inline(banner)}</div>']
    for s in sections:
        out.append(f'<section id="{s.anchor}"><h2>{html.escape(s.title)}</h2>')
        out += [f"<p>{_inline(p)}</p>" for p in s.text]
        if s.bullets:
            out.append("<ul>" + "".join(f"<li>{_inline(b)}</li>" for b in s.bullets) + "</ul>")
        for it in s.items:
            if isinstance(it, Table):
                out.append(_verdict_html(table_html(it)))
            elif isinstance(it, Figure):
                fig = (f'<figure><img alt="{html.escape(it.caption)}" src="{_data_uri(it.path)}">'
                       f"<figcaption>{_inline(it.caption)}</figcaption></figure>")
                out.append(f"<details><summary>{_inline(it.fold)}</summary>{fig}</details>" if it.fold else fig)
            else:
                out.append(markdown_table_html(it))
        out.append("</section>")
    out += ["</main></body></html>"]
    return "\n".join(out) + "\n"


def render_markdown(title: str, subtitle: Sequence[str], banner: str, sections: Sequence[Section],
                    base: Path) -> str:
    """The same page in Markdown; figures link to their PNG relative to ``base`` (the reports/ folder)."""
    out = [f"# {title}", "", *[f"{s}  " for s in subtitle], "", f"> {banner}", "",
           "Contents: " + " · ".join(f"[{s.title}](#{s.anchor})" for s in sections), ""]
    for s in sections:
        out += [f'<a id="{s.anchor}"></a>', "", f"## {s.title}", ""]
        for p in s.text:
            out += [p, ""]
        if s.bullets:
            out += [f"- {b}" for b in s.bullets] + [""]
        for it in s.items:
            if isinstance(it, Table):
                out += [table_markdown(it)]
            elif isinstance(it, Figure):
                rel = Path(it.path).resolve().relative_to(Path(base).resolve()).as_posix()
                fig = [f"![{it.caption}]({rel})", "", f"*{it.caption}*", ""]
                out += [f"<details><summary>{it.fold}</summary>", "", *fig, "</details>", ""] if it.fold else fig
            else:
                out += [it.rstrip("\n"), ""]
    return "\n".join(out).rstrip("\n") + "\n"
