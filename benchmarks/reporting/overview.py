"""The dashboard's first view, across the whole run: a problem x backend matrix per
settings profile (success rate, the shifted geometric mean of solve time as a ratio to
the best backend of the same problem and settings, false successes), the claims by
scope, and the failed rows that known limitations cover. Each matrix cell links to that
problem's view with the backend and settings selected (``#problem=...&settings=...&backend=...``).
"""

from __future__ import annotations

import html
from urllib.parse import quote

import pandas as pd

from ocsuite.backend import SUCCESS_STATUSES
from ocsuite.benchmarks.reporting.aggregates import NOT_ATTEMPTED, charged_times, shifted_geometric_mean
from ocsuite.benchmarks.reporting.limitations import limitation_counts

SCOPES = ("paper", "robustness", "mechanism")
VERDICTS = ("yes", "no", "not run")


def cells(frame: pd.DataFrame) -> pd.DataFrame:
    """Per (settings, problem, backend) over the attempted rows: rows, success rate, false
    successes, shifted geometric mean (failures charged the time limit, as in the
    aggregates) and its ratio to the best backend of the same problem and settings."""
    attempted = frame[~frame["status"].isin(NOT_ATTEMPTED)]
    out = []
    for (settings, problem, backend), g in attempted.groupby(["settings", "problem", "backend"], sort=True):
        false = int((g["status"].isin(SUCCESS_STATUSES) & ~g["success"].astype(bool)).sum())
        out.append({"settings": settings, "problem": problem, "backend": backend, "rows": len(g),
                    "success_rate": float(g["success"].mean()), "false_successes": false,
                    "shifted_geomean_s": shifted_geometric_mean(charged_times(g))})
    table = pd.DataFrame(out, columns=["settings", "problem", "backend", "rows", "success_rate", "false_successes",
                                       "shifted_geomean_s"])
    best = table.groupby(["settings", "problem"])["shifted_geomean_s"].transform("min")
    table["relative_to_best"] = table["shifted_geomean_s"] / best
    return table


def claims_by_scope(claims: pd.DataFrame) -> pd.DataFrame:
    """Per problem and scope: how many claims were reproduced, not reproduced, not run."""
    if not len(claims):
        return pd.DataFrame(columns=["problem", "scope", *VERDICTS])
    counts = claims.groupby(["problem", "scope"])["reproduced"].value_counts().unstack(fill_value=0)
    counts = counts.reindex(columns=list(VERDICTS), fill_value=0).reset_index()
    counts["scope"] = pd.Categorical(counts["scope"], SCOPES, ordered=True)
    return counts.sort_values(["problem", "scope"]).astype({"scope": str}).reset_index(drop=True)


def _link(problem: str, settings: str, backend: str | None = None) -> str:
    parts = [f"problem={quote(problem)}", f"settings={quote(settings)}"] + ([f"backend={quote(backend)}"] if backend else [])
    return "#" + "&".join(parts)


def _cell(row) -> str:
    ratio = f"x{row.relative_to_best:.3g}"
    false = f", {row.false_successes} false" if row.false_successes else ""
    title = (f"{row.backend} on {row.problem} ({row.settings}): {row.rows} rows, {100 * row.success_rate:.1f}% successful, "
             f"{row.false_successes} false successes, shifted geometric mean {row.shifted_geomean_s:.3g} s, "
             f"{ratio} the best backend's")
    shade = "good" if row.success_rate == 1 else "bad" if row.success_rate < 0.5 else "mixed"
    return (f'<td class="cell {shade}"><a href="{_link(row.problem, row.settings, row.backend)}" title="{html.escape(title)}">'
            f"{100 * row.success_rate:.0f}% {ratio}{false}</a></td>")


def _matrix(table: pd.DataFrame, settings: str) -> str:
    rows = table[table["settings"] == settings]
    problems = sorted(rows["problem"].unique())
    head = "".join(f'<th><a href="{_link(p, settings)}">{html.escape(p)}</a></th>' for p in problems)
    body = []
    for backend, g in rows.groupby("backend", sort=True):
        by_problem = {r.problem: r for r in g.itertuples()}
        tds = "".join(_cell(by_problem[p]) if p in by_problem else '<td class="cell none">-</td>' for p in problems)
        body.append(f"<tr><th>{html.escape(backend)}</th>{tds}</tr>")
    return (f'<table class="matrix" data-settings="{html.escape(settings)}"><caption>settings {html.escape(settings)}: '
            "success rate, time as a ratio to the best backend of the problem, false successes</caption>"
            f"<thead><tr><th>backend</th>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>")


def _plain(table: pd.DataFrame, name: str) -> str:
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in table.columns)
    body = []
    for row in table.itertuples(index=False):
        problem = html.escape(str(row[0]))
        first = f'<td><a href="#problem={quote(str(row[0]))}">{problem}</a></td>'
        body.append("<tr>" + first + "".join(f"<td>{html.escape(str(v))}</td>" for v in row[1:]) + "</tr>")
    return f'<table class="overview-{name}"><thead><tr>{head}</tr></thead><tbody>{"".join(body)}</tbody></table>'


def overview_html(frame: pd.DataFrame, claims: pd.DataFrame) -> str:
    """The overview's HTML: shown by the dashboard when no problem is selected."""
    table = cells(frame)
    matrices = "".join(_matrix(table, s) for s in sorted(table["settings"].unique()))
    scopes = claims_by_scope(claims)
    limits = limitation_counts(frame)
    parts = ['<div id="overview">', '<h2 id="overview-heading">Overview</h2>',
             "<p>Every problem and backend of the run; a cell opens that problem's view with the backend selected.</p>",
             matrices]
    if len(scopes):
        parts += ["<h3>Claims by scope</h3>", _plain(scopes, "claims")]
    if len(limits):
        parts += ["<h3>Failed rows and known limitations</h3>", _plain(limits, "limitations")]
    parts.append("</div>")
    return "\n".join(parts)
