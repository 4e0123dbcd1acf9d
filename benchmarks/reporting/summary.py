"""The lines a finished run and ``ocsuite report`` print about a run's rows: how many
succeeded, which backends' "solved" the verification refused (false successes, named),
and how many of the failed rows are known limitations with a documented cause."""

from __future__ import annotations

import pandas as pd

from ocsuite.backend import SUCCESS_STATUSES
from ocsuite.benchmarks.reporting.aggregates import NOT_ATTEMPTED
from ocsuite.benchmarks.reporting.limitations import limitation_counts


def _plural(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 'es' if noun.endswith('s') else 's'}"


def false_successes(frame: pd.DataFrame) -> pd.Series:
    """Per backend, its rows whose status says solved and whose answer the problem's model
    refused (largest first)."""
    false = frame[frame["status"].isin(SUCCESS_STATUSES) & ~frame["success"].astype(bool)]
    counts = false.groupby("backend").size()
    return counts.sort_values(ascending=False, kind="stable") if len(counts) else counts


def success_line(frame: pd.DataFrame) -> str:
    """"396 of 440 attempted rows successful (90.0%), 3 false successes (qpsolvers-scs 2,
    casadi-qrsqp 1); 11 not attempted (skipped 11)": the share is of the rows a backend
    attempted (not ``skipped`` or ``unavailable`` ones, which are counted apart)."""
    attempted = frame[~frame["status"].isin(NOT_ATTEMPTED)]
    successful = int(attempted["success"].sum())
    share = f" ({100 * successful / len(attempted):.1f}%)" if len(attempted) else ""
    others = frame["status"][frame["status"].isin(NOT_ATTEMPTED)].value_counts().sort_index()
    not_attempted = (f"; {len(frame) - len(attempted)} not attempted ("
                     + ", ".join(f"{status} {n}" for status, n in others.items()) + ")") if len(others) else ""
    false = false_successes(frame)
    named = ""
    if len(false):
        named = (f", {_plural(int(false.sum()), 'false success')} ("
                 + ", ".join(f"{backend} {n}" for backend, n in false.items()) + ")")
    return f"{successful} of {len(attempted)} attempted rows successful{share}{named}{not_attempted}"


def limitations_line(frame: pd.DataFrame) -> str | None:
    """How many failed rows (attempted, not successful) a known limitation covers, where
    their causes are; None for a run without failed rows."""
    counts = limitation_counts(frame)
    if counts.empty:
        return None
    failed, known = int(counts["failed"].sum()), int(counts["known limitations"].sum())
    where = "the report's \"Known limitations\", tables/known-limitations.csv"
    if known == failed:
        return f"all {failed} failed rows are known limitations, each with its cause: {where}"
    triaged = f"{known} of the {failed} failed rows are known limitations, each with its cause"
    return f"{triaged}; {failed - known} not triaged: {where}"
