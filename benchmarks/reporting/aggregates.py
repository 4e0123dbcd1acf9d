"""Aggregates over a run, per problem and settings profile (qpbenchmark's conventions),
over the rows each backend attempted (not ``unavailable`` or ``skipped`` ones).

- success rate, and the false-success rate: rows whose backend reported ``optimal`` or
  ``feasible`` but whose answer the problem's verification rejected;
- the shifted geometric mean of solve times, exp(mean(log(t + shift))) - shift, with a
  shift of 1 ms (the solves here take 0.01 ms to seconds: the shift keeps the fastest
  ones from dominating the mean), each failed row charged its case's time limit, and the
  ratio to the best backend;
- Dolan-More performance profiles, per settings profile: a case is every key column but
  the backend (problem, instance, formulation, settings, smoother); its repeats are
  reduced to their median solve time first, a failed repeat counting as infinitely
  slow (so a case most of whose repeats fail is a failure, charged infinity as Dolan
  and More do). For every backend, the share of the cases it attempted whose time is
  within tau times the fastest backend's on that case. A backend is judged on the cases
  it was run on (the suites leave slow pairs out of some instances), so every share is
  in [0, 1] and the share at tau = 1 is the share of its cases it wins (ties count for
  every tied backend).

- the median and the largest peak resident memory of the rows (``peak_rss_mb``, MiB),
  NaN where no row has one (a run written before the column, or every row crashed).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ocsuite.backend import SUCCESS_STATUSES

SHIFT_S = 1e-3
# rows that are no attempt of the backend: it is not installed, or the smoother had nothing to do
NOT_ATTEMPTED = ("unavailable", "skipped")
PROFILE_CASE = ["problem", "instance", "formulation", "settings", "smoother"]


def shifted_geometric_mean(times, shift: float = SHIFT_S) -> float:
    times = np.asarray(times, dtype=float)
    return float(np.exp(np.mean(np.log(times + shift))) - shift)


def charged_times(frame: pd.DataFrame) -> pd.Series:
    """Solve time of successful rows; a failure costs its case's time limit."""
    limit = frame["timeout_s"].fillna(60.0) if "timeout_s" in frame else pd.Series(60.0, index=frame.index)
    return frame["solve_time_s"].where(frame["success"], limit).fillna(limit)


def aggregate_table(frame: pd.DataFrame) -> pd.DataFrame:
    rows = []
    frame = frame[~frame["status"].isin(NOT_ATTEMPTED)]
    for (settings, backend), g in frame.groupby(["settings", "backend"], sort=True):
        reported = g["status"].isin(SUCCESS_STATUSES)
        peak = pd.to_numeric(g["peak_rss_mb"], errors="coerce").dropna() if "peak_rss_mb" in g else pd.Series(dtype=float)
        rows.append({"settings": settings, "backend": backend, "rows": len(g),
                     "success_rate": float(g["success"].mean()),
                     "false_success_rate": float((reported & ~g["verified"]).mean()),
                     "shifted_geomean_s": shifted_geometric_mean(charged_times(g)),
                     "peak_rss_mb_median": float(peak.median()) if len(peak) else np.nan,
                     "peak_rss_mb_max": float(peak.max()) if len(peak) else np.nan})
    table = pd.DataFrame(rows)
    if len(table):
        best = table.groupby("settings")["shifted_geomean_s"].transform("min")
        table["relative_to_best"] = table["shifted_geomean_s"] / best
    return table


def case_times(frame: pd.DataFrame) -> pd.DataFrame:
    """Per case and backend (attempted rows only): the median over repeats of the solve
    time, a failed repeat counting as infinity."""
    frame = frame[~frame["status"].isin(NOT_ATTEMPTED)]
    times = frame["solve_time_s"].where(frame["success"], np.inf).fillna(np.inf)
    keys = [c for c in PROFILE_CASE if c in frame] + ["backend"]
    return times.groupby([frame[c] for c in keys], sort=True).median().rename("time").reset_index()


def performance_profiles(frame: pd.DataFrame, taus: np.ndarray) -> pd.DataFrame:
    """Columns settings, backend, tau, share: the Dolan-More profile of each backend
    within each settings profile (see the module's docstring)."""
    times = case_times(frame)
    columns = ["settings", "backend", "tau", "share"]
    if times.empty:
        return pd.DataFrame(columns=columns)
    case = [c for c in PROFILE_CASE if c in times]
    best = times.groupby(case)["time"].transform("min")
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(np.isfinite(times["time"]), times["time"] / best, np.inf)
    ratio = np.where((times["time"] == best) & np.isfinite(best), 1.0, ratio)  # ties and zero times
    times = times.assign(ratio=ratio)
    parts = []
    for (settings, backend), g in times.groupby(["settings", "backend"], sort=True):
        r = np.sort(g["ratio"].to_numpy())
        share = np.searchsorted(r, np.asarray(taus, dtype=float), side="right") / len(r)
        parts.append(pd.DataFrame({"settings": settings, "backend": backend, "tau": taus, "share": share}))
    return pd.concat(parts, ignore_index=True)[columns]
