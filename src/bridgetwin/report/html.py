"""Render a :class:`Report` as one HTML file (figures inlined as PNG) plus a JSON twin.

The page needs nothing but itself: no script, no font or style sheet from elsewhere, every
picture a ``data:`` URL, so it opens offline and can be mailed as one file.
"""

from __future__ import annotations

import base64
import html
import json
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from bridgetwin.io.atomic import atomic_path


@dataclass(frozen=True)
class Table:
    """A titled table: ``rows`` are lists of cells in the order of ``columns``."""

    title: str
    columns: list[str]
    rows: list[list[Any]]
    note: str = ""


@dataclass(frozen=True)
class Figure:
    """A titled PNG picture, stored inline in the HTML."""

    title: str
    png: bytes
    caption: str = ""


@dataclass(frozen=True)
class Section:
    """A chapter of the report: a heading, paragraphs in plain words, the terms it uses
    (term -> meaning), its tables and its figures."""

    title: str
    paragraphs: list[str] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    terms: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class Report:
    """Everything a run reports: facts about the input, chapters, loose tables and figures
    (shown after the chapters) and raw data (JSON only)."""

    title: str
    facts: dict[str, Any] = field(default_factory=dict)
    tables: list[Table] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    data: dict[str, Any] = field(default_factory=dict)
    sections: list[Section] = field(default_factory=list)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _cell(value: Any) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}" if abs(value) < 1e4 else f"{value:,.0f}"
    return html.escape(str(value))


def _anchor(title: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-") or "section"


def _table_html(table: Table, level: int = 3) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in table.columns)
    body = "".join(
        "<tr>" + "".join(f"<td class='n'>{_cell(v)}</td>" if _is_number(v) else f"<td>{_cell(v)}</td>" for v in row) + "</tr>"
        for row in table.rows
    )
    note = f"<p class='note'>{html.escape(table.note)}</p>" if table.note else ""
    return f"<h{level}>{html.escape(table.title)}</h{level}><table><tr>{head}</tr>{body}</table>{note}"


def _figure_html(figure: Figure) -> str:
    data = base64.b64encode(figure.png).decode()
    caption = html.escape(figure.caption)
    return (
        f"<figure><h4>{html.escape(figure.title)}</h4>"
        f"<img src='data:image/png;base64,{data}' alt='{html.escape(figure.title, quote=True)}'>"
        f"<figcaption>{caption}</figcaption></figure>"
    )


def _section_html(section: Section) -> str:
    parts = [f"<section id='{_anchor(section.title)}'><h2>{html.escape(section.title)}</h2>"]
    parts += [f"<p>{html.escape(text)}</p>" for text in section.paragraphs]
    if section.terms:
        items = "".join(f"<dt>{html.escape(k)}</dt><dd>{html.escape(v)}</dd>" for k, v in section.terms.items())
        parts.append(f"<details open><summary>Terms used here</summary><dl class='terms'>{items}</dl></details>")
    parts += [_table_html(t) for t in section.tables]
    if section.figures:
        parts.append("<div class='figures'>" + "".join(_figure_html(f) for f in section.figures) + "</div>")
    parts.append("</section>")
    return "\n".join(parts)


STYLE = """
body{font-family:system-ui,sans-serif;margin:2em auto;max-width:1100px;color:#222;line-height:1.4;padding:0 1em}
table{border-collapse:collapse;margin:.5em 0 1.2em}td,th{border:1px solid #ccc;padding:.25em .6em;text-align:left}
th{background:#eef;vertical-align:bottom}td.n{text-align:right;font-variant-numeric:tabular-nums}
td:first-child{white-space:nowrap}
h2{border-bottom:2px solid #4a7ab5;padding-bottom:.2em;margin-top:1.8em}h3{margin-bottom:.3em}h4{margin:.2em 0}
.figures{display:flex;flex-wrap:wrap;gap:1em}figure{margin:.5em 0;flex:1 1 100%;max-width:100%}
figure img{max-width:100%;border:1px solid #ddd}
.note,figcaption{color:#555;font-size:.9em}dl{display:grid;grid-template-columns:max-content auto;gap:.2em 1em}
dt{font-weight:600}dl.terms{font-size:.92em;grid-template-columns:minmax(10em,max-content) auto}
details{margin:.5em 0 1em;background:#f7f7fb;padding:.4em .8em;border-radius:4px}summary{cursor:pointer;font-weight:600}
nav ol{columns:2;font-size:.95em}
"""


def render_html(report: Report) -> str:
    """The report as a self-contained HTML page."""
    facts = "".join(f"<dt>{html.escape(k)}</dt><dd>{_cell(v)}</dd>" for k, v in report.facts.items())
    loose = bool(report.tables or report.figures)
    chapters = [s.title for s in report.sections] + (["More results"] if loose and report.sections else [])
    toc = ""
    if len(chapters) > 1:
        toc = "<nav><ol>" + "".join(f"<li><a href='#{_anchor(t)}'>{html.escape(t)}</a></li>" for t in chapters) + "</ol></nav>"
    parts = [
        f"<!doctype html><html lang='en'><head><meta charset='utf-8'><title>{html.escape(report.title)}</title>",
        "<meta name='viewport' content='width=device-width, initial-scale=1'>",
        f"<style>{STYLE}</style></head><body><h1>{html.escape(report.title)}</h1>",
        f"<dl>{facts}</dl>",
        toc,
        *(_section_html(s) for s in report.sections),
    ]
    if loose:
        level = 3 if report.sections else 2
        if report.sections:
            parts.append(f"<section id='{_anchor('More results')}'><h2>More results</h2>")
        parts += [_table_html(t, level) for t in report.tables]
        if report.figures:
            parts.append(f"<h{level}>Figures</h{level}><div class='figures'>")
            parts += [_figure_html(f) for f in report.figures]
            parts.append("</div>")
        if report.sections:
            parts.append("</section>")
    parts.append("</body></html>")
    return "\n".join(parts)


def report_json(report: Report) -> dict[str, Any]:
    """The report's data without the pictures' pixels (their titles stay). ``tables``
    lists every table, those of the chapters first."""
    tables = [t for s in report.sections for t in s.tables] + list(report.tables)
    figures = [f for s in report.sections for f in s.figures] + list(report.figures)
    return {
        "title": report.title,
        "facts": report.facts,
        "sections": [
            {"title": s.title, "paragraphs": s.paragraphs, "terms": s.terms,
             "tables": [t.title for t in s.tables], "figures": [f.title for f in s.figures]}
            for s in report.sections
        ],
        "tables": [asdict(t) for t in tables],
        "figures": [{"title": f.title, "caption": f.caption} for f in figures],
        "data": report.data,
    }


def write_report(report: Report, html_path: str | Path) -> tuple[Path, Path]:
    """Write ``report.html`` and ``report.json`` beside it; returns both paths."""
    html_path = Path(html_path)
    json_path = html_path.with_suffix(".json")
    with atomic_path(html_path) as tmp:
        tmp.write_text(render_html(report), encoding="utf-8")
    with atomic_path(json_path) as tmp:
        tmp.write_text(json.dumps(report_json(report), indent=2, default=str), encoding="utf-8")
    return html_path, json_path
