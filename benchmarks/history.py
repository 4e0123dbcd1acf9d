"""The history table: one summary per run of a suite that keeps history (``history =
true`` in the suite file, as ``nightly`` does), appended when the run completes.

It lives in the results store, the directory that holds the run directories
(``results/runs/history.csv`` by default), one row per run, problem, settings profile
and backend: the run's id, start time and commit, and the aggregates of
:mod:`benchmarks.aggregates`. A run appended again (a resumed run that completes)
replaces its earlier rows. ``ocsuite report`` draws the trend from the runs of the
same suite up to the reported one.
"""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd

from ocsuite.benchmarks.aggregates import aggregate_table
from ocsuite.benchmarks.store import load_results

FILE_NAME = "history.csv"
COLUMNS = ["run_id", "started_utc", "git_commit", "git_dirty", "suite", "problem", "settings", "backend", "rows",
           "success_rate", "false_success_rate", "shifted_geomean_s"]


def history_path(run_dir: Path) -> Path:
    return Path(run_dir).resolve().parent / FILE_NAME


def summarise(run_dir: Path) -> pd.DataFrame:
    frame, info = load_results(run_dir)
    parts = []
    for problem, group in frame.groupby("problem", sort=True):
        table = aggregate_table(group)
        if len(table):
            parts.append(table.assign(problem=problem))
    summary = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=COLUMNS)
    summary = summary.assign(run_id=info.get("run_id"), started_utc=info.get("started_utc"),
                             git_commit=info.get("git_commit"), git_dirty=info.get("git_dirty"), suite=info.get("suite"))
    return summary[COLUMNS]


def append_history(run_dir: Path) -> Path:
    """Add the run's summary to the history table beside it (atomically); return its path."""
    path = history_path(run_dir)
    summary = summarise(run_dir)
    if path.is_file():
        old = pd.read_csv(path)
        summary = pd.concat([old[~old["run_id"].isin(summary["run_id"])], summary], ignore_index=True)
    tmp = path.with_suffix(".csv.tmp")
    summary.to_csv(tmp, index=False, lineterminator="\n")
    os.replace(tmp, path)
    return path


def read_history(run_dir: Path, info: dict) -> pd.DataFrame | None:
    """The runs of this run's suite in the history beside it, up to and including this run, oldest first."""
    path = history_path(run_dir)
    if not path.is_file():
        return None
    history = pd.read_csv(path, dtype={"git_commit": str})
    history = history[history["suite"] == info.get("suite")]
    if info.get("run_id") not in set(history["run_id"]):
        return None
    history = history.sort_values(["started_utc", "run_id"], kind="stable")
    order = list(dict.fromkeys(history["run_id"]))
    history = history[history["run_id"].isin(order[: order.index(info["run_id"]) + 1])]
    return history.reset_index(drop=True)
