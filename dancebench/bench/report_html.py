"""The report's content (:class:`Section`, :class:`Table`) and its two renderings.

Markdown (:func:`markdown`) links the figures beside it; HTML (:func:`html_report`) is one
self-contained page: the figures inlined as base64 PNG, real ``<p>`` paragraphs (a blank
line in a section's text starts a new one, lines starting ``- `` make a list), a table of
contents, ``<details>`` for folded sections, tables inside a block that scrolls sideways
(``overflow-x: auto``) so the page itself never grows wider than the window, and a
caption under every figure saying what to look for (:data:`CAPTIONS`, by file name).
Numbers in table cells are formatted by their column's unit (:mod:`dancebench.bench.formats`).

A block between :data:`SUMMARY_BEGIN` and :data:`SUMMARY_END` can be replaced after the
fact (:func:`replace_block`), so the summary can be restated against another run.
"""

from __future__ import annotations

import base64
import fnmatch
import html
import re
from dataclasses import dataclass, field
from pathlib import Path

from dancebench.bench.formats import fmt

SUMMARY_BEGIN, SUMMARY_END = "<!-- summary -->", "<!-- /summary -->"

#: What to look for in each figure, by file-name pattern (first match wins).
CAPTIONS = (
    ("tracking_*", "Angle error per body group (top) and MPJPE (bottom) over the take; "
                   "look for spikes towards the dashed 50 mm line, where the track is lost."),
    ("figure3_*", "Paper Figure 3: onset strength, the tempo estimate and the beats found; "
                  "the ticks should sit on the onset peaks."),
    ("figure4_*", "Paper Figure 4: model score over the number of states per body group; "
                  "the chosen count is marked, compare it with the paper's."),
    ("figure5_*", "Paper Figure 5: the state-mean trajectory against the captured "
                  "repetitions; the mean should run inside their band."),
    ("genre_*", "True genre (top) and the windows' decisions; a decision should follow "
                "each change within a window or two."),
    ("timeline_*", "The synthesised figures over the track against its true genre; gaps "
                   "are idle (unknown music), colours should change where the genre does."),
    ("tempo_*", "True and estimated tempo curves; the estimate should follow the ramp."),
    ("stills", "Stills of the synthesised dance; the body should look plausible, feet on "
               "the floor."),
)

STYLE = (
    "body{font-family:system-ui,sans-serif;line-height:1.45;max-width:1180px;margin:0 auto;"
    "padding:0 16px;box-sizing:border-box;color:#222;overflow-wrap:anywhere}"
    "h1{font-size:1.45em}h2{font-size:1.2em;margin-top:1.6em}"
    ".scroll{overflow-x:auto;max-width:100%;margin:0.6em 0}"
    "table{border-collapse:collapse;font-size:0.86em}"
    "td,th{border:1px solid #bbb;padding:2px 7px;text-align:right;white-space:nowrap}"
    "td:first-child,th:first-child{text-align:left}th{background:#eee}"
    "caption{caption-side:top;text-align:left;font-style:italic;padding:2px 0}"
    "tr.marked td{font-weight:bold;background:#fff3cd}"
    "#summary td{white-space:normal}#summary td:nth-child(-n+2){text-align:left}"
    "#summary td:first-child{white-space:nowrap;overflow-wrap:normal}"
    "figure{margin:1em 0}figure img{max-width:100%;height:auto}"
    "figcaption{font-size:0.9em;color:#444}"
    "details{margin:0.8em 0}summary{cursor:pointer;font-weight:bold}"
    "nav ul{columns:2;font-size:0.9em}"
)


@dataclass
class Table:
    """A table: header and rows of cells (numbers formatted by their column's unit)."""

    header: list
    rows: list
    caption: str = ""


@dataclass
class Section:
    """One part of the report."""

    title: str
    text: str = ""
    tables: list = field(default_factory=list)
    figures: list = field(default_factory=list)  # paths of PNG files inside the report dir
    folded: bool = False  # shown collapsed (HTML <details>)
    link: str = ""  # a relative address shown as a link under the heading


def caption(figure):
    """What to look for in a figure, from its file name ('' when none is known)."""
    stem = Path(figure).stem
    for pattern, text in CAPTIONS:
        if fnmatch.fnmatchcase(stem, pattern):
            return text
    return ""


def cells(table):
    """The table's rows as strings, each number in its column's unit."""
    return [[fmt(c, table.header[i] if i < len(table.header) else "") for i, c in
             enumerate(row)] for row in table.rows]


def markdown(sections, title, *, summary=None):
    """The sections as one Markdown page (figures linked beside it), the summary first."""
    out = [f"# {title}", ""]
    if summary is not None:
        out += [SUMMARY_BEGIN, "", *markdown_section(summary), SUMMARY_END, ""]
    for s in sections:
        out += markdown_section(s)
    return "\n".join(out)


def markdown_section(s):
    """One section as Markdown lines."""
    out = [f"## {s.title}", ""]
    if s.link:
        out += [f"[{s.link}]({s.link})", ""]
    if s.folded:
        out += ["<details><summary>tables</summary>", ""]
    if s.text:
        out += [s.text, ""]
    for t in s.tables:
        out += markdown_table(t)
    for f in s.figures:
        out += [f"![{Path(f).stem}]({Path(f).name})", ""]
        out += [f"*{caption(f)}*", ""] if caption(f) else []
    if s.folded:
        out += ["</details>", ""]
    return out


def markdown_table(t):
    """A table as Markdown lines (caption in italics above it)."""
    out = [f"*{t.caption}*", ""] if t.caption else []
    out.append("| " + " | ".join(map(str, t.header)) + " |")
    out.append("|" + "---|" * len(t.header))
    out += ["| " + " | ".join(row) + " |" for row in cells(t)]
    return [*out, ""]


def paragraphs(text):
    """Prose as ``<p>`` paragraphs (blank-line separated) and ``<ul>`` lists (``- `` lines)."""
    out = []
    for block in re.split(r"\n\s*\n", text.strip()):
        lines = block.splitlines()
        if lines and all(line.lstrip().startswith("- ") for line in lines):
            items = "".join(f"<li>{html.escape(line.lstrip()[2:])}</li>" for line in lines)
            out.append(f"<ul>{items}</ul>")
        elif block.strip():
            out.append(f"<p>{html.escape(' '.join(line.strip() for line in lines))}</p>")
    return "\n".join(out)


def table_html(table, marked=None):
    """A table inside a sideways-scrolling block; ``marked[i]`` highlights row ``i``."""
    esc = html.escape
    out = ["<div class='scroll'><table>"]
    if table.caption:
        out.append(f"<caption>{esc(table.caption)}</caption>")
    out.append("<tr>" + "".join(f"<th>{esc(str(h))}</th>" for h in table.header) + "</tr>")
    for i, row in enumerate(cells(table)):
        cls = " class='marked'" if marked is not None and marked[i] else ""
        out.append(f"<tr{cls}>" + "".join(f"<td>{esc(c)}</td>" for c in row) + "</tr>")
    out.append("</table></div>")
    return "\n".join(out)


def _figure_html(root, f):
    esc = html.escape
    data = base64.b64encode((Path(root) / Path(f).name).read_bytes()).decode()
    text = caption(f) or Path(f).stem
    return (f"<figure><img alt='{esc(Path(f).stem)}' src='data:image/png;base64,{data}'>"
            f"<figcaption>{esc(Path(f).stem)}: {esc(text)}</figcaption></figure>")


def section_html(s, anchor, root):
    """One section: heading with its anchor, link, prose, tables, figures (folded or not)."""
    esc = html.escape
    out = [f"<section id='{anchor}'><h2>{esc(s.title)}</h2>"]
    if s.link:
        out.append(f"<p><a href='{esc(s.link)}'>{esc(s.link)}</a></p>")
    if s.folded:
        out.append(f"<details><summary>{esc(s.title)}: tables and figures</summary>")
    if s.text:
        out.append(paragraphs(s.text))
    out += [table_html(t) for t in s.tables]
    out += [_figure_html(root, f) for f in s.figures]
    if s.folded:
        out.append("</details>")
    out.append("</section>")
    return "\n".join(out)


def page(title, body):
    """A whole self-contained HTML page around the body's parts."""
    esc = html.escape
    return "\n".join(["<!doctype html><html lang='en'><head><meta charset='utf-8'>",
                      "<meta name='viewport' content='width=device-width,initial-scale=1'>",
                      f"<title>{esc(title)}</title><style>{STYLE}</style></head><body>",
                      f"<h1>{esc(title)}</h1>", *body, "</body></html>"])


def html_report(sections, title, root, *, summary=None):
    """The report page: the summary first (between the markers), contents, every section."""
    body = []
    if summary is not None:
        body += [SUMMARY_BEGIN, section_html(summary, "summary", root), SUMMARY_END]
    anchors = [f"s{i}" for i in range(len(sections))]
    toc = "".join(f"<li><a href='#{a}'>{html.escape(s.title)}</a></li>"
                  for a, s in zip(anchors, sections, strict=True))
    body.append(f"<nav><h2>Contents</h2><ul>{toc}</ul></nav>")
    body += [section_html(s, a, root) for a, s in zip(anchors, sections, strict=True)]
    return page(title, body)


def replace_block(text, block):
    """``text`` with the part between the summary markers replaced by ``block``."""
    start, end = text.find(SUMMARY_BEGIN), text.find(SUMMARY_END)
    if start < 0 or end < start:
        return None
    return text[:start] + block + text[end + len(SUMMARY_END):]
