"""The blocks a report is made of: headings, paragraphs (lines that start with ``- `` are
list items), tables (a data frame of display strings with a file name) and figures (a PNG
beside the report). A problem's ``report_blocks`` returns a list of them; the harness
writes them as Markdown, CSV and HTML. Example::

    [Heading(2, "My paper"), Text("Table 1 of the paper, recomputed."),
     table("my-paper-table-1", ["instance", "objective"], [["a", fmt(1.5)]])]
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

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
