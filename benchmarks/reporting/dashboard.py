"""The data of the interactive HTML page: per problem and settings profile, Plotly figures
(as plain JSON: data and layout) of the performance profile, the solve times per backend,
the success and false-success rates, the objective per instance, the peak memory per backend,
the solve time against size (runs with sizes), the trend across runs
and, where the run has convergence histories, per instance and formulation the objective
gap and the infeasibilities against iteration and against time. ``dashboard.js`` in the
page picks the figures of the selected problem and settings and shows the traces of the
selected backends (every trace of a backend names it in ``meta.backend``). Text shown by Plotly (names, hover text) is HTML-escaped here:
Plotly renders a few tags and entities, so input could otherwise style or break a label.
"""

from __future__ import annotations

import html
import json
import math
from pathlib import Path

import pandas as pd

from ocsuite.benchmarks.reporting.aggregates import NOT_ATTEMPTED
from ocsuite.benchmarks.reporting.figures import CONVERGENCE_PANELS, backend_colour, commit_label, convergence_histories
from ocsuite.backend import SUCCESS_STATUSES

SCRIPT = Path(__file__).with_name("dashboard.js")
PLOTS = ("profile", "times", "success", "objectives", "memory", "scaling", "trend")


def _e(value) -> str:
    return html.escape(str(value), quote=False)


def _num(value: float, digits: int = 6) -> float | None:
    """A float for the page: finite values rounded to ``digits`` significant digits, else null."""
    if value is None or not math.isfinite(value):
        return None
    return float(f"{value:.{digits}g}")


def _layout(title: str, height: int = 380, **axes) -> dict:
    """A figure's layout: the title in a band of its own below the mode bar (which the page
    shows on hover, at the top right), axes that grow their margins to fit long labels, and
    hover labels that never cut a backend's name."""
    for name, axis in axes.items():
        if name.startswith(("xaxis", "yaxis")):
            axis.setdefault("automargin", True)
    return {"title": {"text": _e(title), "font": {"size": 13}, "x": 0.01, "xanchor": "left", "xref": "container",
                      "y": 1, "yanchor": "top", "yref": "container", "pad": {"t": 30}},
            "height": height, "margin": {"l": 60, "r": 10, "t": 64, "b": 60}, "hovermode": "closest",
            "hoverlabel": {"namelength": -1}, "legend": {"font": {"size": 10}}, **axes}


def _trace(backend: str, **fields) -> dict:
    return {"name": _e(backend), "meta": {"backend": backend}, "legendgroup": _e(backend), **fields}


def profile_figure(profile: pd.DataFrame, problem: str, settings: str) -> dict:
    data = [_trace(backend, type="scatter", mode="lines", x=[_num(t, 4) for t in g["tau"]], y=[_num(s, 4) for s in g["share"]],
                   line={"shape": "hv", "width": 1.5, "color": backend_colour(backend)},
                   hovertemplate="%{fullData.name}: %{y:.1%} of its cases within tau = %{x:.3g}<extra></extra>")
            for backend, g in profile[profile["settings"] == settings].groupby("backend", sort=True)]
    return {"data": data, "layout": _layout(f"{problem}: performance profile ({settings})",
                                            xaxis={"type": "log", "title": {"text": "tau (median solve time over the fastest backend's)"}},
                                            yaxis={"range": [0, 1.02], "title": {"text": "share of its cases"}})}


def times_figure(rows: pd.DataFrame, problem: str, settings: str) -> dict:
    """Solve time of every attempted row, one box of points per backend; a point's hover
    text names its instance, repeat, status and the first line of its message."""
    rows = rows[~rows["status"].isin(NOT_ATTEMPTED) & (rows["solve_time_s"] > 0)]
    data = []
    for backend, g in rows.groupby("backend", sort=True):
        text = [f"{_e(instance)}<br>{_e(formulation)}, {_e(smoother)}, repeat {repeat}<br>{_e(status)}"
                + ("" if success else " (failed)") + (f"<br>{_e(message.splitlines()[0])}" if isinstance(message, str) and message else "")
                for instance, formulation, smoother, repeat, status, success, message
                in zip(*(g[c].tolist() for c in ("instance", "formulation", "smoother", "repeat", "status", "success", "message")))]
        colour = backend_colour(backend)
        data.append(_trace(backend, type="box", y=[_num(t * 1e3, 4) for t in g["solve_time_s"]], hovertext=text,
                           boxpoints="all", jitter=0.6, pointpos=0, hoveron="points", fillcolor="rgba(0,0,0,0)",
                           marker={"color": colour, "size": 4, "opacity": 0.7}, line={"color": colour, "width": 1},
                           hovertemplate="%{hovertext}<br>%{y:.4g} ms<extra>%{fullData.name}</extra>"))
    return {"data": data, "layout": _layout(f"{problem}: solve time per row ({settings})", showlegend=False,
                                            yaxis={"type": "log", "title": {"text": "solve time (ms)"}})}


def success_figure(rows: pd.DataFrame, problem: str, settings: str) -> dict:
    rows = rows[~rows["status"].isin(NOT_ATTEMPTED)]
    data = []
    for backend, g in rows.groupby("backend", sort=True):
        colour = backend_colour(backend)
        false_success = g["status"].isin(SUCCESS_STATUSES) & ~g["verified"].astype(bool)
        for label, share, extra in (("success", g["success"].mean(), {}),
                                    ("false success", false_success.mean(), {"pattern": {"shape": "/", "fgcolor": colour},
                                                                             "color": "white", "line": {"color": colour, "width": 1}})):
            data.append(_trace(backend, type="bar", x=[_e(backend)], y=[_num(100 * share, 4)], offsetgroup=label,
                               showlegend=False, marker={"color": colour, **extra},
                               hovertemplate=f"%{{x}}: %{{y:.1f}}% {label} of {len(g)} rows<extra></extra>"))
    return {"data": data, "layout": _layout(f"{problem}: success (solid) and false success (hatched), {settings}",
                                            barmode="group", yaxis={"range": [0, 102], "title": {"text": "% of attempted rows"}},
                                            xaxis={"tickangle": -30})}


def objectives_figure(rows: pd.DataFrame, problem: str, settings: str) -> dict:
    ok = rows[rows["success"].astype(bool) & rows["objective"].notna()]
    data = []
    for backend, g in ok.groupby("backend", sort=True):
        per = g.groupby("instance", sort=True)["objective"].agg(["median", "size"])
        data.append(_trace(backend, type="scatter", mode="markers", x=[_e(i) for i in per.index],
                           y=[_num(v, 8) for v in per["median"]], customdata=per["size"].tolist(),
                           marker={"color": backend_colour(backend), "size": 6, "opacity": 0.8},
                           hovertemplate="%{x}<br>%{y:.8g} (median of %{customdata} rows)<extra>%{fullData.name}</extra>"))
    sense = rows["objective_sense"].dropna()
    sense = f" ({'lower' if sense.iloc[0] != 'max' else 'higher'} is better)" if len(sense) else ""
    return {"data": data, "layout": _layout(f"{problem}: objective per instance, successful rows{sense}, {settings}",
                                            xaxis={"type": "category", "tickangle": -45, "automargin": True},
                                            yaxis={"title": {"text": "median objective"}})}


def memory_figure(rows: pd.DataFrame, problem: str, settings: str) -> dict | None:
    """The peak resident memory (``peak_rss_mb``) of every attempted case, one box of points
    per backend (the repeats of a case share one value: one point per case); None where no
    row has one (a run written before the column)."""
    if "peak_rss_mb" not in rows:
        return None
    rows = rows[~rows["status"].isin(NOT_ATTEMPTED) & (pd.to_numeric(rows["peak_rss_mb"], errors="coerce") > 0)]
    if rows.empty:
        return None
    data = []
    for backend, g in rows.groupby("backend", sort=True):
        per = g.groupby(["instance", "formulation", "smoother"], sort=True)["peak_rss_mb"].max().reset_index()
        text = [f"{_e(instance)}<br>{_e(formulation)}, {_e(smoother)}"
                for instance, formulation, smoother in zip(per["instance"], per["formulation"], per["smoother"])]
        colour = backend_colour(backend)
        data.append(_trace(backend, type="box", y=[_num(float(v), 4) for v in per["peak_rss_mb"]], hovertext=text,
                           boxpoints="all", jitter=0.6, pointpos=0, hoveron="points", fillcolor="rgba(0,0,0,0)",
                           marker={"color": colour, "size": 4, "opacity": 0.7}, line={"color": colour, "width": 1},
                           hovertemplate="%{hovertext}<br>%{y:.4g} MiB<extra>%{fullData.name}</extra>"))
    return {"data": data, "layout": _layout(f"{problem}: peak resident memory per case ({settings})", showlegend=False,
                                            yaxis={"title": {"text": "peak RSS (MiB)"}})}


def scaling_figure(rows: pd.DataFrame, problem: str, settings: str) -> dict | None:
    """Cost against size, log-log: the median solve time of the successful rows at each size,
    one line per backend and formulation, the fitted slope in the legend (None where no backend
    has successful rows at two sizes)."""
    from ocsuite.benchmarks.reporting.scaling import slope_rows

    if "size" not in rows:
        return None
    slopes = slope_rows(rows)
    slopes = slopes[slopes["measure"] == "solve time (s)"]
    if slopes.empty:
        return None
    data = []
    for row in slopes.itertuples():
        sizes = [float(v) for v in row.sizes.split(", ")]
        medians = [float(v) for v in row.medians.split(", ")]
        label = f"{row.backend} ({row.formulation}), slope {row.slope:.2f}"
        data.append(_trace(row.backend, type="scatter", mode="lines+markers", x=[_num(v) for v in sizes],
                           y=[_num(v, 4) for v in medians], name=_e(label),
                           line={"color": backend_colour(row.backend), "width": 1.5}, marker={"size": 5},
                           hovertemplate="size %{x:.4g}: %{y:.4g} s<extra>%{fullData.name}</extra>"))
    return {"data": data, "layout": _layout(f"{problem}: solve time against size ({settings})",
                                            xaxis={"type": "log", "title": {"text": "size"}},
                                            yaxis={"type": "log", "title": {"text": "median solve time (s)"}})}


def trend_figure(history: pd.DataFrame, problem: str, settings: str) -> dict | None:
    rows = history[(history["problem"] == problem) & (history["settings"] == settings)]
    if rows.empty:
        return None
    data = []
    for backend, g in rows.groupby("backend", sort=True):
        text = [f"run {_e(run)}<br>commit {_e(commit_label(commit, dirty))}<br>{_e(started)}"
                for run, commit, dirty, started in zip(g["run_id"], g["git_commit"], g["git_dirty"], g["started_utc"])]
        x = [str(t)[:19].replace("T", " ") for t in g["started_utc"]]  # Plotly reads dates without a zone
        line = {"color": backend_colour(backend), "width": 1.5}
        runs = [str(run) for run in g["run_id"]]  # a click opens that run's page of the published site (<run_id>.html)
        data.append(_trace(backend, type="scatter", mode="lines+markers", x=x, y=[_num(v * 1e3, 4) for v in g["shifted_geomean_s"]],
                           hovertext=text, customdata=runs, line=line,
                           hovertemplate="%{hovertext}<br>%{y:.4g} ms<extra>%{fullData.name}</extra>"))
        data.append(_trace(backend, type="scatter", mode="lines+markers", x=x, y=[_num(100 * v, 4) for v in g["success_rate"]],
                           hovertext=text, customdata=runs, line=line, yaxis="y2", showlegend=False,
                           hovertemplate="%{hovertext}<br>%{y:.1f}% success<extra>%{fullData.name}</extra>"))
    return {"data": data, "layout": _layout(f"{problem}: trend across runs ({settings})", xaxis={"anchor": "y2"},
                                            yaxis={"type": "log", "domain": [0.42, 1], "title": {"text": "shifted geomean (ms)"}},
                                            yaxis2={"domain": [0, 0.34], "range": [-2, 102], "title": {"text": "success (%)"}})}


def convergence_figure(lines: list[dict], label: str, axis: str) -> dict:
    """One instance and formulation: the objective gap (top), the primal and the dual
    infeasibility against ``axis`` ("iteration" or "time"), one line per backend."""
    data = []
    for line in lines:
        backend = line["backend"]
        x = [int(i) for i in line["iteration"]] if axis == "iteration" else [_num(1e3 * t, 4) for t in line["time_s"]]
        for index, (key, name) in enumerate(CONVERGENCE_PANELS):
            y = [_num(v, 4) if v > 0 else None for v in line[key]]
            data.append(_trace(backend, type="scatter", mode="lines+markers", x=x, y=y, yaxis=f"y{index + 1}" if index else "y",
                               showlegend=index == 0, line={"color": backend_colour(backend), "width": 1.5}, marker={"size": 4},
                               hovertemplate=f"%{{x}}: {name} %{{y:.3g}}<extra>%{{fullData.name}}</extra>"))
    xtitle = "iteration" if axis == "iteration" else "time in the recording solve (ms)"
    axes = {"xaxis": {"anchor": "y3", "title": {"text": xtitle}}}
    for index, (_, name) in enumerate(CONVERGENCE_PANELS):
        top = 1 - index / len(CONVERGENCE_PANELS)
        axes["yaxis" if not index else f"yaxis{index + 1}"] = {
            "type": "log", "exponentformat": "power", "domain": [top - 1 / len(CONVERGENCE_PANELS) + 0.06, top], "title": {"text": name, "font": {"size": 10}}}
    return {"data": data, "layout": _layout(f"{label}: convergence against {axis}", height=520, **axes)}


def convergence_data(histories: dict[tuple[str, str], list[dict]], settings: str) -> dict | None:
    """Per instance and formulation of one settings profile (labelled ``instance (formulation)``):
    its convergence figures against iteration and against time; None without histories."""
    out = {}
    for (instance, formulation), lines in histories.items():
        lines = [line for line in lines if line["settings"] == settings]
        if lines:
            label = f"{instance} ({formulation})"
            out[label] = {axis: convergence_figure(lines, label, axis) for axis in ("iteration", "time")}
    return out or None


def dashboard_data(frame: pd.DataFrame, profiles: dict[str, pd.DataFrame], history: pd.DataFrame | None,
                   run_dir: Path | None = None) -> dict:
    """Per problem: its settings profiles and backends, and per settings profile the figures
    of ``PLOTS`` (with ``run_dir``, also its convergence figures, where it has histories)."""
    out = {}
    with_histories = False
    for problem, group in frame.groupby("problem", sort=True):
        # read once per problem: each gap is to the best verified answer of any settings profile, as in the PNGs
        histories = convergence_histories(group, run_dir) if run_dir is not None else {}
        settings = {}
        for name, rows in group.groupby("settings", sort=True):
            profile = profiles.get(problem)
            compared = profile is not None and profile.loc[profile["settings"] == name, "backend"].nunique() > 1
            figures = {"profile": profile_figure(profile, problem, name) if compared else None,
                       "times": times_figure(rows, problem, name), "success": success_figure(rows, problem, name),
                       "objectives": objectives_figure(rows, problem, name),
                       "memory": memory_figure(rows, problem, name),
                       "scaling": scaling_figure(rows, problem, name),
                       "trend": trend_figure(history, problem, name) if history is not None else None}
            convergence = convergence_data(histories, name)
            if convergence:
                figures["convergence"] = convergence
                with_histories = True
            settings[name] = figures
        out[problem] = {"backends": sorted(group["backend"].unique()), "settings": settings}
    return {"problems": out, "plots": list(PLOTS), "convergence": with_histories}


def script_json(data: dict) -> str:
    """JSON safe inside a ``<script>`` element: no ``<``, ``>`` or ``&`` that could end it."""
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def plotly_js() -> str:
    from plotly.offline import get_plotlyjs

    return get_plotlyjs()

