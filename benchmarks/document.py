"""A report as a list of blocks, written as Markdown, as CSV tables and as one HTML page.

Blocks are headings, paragraphs (lines that start with ``- `` are list items), tables
(a data frame of display strings with a file name) and figures (a PNG beside the
report). Each writer is a pure function of the blocks, so the same blocks give the
same bytes. The HTML page is self-contained: its style is inline and its figures are
embedded as data URIs, so it can be mailed or uploaded as one file.
"""

from __future__ import annotations

import base64
import math
import html
import re
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote

import pandas as pd


@dataclass(frozen=True)
class Heading:
    level: int
    text: str


@dataclass(frozen=True)
class Text:
    text: str


@dataclass(frozen=True)
class Table:
    name: str  # file name of its CSV, without the extension
    frame: pd.DataFrame


@dataclass(frozen=True)
class Figure:
    title: str
    path: Path


def fmt(value, digits: int = 4) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def table(name: str, header: list[str], rows: list[list[str]]) -> Table:
    return Table(name, pd.DataFrame(rows, columns=header, dtype=object))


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
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 80em; padding: 0 1em; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.85em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: left; vertical-align: top; }
th { background: #f0f0f0; }
tr:nth-child(even) td { background: #fafafa; }
figure { margin: 1em 0; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.85em; color: #555; }
nav ul { columns: 3; }
"""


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
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in t.frame.columns)
    body = "\n".join("<tr>" + "".join(f"<td>{html.escape(str(v))}</td>" for v in row) + "</tr>"
                     for row in t.frame.itertuples(index=False))
    return f'<table data-name="{html.escape(t.name)}">\n<thead><tr>{head}</tr></thead>\n<tbody>\n{body}\n</tbody>\n</table>'


def _anchor(index: int) -> str:
    return f"s{index}"


def to_html(blocks: list, title: str) -> str:
    toc, body = [], []
    for index, block in enumerate(blocks):
        if isinstance(block, Heading):
            level = min(block.level, 6)
            body.append(f'<h{level} id="{_anchor(index)}">{html.escape(block.text)}</h{level}>')
            if level == 2:
                toc.append(f'<li><a href="#{_anchor(index)}">{html.escape(block.text)}</a></li>')
        elif isinstance(block, Text):
            body.append(_paragraphs(block.text))
        elif isinstance(block, Table):
            body.append(_html_table(block))
        elif isinstance(block, Figure):
            data = base64.b64encode(block.path.read_bytes()).decode("ascii")
            body.append(f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(block.title)}">'
                        f"<figcaption>{html.escape(block.title)}</figcaption></figure>")
    nav = f"<nav><ul>{''.join(toc)}</ul></nav>" if toc else ""
    return (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n<title>{html.escape(title)}</title>\n'
            f"<style>{STYLE}</style>\n</head>\n<body>\n{nav}\n" + "\n".join(body) + "\n</body>\n</html>\n")
