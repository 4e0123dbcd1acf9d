"""The claims table: the claims each registered problem checks (``Problem.claims``), the
paper's value, the suite's value, a verdict; and the helpers the paper packages use.

Each claim names where the paper makes it, states it, gives the printed value, and
computes the suite's value from a run's rows (or from the model where the claim is a
property of the model alone, such as a cone's volume fraction). A claim whose rows the
run does not have is ``not run``. The verdicts are the comparison rule written beside
each claim; nothing here is tuned to make a claim hold.
"""

from __future__ import annotations

from fnmatch import fnmatchcase

import pandas as pd

from ocsuite.benchmarks import document


def rows_of(frame: pd.DataFrame, problem: str, instance: str, *, formulations: tuple[str, ...] = (),
          backend: str | None = None, smoother: str = "none", successful: bool = True) -> pd.DataFrame:
    """Rows of one problem whose instance matches the glob ``instance`` (successful ones by default).

    A successful row counts for a claim only if it passed the instance file's own
    tolerances (``tolerance_scale`` at most 1): a settings profile judged more loosely
    (the QP solvers' ``default``, at what their own defaults promise) ranks solvers, it
    does not support a paper's claim."""
    rows = frame[frame["problem"] == problem]
    rows = rows[rows["instance"].isin([name for name in rows["instance"].unique() if fnmatchcase(name, instance)])]
    if smoother is not None:
        rows = rows[rows["smoother"] == smoother]
    if formulations:
        rows = rows[rows["formulation"].isin(formulations)]
    if backend is not None:
        rows = rows[rows["backend"] == backend]
    if not successful:
        return rows
    rows = rows[rows["success"]]
    if "tolerance_scale" in rows:
        rows = rows[rows["tolerance_scale"].fillna(1.0) <= 1.0]
    return rows


def has_metrics(rows: pd.DataFrame, *metrics: str) -> bool:
    return len(rows) > 0 and all(f"metric_{m}" in rows and rows[f"metric_{m}"].notna().any() for m in metrics)


def fmt(value: float) -> str:
    return f"{value:.4g}"


def claims_table(frame: pd.DataFrame) -> document.Table:
    """Every registered problem's claims, in registry order, judged on the run's rows."""
    from ocsuite.problems import problems

    rows = []
    for problem in problems().values():
        for claim in problem.claims():
            result = claim.check(frame)
            if result is None:
                suite_value, verdict = "-", "not run"
            else:
                suite_value, reproduced = result
                verdict = "yes" if reproduced else "no"
            note = claim.cause() if verdict == "no" and claim.cause is not None else ""
            rows.append([claim.key, problem.name, claim.paper, claim.statement, claim.paper_value, suite_value, claim.rule, verdict, note])
    return document.table("claims", ["claim", "problem", "paper", "statement", "paper value", "suite value", "rule", "reproduced",
                                     "note"], rows)
