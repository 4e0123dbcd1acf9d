"""One reader for every file of a run directory and for the history table.

``run.json``, ``cases.json``, ``rows.jsonl``, ``results.parquet`` and ``history.csv``
are read here and nowhere else, so every command (``run --resume``, ``report``,
``compare``, ``merge``, ``history``) applies the same rules to the same file:

- a file it cannot use (empty, not text, not JSON or CSV or Parquet, cut short, of
  another schema version, a key or a column missing or of the wrong type) is refused
  with one line (:class:`~ocsuite.errors.InputError`) naming the file and what
  is wrong;
- a file it can use in part goes on without the bad part and warns once on stderr,
  counting what it left out: the bad lines of ``rows.jsonl`` (not JSON, cut off by a
  kill or a full disk, not a row of a planned case, a second row of one case) and the
  bad rows of ``history.csv`` (cut short, a number that is not one).

The instance and suite files are read by :mod:`ocsuite.problems.instances`.
"""

from __future__ import annotations

import csv
import io
import json
import math
import sys
from dataclasses import MISSING, dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING

from ocsuite.benchmarks.running.records import NUMBER_COLUMNS, SCHEMA_VERSION, Case, Source
from ocsuite.errors import InputError, one_line
from ocsuite.backend import STATUSES

if TYPE_CHECKING:
    import pandas as pd

# the fields of a row that must agree with its case
IDENTITY = ("problem", "instance", "formulation", "backend", "settings", "smoother", "repeat")

_warned: set[str] = set()


def warn(message: str) -> None:
    """One line on stderr, once per process and message: a command that reads a run twice
    (``report`` reads it for the report and for its summary) warns once."""
    if message not in _warned:
        _warned.add(message)
        print(f"ocsuite: warning: {one_line(message)}", file=sys.stderr)


def _plural(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


# -- JSON: run.json and cases.json ------------------------------------------------------


def read_json(path: Path, kind: type | tuple[type, ...]):
    """The JSON document in ``path``, refused in one line unless it is readable UTF-8 JSON of ``kind``."""
    try:
        doc = json.loads(Path(path).read_bytes())
    except OSError as err:
        raise InputError(f"{path}: cannot be read ({err.strerror or type(err).__name__})") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        what = "empty" if isinstance(err, json.JSONDecodeError) and not err.doc.strip() else type(err).__name__
        raise InputError(f"{path}: not a readable JSON file ({what})") from None
    except RecursionError:
        raise InputError(f"{path}: not a readable JSON file (nested too deep)") from None
    kinds = kind if isinstance(kind, tuple) else (kind,)
    if not isinstance(doc, kinds):
        raise InputError(f"{path}: expected a JSON {' or '.join(k.__name__ for k in kinds)}, got a {type(doc).__name__}")
    return doc


def _schema(path: Path, found) -> None:
    if found != SCHEMA_VERSION:
        raise InputError(f"{path}: a run directory of schema version {found}; this ocsuite reads schema version "
                         f"{SCHEMA_VERSION} only (run the suite again)")


_STR = (str,)
_OPT_STR = (str, type(None))
_INT = (int,)
# the keys of run.json that the commands read, and the types they must have where present
RUN_INFO_TYPES: dict[str, tuple[type, ...]] = {
    "run_id": _STR, "suite": _OPT_STR, "started_utc": _OPT_STR, "git_commit": _OPT_STR, "git_dirty": (bool, type(None)),
    "suite_hash": _OPT_STR, "shard": _OPT_STR, "command": (list,), "plugins": (list,), "history": (bool, type(None)),
    "complete": (bool,), "cases_planned": _INT, "cases_done": _INT, "plan_hash": _OPT_STR, "plan_cases": (int, type(None)),
    "merged_from": (list,), "shards_missing": (list,), "threads": (dict,), "packages": (dict,), "resumed": (list,),
    "ocsuite_version": _OPT_STR,
}


def read_run_info(directory: Path) -> dict:
    """``run.json`` of a run directory: a JSON object of this schema version whose keys have their types."""
    path = Path(directory) / "run.json"
    doc = read_json(path, dict)
    _schema(path, doc.get("schema_version", 1))
    for key, kinds in RUN_INFO_TYPES.items():
        value = doc.get(key)
        if key in doc and (not isinstance(value, kinds) or (isinstance(value, bool) and bool not in kinds)):
            raise InputError(f"{path}: {key}: expected {' or '.join(k.__name__ for k in kinds)}, got {type(value).__name__}")
    if not all(isinstance(part, str) for part in doc.get("command", [])):
        raise InputError(f"{path}: command: expected a list of strings")
    if not all(isinstance(part, dict) for part in doc.get("merged_from", [])):
        raise InputError(f"{path}: merged_from: expected a list of objects")
    return doc


def _field_types() -> dict[str, tuple[type, ...]]:
    names = {"str": _STR, "int": _INT, "float": (int, float), "bool": (bool,), "str | None": _OPT_STR,
             "int | None": (int, type(None))}
    return {f.name: names[str(f.type)] for f in fields(Case)}


CASE_TYPES = _field_types()
_REQUIRED_CASE = tuple(f.name for f in fields(Case) if f.default is MISSING and f.default_factory is MISSING)


@dataclass(frozen=True)
class Matrix:
    """``cases.json``: the planned cases and the instance files they read."""

    cases: list[Case]
    sources: dict[str, Source]


def _case(path: Path, index: int, doc) -> Case:
    if not isinstance(doc, dict):
        raise InputError(f"{path}: cases[{index}]: expected an object")
    for name in _REQUIRED_CASE:
        if name not in doc:
            raise InputError(f"{path}: cases[{index}]: no {name!r}; expected cases of schema version {SCHEMA_VERSION}")
    for name, kinds in CASE_TYPES.items():
        value = doc.get(name)
        if name in doc and (not isinstance(value, kinds) or (isinstance(value, bool) and bool not in kinds)):
            raise InputError(f"{path}: cases[{index}].{name}: expected {' or '.join(k.__name__ for k in kinds)}, "
                             f"got {type(value).__name__}")
    return Case.from_dict(doc)


def read_matrix(directory: Path) -> Matrix:
    """``cases.json`` of a run directory, refused in one line unless it is a non-empty list of
    well-typed cases of this schema version with their sources (a path and a SHA-256 each)."""
    path = Path(directory) / "cases.json"
    doc = read_json(path, (dict, list))
    _schema(path, doc.get("schema_version", 1) if isinstance(doc, dict) else 1)
    cases = doc.get("cases")
    if not isinstance(cases, list) or not cases:
        raise InputError(f"{path}: expected a non-empty list of cases")
    sources = doc.get("sources", {})
    if not isinstance(sources, dict) or not all(
            isinstance(s, dict) and isinstance(s.get("path"), str) and isinstance(s.get("sha256"), str) for s in sources.values()):
        raise InputError(f"{path}: expected sources with a path and a sha256 each")
    return Matrix([_case(path, k, c) for k, c in enumerate(cases)],
                  {name: Source(name, s["path"], s["sha256"]) for name, s in sources.items()})


# -- rows.jsonl ------------------------------------------------------------------------------


def _number(value) -> bool:
    return value is None or (isinstance(value, (int, float)) and not isinstance(value, bool))


def row_of_line(line: bytes, planned: dict[str, Case] | None) -> dict | None:
    """The row on one line of rows.jsonl, or None where it is not one: not a whole line
    (cut off by a kill or a full disk), not JSON, not an object with a case id and a
    status, a number or a flag of the wrong type, or (with ``planned``) not a row of a
    planned case."""
    if not line.endswith(b"\n"):
        return None
    try:
        row = json.loads(line)
    except (ValueError, RecursionError):  # not JSON, not UTF-8, or nested past the parser
        return None
    if not isinstance(row, dict) or not isinstance(row.get("case_id"), str) or row.get("status") not in STATUSES:
        return None
    if not all(_number(row.get(name)) for name in NUMBER_COLUMNS):
        return None
    if not all(isinstance(row[name], bool) for name in ("verified", "success") if name in row):
        return None
    if planned is None:
        if not all(isinstance(row.get(name, ""), str) for name in IDENTITY[:-1]) or not isinstance(row.get("repeat", 0), int):
            return None
        return row
    case = planned.get(row["case_id"])
    if case is None or any(key in row and row[key] != getattr(case, key) for key in IDENTITY):
        return None
    return row


def read_row_lines(path: Path, planned: dict[str, Case] | None) -> list[tuple[bytes, dict | None]]:
    """Each line of rows.jsonl with its row, or None for a bad line (a second row of one
    case is a bad line too); nothing where the file is missing."""
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        return []
    except OSError as err:
        raise InputError(f"{path}: cannot be read ({err.strerror or type(err).__name__})") from None
    lines, seen = [], set()
    for line in data.splitlines(keepends=True):
        row = row_of_line(line, planned)
        if row is not None and row["case_id"] in seen:
            row = None
        elif row is not None:
            seen.add(row["case_id"])
        lines.append((line, row))
    return lines


BAD_LINES = "not JSON, cut off, not a row of a planned case, or a second row of one case"


def bad_lines_left_out(path: Path, count: int, directory: Path) -> str:
    """The warning of a reader that leaves bad lines of rows.jsonl out (without moving them)."""
    return (f"{path}: left out {_plural(count, 'bad line')} ({BAD_LINES}); "
            f"ocsuite run --resume {directory} moves them to rows.quarantine.jsonl and runs their cases again")


# -- results.parquet -------------------------------------------------------------------------

# what every reader of a results table uses
TABLE_COLUMNS = ("case_id", "problem", "instance", "formulation", "backend", "settings", "smoother", "repeat",
                 "status", "verified", "success", "objective", "solve_time_s")


def read_results_table(path: Path) -> pd.DataFrame:
    """``results.parquet``: refused in one line where it is cut short or not Parquet, or
    lacks a column the readers use, or holds a value of the wrong type there."""
    import pandas as pd
    import pyarrow

    expected = "expected the results.parquet that ocsuite run writes"
    try:
        frame = pd.read_parquet(path)
    except (pyarrow.ArrowException, OSError) as err:
        detail = "cut short or not Parquet" if isinstance(err, pyarrow.ArrowInvalid) else (
            getattr(err, "strerror", None) or type(err).__name__)
        raise InputError(f"{path}: not a readable results table ({detail}); {expected}") from None
    except (KeyError, TypeError, ValueError) as err:
        # what pyarrow's rebuilding of the pandas frame raises where the pandas metadata kept in the
        # file is damaged: not UTF-8, not JSON, or a key of it missing (the data itself read)
        raise InputError(f"{path}: not a readable results table (its pandas metadata is damaged: "
                         f"{type(err).__name__}); {expected}") from None
    return check_table(path, frame)


def check_table(path: Path, frame: pd.DataFrame) -> pd.DataFrame:
    """``frame`` if it has the columns the readers use, of their types; else one line naming ``path``."""
    import pandas as pd

    missing = [c for c in TABLE_COLUMNS if c not in frame.columns]
    if missing:
        raise InputError(f"{path}: not a results table (no column {missing[0]!r})")
    for name in ("verified", "success"):
        if not pd.api.types.is_bool_dtype(frame[name]):
            raise InputError(f"{path}: column {name!r}: expected true or false, got {frame[name].dtype}")
    for name in NUMBER_COLUMNS:
        if name in frame and not (pd.api.types.is_numeric_dtype(frame[name]) and not pd.api.types.is_bool_dtype(frame[name])):
            raise InputError(f"{path}: column {name!r}: expected numbers, got {frame[name].dtype}")
    unknown = sorted(set(map(str, frame.loc[~frame["status"].isin(STATUSES), "status"])))
    if unknown:
        raise InputError(f"{path}: column 'status': {unknown[0]!r} is not a status (expected one of {', '.join(STATUSES)})")
    return frame


# -- history.csv -------------------------------------------------------------------------------

HISTORY_COLUMNS = ["run_id", "started_utc", "git_commit", "git_dirty", "suite", "problem", "settings", "backend", "rows",
                   "success_rate", "false_success_rate", "shifted_geomean_s"]
_NAMED = ("run_id", "started_utc", "suite", "problem", "settings", "backend")


@dataclass
class HistoryFile:
    """A history table as read: its valid rows in the file's order, and the raw text of the rows left out."""

    frame: pd.DataFrame
    bad: list[str]


def _float(text: str, lo: float = -math.inf, hi: float = math.inf, empty: bool = False) -> bool:
    if text == "":
        return empty
    try:
        value = float(text)
    except ValueError:
        return False
    return math.isnan(value) and empty or lo <= value <= hi


def _good_history_row(row: dict[str, str]) -> bool:
    """Whether a history row has every field, a name in each name column and numbers where they belong."""
    return (all(row[name] for name in _NAMED) and row["rows"].isascii() and row["rows"].isdigit() and row["git_dirty"] in ("True", "False", "")
            and _float(row["success_rate"], 0.0, 1.0) and _float(row["false_success_rate"], 0.0, 1.0)
            and _float(row["shifted_geomean_s"], 0.0, empty=True))


def _history_text(path: Path) -> str:
    try:
        data = Path(path).read_bytes()
    except OSError as err:
        raise InputError(f"{path}: cannot be read ({err.strerror or type(err).__name__})") from None
    expected = f"expected a history table (a header {','.join(HISTORY_COLUMNS)} and one row per run, problem, settings and backend)"
    if not data.strip():
        raise InputError(f"{path}: empty; {expected}")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text file (not UTF-8); {expected}") from None
    if "\0" in text:
        raise InputError(f"{path}: not a text file (holds NUL bytes); {expected}")
    return text


def read_history_file(path: Path) -> HistoryFile:
    """A history table, in the file's order. A file that is not one (empty, not text, no
    header with every column) is refused in one line; a row cut short (fewer or more
    fields than the header, or the last line without its line end, as a full disk or a
    kill leaves it) or with a number that is not one is left out, with a warning that
    counts them."""
    import pandas as pd

    text = _history_text(path)
    raw = list(io.StringIO(text, newline=""))
    reader = csv.reader(raw)
    try:
        header = next(reader)
        missing = [c for c in HISTORY_COLUMNS if c not in header]
        if missing:
            raise InputError(f"{path}: not a history table (no column {missing[0]!r})")
        good, bad, start = [], [], reader.line_num
        for record in reader:
            end = reader.line_num
            lines = "".join(raw[start:end])
            start = end
            if not record:
                continue  # a blank line
            cut = not lines.endswith(("\n", "\r"))
            if cut or len(record) != len(header) or not _good_history_row(dict(zip(header, record))):
                bad.append(lines if lines.endswith("\n") else lines + "\n")
            else:
                good.append(record)
    except csv.Error as err:
        raise InputError(f"{path}: not a CSV file ({err})") from None
    if bad:
        warn(f"{path}: left out {_plural(len(bad), 'bad row')} (cut short, or not a number where one belongs); "
             "every other row is kept")
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerows([header, *good])
    buffer.seek(0)
    return HistoryFile(pd.read_csv(buffer, dtype={"git_commit": str, "run_id": str, "suite": str}), bad)


def read_history_table(path: Path) -> pd.DataFrame:
    """The valid rows of a history table, oldest run first (see :func:`read_history_file`)."""
    frame = read_history_file(path).frame
    return frame.sort_values(["started_utc", "run_id"], kind="stable").reset_index(drop=True)
