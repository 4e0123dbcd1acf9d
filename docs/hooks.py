"""MkDocs hooks: the pages' generated parts, made at build time from the code and the
committed report, so the site cannot drift from either.

A page asks for one with an HTML comment on a line of its own:

- ``<!-- ocsuite:cli -->``: the CLI reference, from the argument parser
  (:func:`ocsuite.benchmarks.cli_reference.reference_markdown`);
- ``<!-- ocsuite:schema NAME -->``: a JSON schema as a code block: ``suite``, ``row``, or
  ``problem:<name>`` (a registered problem's instance-file schema);
- ``<!-- ocsuite:table FILE [KEY=V1,V2 ...] [columns=C1,C2 ...] -->``: a CSV table of the
  repository (the committed report's ``results/tables/...``), its rows kept where column
  KEY holds one of the values, its columns those named (default: all).
"""

from __future__ import annotations

import csv
import json
import re
import shlex
import shutil
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MARKER = re.compile(r"^<!-- ocsuite:(\w+)(.*?)-->$", re.M)


def _schema(name: str) -> str:
    if name == "suite":
        from ocsuite.benchmarks.running.suite import SUITE_SCHEMA as schema
    elif name == "row":
        from ocsuite.benchmarks.running.records import ROW_SCHEMA as schema
    elif name.startswith("problem:"):
        from ocsuite.problems import get_problem

        schema = get_problem(name.removeprefix("problem:")).schema
    else:
        raise ValueError(f"ocsuite:schema: unknown schema {name!r} (suite, row or problem:<name>)")
    return "```json\n" + json.dumps(schema, indent=2, sort_keys=False) + "\n```\n"


def _cell(value: str) -> str:
    return " ".join(value.split()).replace("|", "\\|")


def _table(arguments: list[str]) -> str:
    path, *filters = arguments
    rows = list(csv.DictReader((ROOT / path).open(newline="", encoding="utf-8")))
    columns = list(rows[0]) if rows else []
    for item in filters:
        key, _, values = item.partition("=")
        wanted = values.split(",")
        if key == "columns":
            columns = wanted
        else:
            rows = [row for row in rows if row.get(key) in wanted]
    if not rows:
        raise ValueError(f"ocsuite:table {' '.join(arguments)}: no rows")
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(_cell(row[c]) for c in columns) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _expand(match: re.Match) -> str:
    kind, arguments = match.group(1), shlex.split(match.group(2))
    if kind == "cli":
        from ocsuite.benchmarks.cli_reference import reference_markdown

        return reference_markdown()
    if kind == "schema":
        return _schema(arguments[0])
    if kind == "table":
        return _table(arguments)
    raise ValueError(f"unknown ocsuite marker {kind!r}")


PACKAGE_DIRS = {"": "src/ocsuite", "problems": "problems", "solvers": "solvers", "benchmarks": "benchmarks"}
API_SOURCES = ROOT / "build" / "api-src"


def on_config(config):
    """Lay out ``build/api-src/ocsuite`` as the installed package is (``package-dir`` in
    ``pyproject.toml``), as links into the checkout, for mkdocstrings to read statically."""
    package = API_SOURCES / "ocsuite"
    if package.exists():
        shutil.rmtree(package)
    package.mkdir(parents=True)
    for name, folder in PACKAGE_DIRS.items():
        source = ROOT / folder
        for path in sorted(source.rglob("*.py")):
            inner = path.relative_to(source)
            if name == "" and len(inner.parts) > 1:
                continue  # src/ocsuite has modules only; its subpackages are the other folders
            target = package / name / inner  # folders, not links to folders: griffe does not follow those
            target.parent.mkdir(parents=True, exist_ok=True)
            target.symlink_to(path)
    return config


def on_page_markdown(markdown: str, **_) -> str:
    """MkDocs passes the page, config and files too (by keyword); the markers need none of them."""
    return MARKER.sub(_expand, markdown)
