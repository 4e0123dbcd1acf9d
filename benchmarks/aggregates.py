"""Aggregates over a run, per problem and settings profile (qpbenchmark's conventions),
over the rows each backend attempted (not ``unavailable`` or ``skipped`` ones).

- success rate, and the false-success rate: rows whose backend reported ``optimal`` or
  ``feasible`` but whose answer the problem's verification rejected;
- the shifted geometric mean of solve times, exp(mean(log(t + shift))) - shift, with a
  shift of 1 ms (the solves here take 0.01 ms to seconds: the shift keeps the fastest
  ones from dominating the mean), each failed row charged its case's time limit, and the
  ratio to the best backend;
- Dolan-More performance profiles: for every backend the share of cases (instance,
  formulation, smoother, repeat) it solves within a factor tau of the fastest backend
  on that case; failures never count.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

SHIFT_S = 1e-3
# rows that are no attempt of the backend: it is not installed, or the smoother had nothing to do
NOT_ATTEMPTED = ("unavailable", "skipped")
CASE = ["instance", "formulation", "smoother", "repeat"]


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
        reported = g["status"].isin(["optimal", "feasible"])
        rows.append({"settings": settings, "backend": backend, "rows": len(g),
                     "success_rate": float(g["success"].mean()),
                     "false_success_rate": float((reported & ~g["verified"]).mean()),
                     "shifted_geomean_s": shifted_geometric_mean(charged_times(g))})
    table = pd.DataFrame(rows)
    if len(table):
        best = table.groupby("settings")["shifted_geomean_s"].transform("min")
        table["relative_to_best"] = table["shifted_geomean_s"] / best
    return table


def performance_profiles(frame: pd.DataFrame, taus: np.ndarray) -> dict[str, np.ndarray]:
    """backend -> share of cases solved within tau x the best backend's time, per tau."""
    frame = frame[~frame["status"].isin(NOT_ATTEMPTED)]
    ok = frame[frame["success"]]
    if ok.empty:
        return {}
    best = ok.groupby(CASE)["solve_time_s"].min().rename("best")
    cases = frame.groupby(CASE).ngroups
    out = {}
    for backend, g in frame.groupby("backend", sort=True):
        solved = g[g["success"]].join(best, on=CASE)
        ratios = (solved["solve_time_s"] / solved["best"]).to_numpy()
        out[backend] = np.array([np.sum(ratios <= tau) / cases for tau in taus])
    return out
