"""The history table: one summary per run of a suite that keeps history (``history =
true`` in the suite file, as ``nightly`` does), appended when the run completes.

It lives in the results store, the directory that holds the run directories
(``results/runs/history.csv`` by default), one row per run, problem, settings profile
and backend: the run's id, start time and commit, and the aggregates of
:mod:`benchmarks.aggregates`. A run appended again (a resumed run that completes)
replaces its earlier rows. ``ocsuite report`` draws the trend from the runs of the
same suite up to the reported one.

Step detection (:func:`changes`), after asv's: each (suite, problem, settings, backend)
series is fitted by a piecewise-constant function, the least-squares fit with a penalty
per segment (optimal partitioning, exact), on log time and on the success rate. The
penalty grows with the noise, estimated robustly from the differences of successive
runs, so noise alone rarely opens a segment; a change is reported where a segment
starts, at the first run of the new level, when it is also larger than a minimum.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ocsuite.benchmarks.reporting import document
from ocsuite.benchmarks.reporting.aggregates import aggregate_table
from ocsuite.benchmarks.reporting.scaling import solve_slopes
from ocsuite.benchmarks.reporting.figures import commit_label
from ocsuite.benchmarks.running.readers import HISTORY_COLUMNS, read_history_file, read_history_table, warn
from ocsuite.benchmarks.running.store import WriteFailed, load_results, write_text_atomic
from ocsuite.errors import InputError

FILE_NAME = "history.csv"
QUARANTINE_NAME = "history.quarantine.csv"  # the bad rows an append moved out of the table
COLUMNS = HISTORY_COLUMNS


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
    slopes = solve_slopes(frame)
    if len(slopes):  # a run with sizes (the scaling suite): the slope of solve time against size, watched too
        summary = summary.merge(slopes, on=["problem", "settings", "backend"], how="left")
        return summary[[*COLUMNS, "solve_time_slope"]]
    return summary[COLUMNS]


def append_history(run_dir: Path) -> Path:
    """Add the run's summary to the history table beside it (atomically); return its path.
    A table that is not a history table is refused and left alone; the bad rows of one (cut
    short, not numbers) are moved to ``history.quarantine.csv`` beside it, never dropped."""
    path = history_path(run_dir)
    summary = summarise(run_dir)
    if path.exists():
        try:
            old = read_history_file(path)
        except InputError as err:
            raise InputError(f"{err}; the run's summary was not added to it (the run directory is complete)") from None
        if old.bad:
            quarantine = path.with_name(QUARANTINE_NAME)
            try:
                with quarantine.open("a", encoding="utf-8") as fh:
                    fh.write("".join(old.bad))
            except OSError as err:
                raise WriteFailed(quarantine, err) from None
            warn(f"{path}: moved {len(old.bad)} bad row{'s' if len(old.bad) != 1 else ''} to {quarantine}")
        frame = old.frame
        summary = pd.concat([frame[~frame["run_id"].isin(summary["run_id"])], summary], ignore_index=True)
    write_text_atomic(path, summary.to_csv(index=False, lineterminator="\n"))
    return path


def read_history(run_dir: Path, info: dict) -> pd.DataFrame | None:
    """The runs of this run's suite in the history beside it, up to and including this run, oldest first."""
    path = history_path(run_dir)
    if not path.is_file():
        return None
    history = load_history(path)
    history = history[history["suite"] == info.get("suite")]
    if info.get("run_id") not in set(history["run_id"]):
        return None
    order = list(dict.fromkeys(history["run_id"]))
    history = history[history["run_id"].isin(order[: order.index(info["run_id"]) + 1])]
    return history.reset_index(drop=True)


def load_history(path: Path) -> pd.DataFrame:
    """A history table, oldest run first (:func:`benchmarks.readers.read_history_file`: refused in
    one line where it is not one; its bad rows left out with a warning)."""
    return read_history_table(path)


@dataclass(frozen=True)
class Metric:
    column: str
    log: bool  # fit log(value) (a time) or the value itself (a rate)
    noise_floor: float  # the least noise assumed, in the fitted scale
    min_change: float  # the least change reported, in the fitted scale


METRICS = {
    # x1.25, as ocsuite compare's --factor
    "time": Metric("shifted_geomean_s", log=True, noise_floor=math.log(1.02), min_change=math.log(1.25)),
    "success": Metric("success_rate", log=False, noise_floor=0.02, min_change=0.05),
    # the slope of solve time against size (runs with sizes only): a step of 0.2 or more
    "slope": Metric("solve_time_slope", log=False, noise_floor=0.05, min_change=0.2),
}
# the penalty per segment, in units of noise variance x ln(runs): asv's information criterion
# counts 4 degrees of freedom per breakpoint
PENALTY = 4.0
CHANGE_COLUMNS = ["suite", "problem", "settings", "backend", "metric", "before", "after", "factor",
                  "run_id", "git_commit", "git_dirty", "started_utc"]


def segment_starts(y: np.ndarray, penalty: float) -> list[int]:
    """Optimal partitioning (Jackson et al. 2005): the start indices of the segments of the
    piecewise-constant fit of ``y`` that minimises the squared error plus ``penalty`` per segment."""
    n = len(y)
    s1 = np.concatenate([[0.0], np.cumsum(y)])
    s2 = np.concatenate([[0.0], np.cumsum(np.square(y))])
    best = np.empty(n + 1)  # best[j]: the least cost of y[:j]
    best[0] = -penalty  # the first segment is free
    start = np.zeros(n + 1, dtype=int)  # start[j]: where the last segment of that fit of y[:j] starts
    for j in range(1, n + 1):
        i = np.arange(j)
        cost = best[:j] + penalty + (s2[j] - s2[i]) - np.square(s1[j] - s1[i]) / (j - i)
        start[j] = int(np.argmin(cost))
        best[j] = cost[start[j]]
    starts, j = [], n
    while j > 0:
        starts.append(int(start[j]))
        j = start[j]
    return starts[::-1]


def noise(y: np.ndarray) -> float:
    """A robust standard deviation of the noise of ``y``: from the median absolute difference of
    successive values, which a few steps hardly move."""
    if len(y) < 2:
        return 0.0
    return float(1.4826 * np.median(np.abs(np.diff(y))) / math.sqrt(2.0))


def _steps(y: np.ndarray, sigma: float, metric: Metric) -> list[tuple[int, float, float]]:
    """``(index, level before, level after)`` of each step of the fit larger than the metric's minimum."""
    if len(y) < 2:
        return []
    starts = segment_starts(y, PENALTY * sigma**2 * math.log(len(y)))
    levels = [float(y[a:b].mean()) for a, b in zip(starts, [*starts[1:], len(y)])]
    least = metric.min_change * (1 - 1e-9)  # a change of exactly the minimum (100% -> 95%) counts despite rounding
    return [(starts[k], levels[k - 1], levels[k]) for k in range(1, len(starts)) if abs(levels[k] - levels[k - 1]) >= least]


def changes(history: pd.DataFrame) -> pd.DataFrame:
    """The steps of every series of the history (``CHANGE_COLUMNS``; before and after in seconds or
    as rates, factor = after / before), in run order. A series' noise is taken to be at least the
    median noise of the suite's series of the same metric (one machine's run-to-run noise, which a
    short series estimates badly) and at least the metric's floor."""
    history = history.sort_values(["started_utc", "run_id"], kind="stable")
    found = []
    for suite, runs in history.groupby("suite", sort=True):
        order = {run: k for k, run in enumerate(dict.fromkeys(runs["run_id"]))}
        for name, metric in METRICS.items():
            if metric.column not in runs:  # a history from before the column (or of runs without sizes)
                continue
            series = []
            for key, group in runs.groupby(["problem", "settings", "backend"], sort=True):
                values = group[metric.column].astype(float)
                group = group[np.isfinite(values) & (values > 0 if metric.log else True)]
                y = group[metric.column].to_numpy(float)
                series.append((key, group, np.log(y) if metric.log else y))
            typical = float(np.median([noise(y) for _, _, y in series])) if series else 0.0
            for key, group, y in series:
                sigma = max(noise(y), typical, metric.noise_floor)
                for index, before, after in _steps(y, sigma, metric):
                    run = group.iloc[index]
                    before, after = (math.exp(before), math.exp(after)) if metric.log else (before, after)
                    found.append([suite, *key, name, before, after, after / before if before else math.inf, run.run_id,
                                  run.git_commit, run.git_dirty, run.started_utc, order[run.run_id]])
    frame = pd.DataFrame(found, columns=[*CHANGE_COLUMNS, "order"])
    return frame.sort_values(["suite", "order", "problem", "settings", "backend", "metric"]).drop(columns="order").reset_index(drop=True)


def since(history: pd.DataFrame, found: pd.DataFrame, commit: str) -> pd.DataFrame:
    """The changes at runs after the last run of ``commit`` (a unique prefix of its hash)."""
    prefix = commit.strip().lower()
    commits = history["git_commit"].fillna("").str.lower()
    matching = sorted(set(commits[commits.str.startswith(prefix)])) if prefix else []
    if len(matching) != 1:
        what = f"commit {commit!r} matches {len(matching)} commits" if matching else f"no run of commit {commit!r}"
        raise InputError(f"--since: {what} in the history table (expected a unique prefix of a run's commit)")
    history = history.sort_values(["started_utc", "run_id"], kind="stable")
    runs = list(dict.fromkeys(history["run_id"]))
    last = max(runs.index(r) for r in history.loc[commits == matching[0], "run_id"])
    return found[found["run_id"].isin(runs[last + 1:])].reset_index(drop=True)


def _value(metric: str, value: float) -> str:
    if metric == "success":
        return f"{100 * value:.1f}%"
    if metric == "slope":
        return f"{value:.2f}"
    return f"{value * 1e3:.3g} ms" if value < 1 else f"{value:.3g} s"


def change_rows(found: pd.DataFrame) -> list[list[str]]:
    """The changes as display strings: problem, settings, backend, metric, before -> after, factor,
    run, commit, date."""
    return [[c.problem, c.settings, c.backend, c.metric, f"{_value(c.metric, c.before)} -> {_value(c.metric, c.after)}",
             f"x{c.factor:.3g}" if math.isfinite(c.factor) else "-", c.run_id, commit_label(c.git_commit, c.git_dirty),
             str(c.started_utc)[:16].replace("T", " ")] for c in found.itertuples()]


CHANGE_HEADER = ["problem", "settings", "backend", "metric", "before -> after", "factor", "run", "commit", "date (UTC)"]


def change_blocks(history: pd.DataFrame) -> list:
    """The report's table of the changes in the history up to the reported run."""
    return [document.Heading(3, "Changes"),
            document.Text("Steps that the piecewise-constant fit of each series (penalised least squares, as asv's step "
                          "detection) finds beyond the run-to-run noise: in the shifted geometric mean of solve time by "
                          f"x{math.exp(METRICS['time'].min_change):.2f} or more, in the success rate by "
                          f"{100 * METRICS['success'].min_change:.0f} points or more, in the slope of solve time against size (runs "
                          f"with sizes) by {METRICS['slope'].min_change:g} or more; each at the first run of the new level."),
            document.table("history-changes", CHANGE_HEADER, change_rows(changes(history)))]
