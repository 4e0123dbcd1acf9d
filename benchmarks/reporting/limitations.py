"""Known limitations: why a (problem, backend, settings) cell of a run is below 100% success.

Every cause the suite has found is written down once, in the ``known_limitations.toml``
of the paper package it concerns (``Problem.known_limitations_file``): which rows it covers (glob patterns on problem,
backend, settings, instance, formulation and status), whose it is (``solver``: a limit or
defect of the solver, with its own evidence; ``formulation``: a formulation the solver
cannot accept, kept on purpose; ``suite``: a fault of ours not yet fixed), the
explanation and the evidence (a solver message, a counterexample, a documented
requirement). The report joins every failed row of a run with the first entry that
covers it, as qpbenchmark lists its known issues; failed rows that no entry covers are
listed as "not triaged".
"""

from __future__ import annotations

import fnmatch
from functools import lru_cache
from pathlib import Path

import pandas as pd

from ocsuite.benchmarks.reporting import document
from ocsuite.benchmarks.reporting.aggregates import NOT_ATTEMPTED
from ocsuite.problems.instances import read_toml, validate
from ocsuite.backend import SUCCESS_STATUSES

CAUSES = ("solver", "formulation", "suite")
_patterns = {"type": "array", "minItems": 1, "items": {"type": "string", "minLength": 1}}
SCHEMA = {
    "type": "object", "additionalProperties": False, "required": ["limitation"],
    "properties": {"limitation": {"type": "array", "items": {
        "type": "object", "additionalProperties": False,
        "required": ["id", "problems", "backends", "cause", "explanation", "evidence"],
        "properties": {
            "id": {"type": "string", "minLength": 1},
            "problems": _patterns,
            "backends": _patterns, "settings": _patterns, "instances": _patterns,
            "formulations": _patterns, "statuses": _patterns,
            "cause": {"enum": list(CAUSES)},
            "explanation": {"type": "string", "minLength": 1},
            "evidence": {"type": "string", "minLength": 1},
        }}}},
}


@lru_cache(maxsize=None)
def read_limitations(path: Path) -> tuple[dict, ...]:
    doc = read_toml(path)
    validate(doc, SCHEMA, path)
    return tuple(doc["limitation"])


def known_limitations(problem_names: set[str] | None = None) -> tuple[dict, ...]:
    """Every registered problem's known limitations, or those of ``problem_names`` (each file
    once, in registry order)."""
    from ocsuite.problems import problems

    files = dict.fromkeys(p.known_limitations_file() for name, p in problems().items()
                          if problem_names is None or name in problem_names)
    return tuple(item for path in files if path is not None for item in read_limitations(path))


def _matches(patterns: list[str] | None, value) -> bool:
    return patterns is None or any(fnmatch.fnmatchcase(str(value), p) for p in patterns)


def covering(row, limitations: tuple[dict, ...]) -> dict | None:
    """The first limitation that covers a failed row, or None."""
    for item in limitations:
        if (_matches(item["problems"], row.problem) and _matches(item["backends"], row.backend)
                and _matches(item.get("settings"), row.settings) and _matches(item.get("instances"), row.instance)
                and _matches(item.get("formulations"), row.formulation) and _matches(item.get("statuses"), row.status)):
            return item
    return None


def limitations_frame(frame: pd.DataFrame, limitations: tuple[dict, ...] | None = None) -> pd.DataFrame:
    """One row per cell and cause: the failed rows of every cell below 100% success."""
    limitations = known_limitations(set(frame["problem"])) if limitations is None else limitations
    attempted = frame[~frame["status"].isin(NOT_ATTEMPTED)]
    out = []
    for (problem, backend, settings), cell in attempted.groupby(["problem", "backend", "settings"], sort=True):
        failed = cell[~cell["success"]]
        if failed.empty:
            continue
        keys = failed[["problem", "backend", "settings", "instance", "formulation", "status"]]  # what covering() reads (faster)
        ids = [(covering(r, limitations) or {}).get("id", "") for r in keys.itertuples()]
        for lid, rows in failed.groupby(pd.Series(ids, index=failed.index), sort=True):
            item = next((x for x in limitations if x["id"] == lid), None)
            statuses = rows["status"].value_counts()
            reported = int(rows["status"].isin(SUCCESS_STATUSES).sum())
            # a message's first line is its summary (the whole text of an exception follows it)
            message = rows["message"].fillna("").str.split("\n", n=1).str[0].value_counts().index[0] if "message" in rows else ""
            out.append({
                "problem": problem, "backend": backend, "settings": settings,
                "failed": f"{len(rows)}/{len(cell)}",
                "statuses": ", ".join(f"{s} {int(n)}" for s, n in sorted(statuses.items()))
                            + (f" ({reported} reported solved, rejected by verification)" if reported else ""),
                "cause": f"{item['cause']}: {item['explanation']}" if item else "not triaged",
                "evidence": (item["evidence"] + "; " if item else "") + f"most common message: {message or '-'}",
                "id": lid or "-",
            })
    return pd.DataFrame(out, columns=["problem", "backend", "settings", "failed", "statuses", "cause", "evidence", "id"])


def limitations_table(frame: pd.DataFrame) -> document.Table:
    table = limitations_frame(frame)
    return document.table("known-limitations", list(table.columns), table.astype(str).values.tolist())


def limitation_counts(frame: pd.DataFrame) -> pd.DataFrame:
    """Per problem: the failed rows (attempted, not successful), those a known limitation
    covers, and those none covers (not triaged)."""
    limitations = known_limitations(set(frame["problem"]))
    failed = frame[~frame["status"].isin(NOT_ATTEMPTED) & ~frame["success"].astype(bool)]
    out = []
    for problem, g in failed.groupby("problem", sort=True):
        keys = g[["problem", "backend", "settings", "instance", "formulation", "status"]]
        known = sum(covering(row, limitations) is not None for row in keys.itertuples())
        out.append({"problem": problem, "failed": len(g), "known limitations": known, "not triaged": len(g) - known})
    return pd.DataFrame(out, columns=["problem", "failed", "known limitations", "not triaged"])
