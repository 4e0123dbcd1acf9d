"""A report as a list of blocks (:mod:`ocsuite.document`), written as Markdown, as CSV
tables and as one HTML page. Each writer is a pure function of the blocks, so the same blocks give the
same bytes. The HTML page is self-contained: its style is inline and its figures are
embedded as data URIs, so it can be mailed or uploaded as one file.
"""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path
from urllib.parse import quote

import pandas as pd

from ocsuite.document import Figure, Heading, Table, Text, fmt, table  # noqa: F401 (the blocks, for the harness)


# what Markdown could read as an HTML tag or entity: `&`, and `<` or `>` unless part of a
# comparison or an arrow (`a < b`, `<=`, `a > b`, `>= 1`, `->`)
_HTML_SIGNIFICANT = re.compile(r"&|<(?![\s=])|(?<=[^\s-])>")
_ENTITY = {"&": "&amp;", "<": "&lt;", ">": "&gt;"}
_LINE_BREAK = re.compile("\r\n|[\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029]")


def escape_markdown(text: str) -> str:
    """Text taken from input (instance, file and backend names, messages), made inert in
    Markdown: HTML-significant characters become entities. Every Markdown writer goes
    through it, so the Markdown shows what the HTML page shows."""
    return _HTML_SIGNIFICANT.sub(lambda m: _ENTITY[m.group()], text)


def _one_line(text: str) -> str:
    return _LINE_BREAK.sub(" ", escape_markdown(text))


def _cell(value) -> str:
    return _one_line(str(value)).replace("\\", "\\\\").replace("|", "\\|")


def markdown_table(frame: pd.DataFrame) -> str:
    lines = ["| " + " | ".join(_cell(c) for c in frame.columns) + " |", "|" + "|".join("---" for _ in frame.columns) + "|"]
    lines += ["| " + " | ".join(_cell(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join(lines)


def to_markdown(blocks: list) -> str:
    parts = []
    for block in blocks:
        if isinstance(block, Heading):
            parts.append("#" * block.level + " " + _one_line(block.text))
        elif isinstance(block, Text):
            parts.append(escape_markdown(block.text))
        elif isinstance(block, Table):
            parts.append(markdown_table(block.frame) if len(block.frame) else "None.")
        elif isinstance(block, Figure):
            title = re.sub(r"([\\\[\]])", r"\\\1", _one_line(block.title))
            parts.append(f"![{title}]({quote(block.path.name)})")
    return "\n\n".join(parts) + "\n"


def write_tables(blocks: list, directory: Path) -> list[Path]:
    """Each table as ``directory/<name>.csv``; names must be unique."""
    tables = [b for b in blocks if isinstance(b, Table)]
    names = [t.name for t in tables]
    duplicated = sorted({n for n in names if names.count(n) > 1})
    if duplicated:
        raise ValueError(f"table names must be unique, repeated: {duplicated}")
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for t in tables:
        path = directory / f"{t.name}.csv"
        t.frame.to_csv(path, index=False, lineterminator="\n")
        paths.append(path)
    return paths


STYLE = """
body { font-family: system-ui, sans-serif; margin: 0 auto 2em; max-width: 90em; padding: 0 1em; color: #222; }
table { border-collapse: collapse; margin: 0.3em 0 1.5em; font-size: 0.85em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: left; vertical-align: top; }
th { background: #f0f0f0; cursor: pointer; user-select: none; }
th[aria-sort=ascending]::after { content: " \\25B2"; }
th[aria-sort=descending]::after { content: " \\25BC"; }
tr:nth-child(even) td { background: #fafafa; }
figure { margin: 1em 0; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.85em; color: #555; }
nav ul { columns: 3; }
details > summary { cursor: pointer; color: #245; margin: 0.5em 0; }
input.filter { font-size: 0.85em; margin-top: 0.3em; }
.count { font-size: 0.8em; color: #666; }
#controls { position: sticky; top: 0; z-index: 10; background: #fff; border-bottom: 1px solid #ccc; padding: 0.5em 0; }
#controls label { margin-right: 1.5em; }
.plots { display: grid; grid-template-columns: repeat(auto-fit, minmax(38em, 1fr)); gap: 0.5em; }
.plot { border: 1px solid #ddd; min-height: 380px; }
.convergence-choice { grid-column: 1 / -1; font-size: 0.9em; }
[hidden] { display: none !important; }
#overview { display: flex; flex-wrap: wrap; gap: 0 2em; align-items: flex-start; }
#overview > h2, #overview > p, #overview > h3 { flex-basis: 100%; margin-bottom: 0.2em; }
table.matrix caption { caption-side: top; text-align: left; font-weight: 600; padding: 0.3em 0; }
table.matrix td.cell { white-space: nowrap; font-variant-numeric: tabular-nums; }
table.matrix td.cell a { color: inherit; text-decoration: none; display: block; }
table.matrix td.good, table.matrix tr:nth-child(even) td.good { background: #e3f4e1; }
table.matrix td.mixed, table.matrix tr:nth-child(even) td.mixed { background: #fdf3d6; }
table.matrix td.bad, table.matrix tr:nth-child(even) td.bad { background: #f9dcdc; }
table.matrix td.none { color: #aaa; text-align: center; }
"""
LONG_TABLE = 40  # rows: a longer table is folded into a <details> element
# columns whose values the dashboard's selectors filter rows by
SELECTED_COLUMNS = ("problem", "settings", "backend")


def _paragraphs(text: str) -> str:
    out, items = [], []
    for line in text.splitlines():
        if line.startswith("- "):
            items.append(f"<li>{html.escape(line[2:])}</li>")
            continue
        if items:
            out.append("<ul>" + "".join(items) + "</ul>")
            items = []
        if line.strip():
            out.append(f"<p>{html.escape(line)}</p>")
    if items:
        out.append("<ul>" + "".join(items) + "</ul>")
    return "\n".join(out)


def _html_table(t: Table) -> str:
    if not len(t.frame):
        return "<p>None.</p>"
    columns = list(t.frame.columns)
    tagged = [(c, columns.index(c)) for c in SELECTED_COLUMNS if c in columns]
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in columns)
    body = "\n".join("<tr" + "".join(f' data-{c}="{html.escape(str(row[i]))}"' for c, i in tagged) + ">"
                     + "".join(f"<td>{html.escape(str(v))}</td>" for v in row) + "</tr>"
                     for row in t.frame.itertuples(index=False))
    name = html.escape(t.name)
    html_table = (f'<div class="table"><input class="filter" type="search" placeholder="filter rows" aria-label="filter {name}"> '
                  f'<span class="count"></span>\n<table data-name="{name}">\n<thead><tr>{head}</tr></thead>\n<tbody>\n{body}\n</tbody>\n'
                  "</table></div>")
    if len(t.frame) > LONG_TABLE:
        return f"<details><summary>{name}: {len(t.frame)} rows</summary>\n{html_table}\n</details>"
    return html_table


def _anchor(index: int) -> str:
    return f"s{index}"


def _dashboard(data: dict) -> str:
    """The selectors, one box per plot, and the scripts: Plotly, the figures' data, the page's code."""
    from ocsuite.benchmarks.reporting.dashboard import plotly_js, script_json

    selects = "".join(f'<label>{label} <select id="select-{key}"></select></label>'
                      for key, label in (("problem", "problem"), ("settings", "settings"), ("backend", "backend")))
    plots = "".join(f'<div><div class="plot" id="plot-{name}"></div></div>' for name in data["plots"])
    if data.get("convergence"):  # the convergence figures of the instance and formulation chosen here
        plots += ('<div class="convergence-choice" id="convergence-choice"><label>convergence of '
                  '<select id="select-convergence"></select></label></div>'
                  + "".join(f'<div><div class="plot" id="plot-convergence-{axis}"></div></div>' for axis in ("iteration", "time")))
    claims = f'<p id="claims-summary">{html.escape(data["claims"])}</p>\n' if data.get("claims") else ""
    overview = data.get("overview", "")  # HTML of its own (reporting.overview), not data for the script
    data = {k: v for k, v in data.items() if k != "overview"}
    return (f'<div id="controls">{selects}</div>\n<h2 id="dashboard">Dashboard</h2>\n{claims}{overview}\n'
            f'<div id="problem-view"><div class="plots">{plots}</div></div>\n'
            f'<script type="application/json" id="ocsuite-data">{script_json(data)}</script>\n'
            f"<script>{plotly_js()}</script>\n")


def to_html(blocks: list, title: str, dashboard: dict | None = None) -> str:
    """The page. With ``dashboard`` (:func:`benchmarks.dashboard.dashboard_data`), the page
    opens with its plots and selectors, and each problem's blocks (a level-2 heading with
    the problem's name and what follows it) form a section shown when it is selected."""
    dashboard = dashboard if dashboard and dashboard["problems"] else None  # a run without rows has nothing to select
    problems = set(dashboard["problems"]) if dashboard else set()
    toc, body, open_section, placed = [], [], False, dashboard is None
    for index, block in enumerate(blocks):
        if isinstance(block, Heading):
            level = min(block.level, 6)
            if level <= 2 and open_section:
                body.append("</section>")
                open_section = False
            if level == 2 and not placed:  # the dashboard comes before the first section
                body.append(_dashboard(dashboard))
                placed = True
            if level == 2 and block.text in problems:
                body.append(f'<section data-section-problem="{html.escape(block.text)}">')
                open_section = True
            body.append(f'<h{level} id="{_anchor(index)}">{html.escape(block.text)}</h{level}>')
            if level == 2:
                target = f"problem={quote(block.text)}" if block.text in problems else _anchor(index)
                toc.append(f'<li><a href="#{target}">{html.escape(block.text)}</a></li>')
        elif isinstance(block, Text):
            body.append(_paragraphs(block.text))
        elif isinstance(block, Table):
            body.append(_html_table(block))
        elif isinstance(block, Figure):
            data = base64.b64encode(block.path.read_bytes()).decode("ascii")
            body.append(f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(block.title)}">'
                        f"<figcaption>{html.escape(block.title)}</figcaption></figure>")
    if open_section:
        body.append("</section>")
    if dashboard is not None:
        from ocsuite.benchmarks.reporting.dashboard import SCRIPT

        body.append(f"<script>{SCRIPT.read_text()}</script>")
    nav = f"<nav><ul>{''.join(toc)}</ul></nav>" if toc else ""
    return (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n<title>{html.escape(title)}</title>\n'
            f"<style>{STYLE}</style>\n</head>\n<body>\n{nav}\n" + "\n".join(body) + "\n</body>\n</html>\n")
