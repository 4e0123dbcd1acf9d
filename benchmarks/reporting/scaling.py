"""Cost against problem size: per problem, formulation, backend and settings profile with
rows at two sizes or more, the median build time, solve time, iterations and peak memory
at each size, the slope of each against size on log-log axes between consecutive sizes,
and the slope over the whole range with its 95% interval from the repeats (a least-squares
fit of log cost on log size over every successful row)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from ocsuite import document
from ocsuite.plotting import backend_colour, pyplot, safe_name, save

#: what the slopes are taken of: (column, label); build time is the case's first row's (one build a size)
MEASURES = (("build_time_s", "build time (s)"), ("solve_time_s", "solve time (s)"), ("iterations", "iterations"),
            ("peak_rss_mb", "peak memory (MB)"))
KEYS = ["problem", "formulation", "backend", "settings"]


def _fit(sizes: np.ndarray, values: np.ndarray) -> tuple[float, float, float]:
    """Slope of log value on log size and its 95% interval (t-distribution; nan with 2 points)."""
    from scipy import stats

    x, y = np.log(sizes), np.log(values)
    fit = stats.linregress(x, y)
    if len(x) < 3 or not math.isfinite(fit.stderr):
        return float(fit.slope), math.nan, math.nan
    half = stats.t.ppf(0.975, len(x) - 2) * fit.stderr
    return float(fit.slope), float(fit.slope - half), float(fit.slope + half)


def _series(rows: pd.DataFrame, column: str) -> pd.DataFrame:
    """(size, value) pairs of one measure: every successful repeat; the build once per case."""
    rows = rows[rows["success"] & rows[column].notna()] if column in rows else rows.iloc[:0]
    if column == "build_time_s":
        rows = rows[rows["repeat"] == 0]
    rows = rows[(rows[column] > 0) & (rows["size"] > 0)]
    return rows[["size", column]].rename(columns={column: "value"})


def slope_rows(frame: pd.DataFrame) -> pd.DataFrame:
    """One row per group and measure (the table ``scaling-slopes``)."""
    out = []
    if "size" not in frame or frame["size"].notna().sum() == 0:
        return pd.DataFrame(columns=[*KEYS, "measure", "sizes", "medians", "consecutive_slopes", "slope", "slope_low",
                                     "slope_high", "points"])
    for key, rows in frame[frame["size"].notna()].groupby(KEYS, sort=True):
        for column, label in MEASURES:
            series = _series(rows, column)
            medians = series.groupby("size")["value"].median()
            if len(medians) < 2:
                continue
            sizes, values = medians.index.to_numpy(float), medians.to_numpy(float)
            steps = np.diff(np.log(values)) / np.diff(np.log(sizes))
            slope, low, high = _fit(series["size"].to_numpy(float), series["value"].to_numpy(float))
            out.append([*key, label, ", ".join(f"{s:g}" for s in sizes), ", ".join(f"{v:.4g}" for v in values),
                        ", ".join(f"{s:.2f}" for s in steps), slope, low, high, len(series)])
    return pd.DataFrame(out, columns=[*KEYS, "measure", "sizes", "medians", "consecutive_slopes", "slope", "slope_low",
                                      "slope_high", "points"])


def scaling_blocks(frame: pd.DataFrame) -> list:
    """The report's "Cost against size" section (nothing where no group has two sizes)."""
    slopes = slope_rows(frame)
    if slopes.empty:
        return []
    shown = slopes.assign(**{c: slopes[c].map(lambda v: document.fmt(v, 3)) for c in ("slope", "slope_low", "slope_high")})
    return [document.Heading(2, "Cost against size"),
            document.Text("Per backend, the median of each measure at each size, the slope of log cost against log size "
                          "between consecutive sizes, and over the whole range with its 95% interval from the repeats "
                          "(a least-squares fit over every successful row; a slope of 1 is linear growth). Sizes are "
                          "each problem's own axis (the rows' `size`: the path's points, the planning horizon, the "
                          "matrix order, the LPs of the grid)."),
            document.Table("scaling-slopes", shown.astype(str))]


def scaling_figures(frame: pd.DataFrame, problem: str, out_dir: Path) -> list[tuple[str, Path]]:
    """Build and solve time (and iterations, peak memory where recorded) against size, log-log,
    one line per formulation, backend and settings profile."""
    rows = frame[(frame["problem"] == problem) & frame["size"].notna()] if "size" in frame else frame.iloc[:0]
    groups = [(key, g) for key, g in rows.groupby(KEYS[1:], sort=True) if g.loc[g["success"], "size"].nunique() >= 2]
    if not groups:
        return []
    measures = [(c, label) for c, label in MEASURES if c in rows and rows[c].notna().any()]
    plt = pyplot()
    from matplotlib.ticker import NullFormatter

    fig, axes = plt.subplots(1, len(measures), figsize=(3.6 * len(measures), 3.4), squeeze=False)
    for ax, (column, label) in zip(axes[0], measures):
        for (formulation, backend, settings), g in groups:
            medians = _series(g, column).groupby("size")["value"].median()
            if len(medians) >= 2:
                ax.plot(medians.index, medians.values, "o-", ms=3, lw=1, color=backend_colour(backend),
                        label=f"{backend} {settings} ({formulation})")
        ax.set_xscale("log")
        ax.set_yscale("log")
        for axis in (ax.xaxis, ax.yaxis):  # decades labelled, the ticks between them not (they overlap)
            axis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("size")
        ax.set_title(label, fontsize=9)
    axes[0][0].legend(fontsize=6)
    path = Path(out_dir) / f"{safe_name(problem)}_cost_against_size.png"
    save(plt, fig, path)
    return [(f"{problem}: cost against size (log-log)", path)]


def solve_slopes(frame: pd.DataFrame) -> pd.DataFrame:
    """Per problem, settings and backend, the overall slope of solve time against size (of the
    formulation with the most sizes): the history's ``solve_time_slope``, whose steps it watches."""
    slopes = slope_rows(frame)
    slopes = slopes[slopes["measure"] == "solve time (s)"]
    if slopes.empty:
        return pd.DataFrame(columns=["problem", "settings", "backend", "solve_time_slope"])
    slopes = slopes.assign(count=slopes["sizes"].str.count(",")).sort_values("count", ascending=False, kind="stable")
    best = slopes.drop_duplicates(["problem", "settings", "backend"])
    return best[["problem", "settings", "backend", "slope"]].rename(columns={"slope": "solve_time_slope"})
