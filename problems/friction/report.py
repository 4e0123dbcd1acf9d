"""The report tables of van Duin et al.: the controllers on single steps and on the Monte-Carlo
draws."""

from __future__ import annotations

import math

import pandas as pd

from ocsuite.benchmarks import document
from ocsuite.problems.friction.impulse_scheduling import is_draw
from ocsuite.benchmarks.document import Text, fmt as _fmt

def impulse_table(frame: pd.DataFrame) -> list:
    """Per controller: the single instances, and the Monte-Carlo draws aggregated
    (success = final error within the dead zone; error quantiles)."""
    rows = []
    frame = frame[frame["verified"]]
    single = frame[~frame["instance"].map(is_draw).astype(bool)]
    for (instance, backend, smoother), g in single.groupby(["instance", "backend", "smoother"], sort=True):
        r = g.iloc[0]
        rows.append([instance, backend, smoother, f"{r.metric_final_error:.3g}", f"{r.metric_tail_error:.3g}",
                     f"{r.metric_limit_cycle_pp:.3g}", f"{r.metric_d1:.3g}", _fmt(float(r.metric_settle_time_s)),
                     str(int(r.metric_pulses)), str(int(r.metric_reactivations)),
                     _fmt(float(r.get("metric_improvement_vs_pid_impulse", math.nan))),
                     _fmt(float(r.metric_overshoot_pct))])
    parts = [document.table("impulse_scheduling-controllers",
                            ["instance", "controller", "smoother", "final |e|", "tail |e|", "limit cycle p-p", "d1",
                             "settle (s)", "pulses", "re-activations", "x better than pid-impulse", "overshoot (%)"], rows)]
    draws = frame[frame["instance"].map(is_draw).astype(bool)].copy()
    if len(draws):
        draws["family"] = draws["instance"].str.split("/").str[0]
        mc = []
        for (family, backend), g in draws.groupby(["family", "backend"], sort=True):
            e = g["metric_final_error"]
            mc.append([family, backend, str(len(g)), f"{100 * g['metric_in_dead_zone'].mean():.1f}%",
                       f"{e.quantile(0.5):.3g}", f"{e.quantile(0.9):.3g}", f"{e.max():.3g}",
                       f"{g['metric_tail_error'].median():.3g}"])
        parts.append(document.table("impulse_scheduling-monte-carlo",
                                    ["Monte Carlo", "controller", "draws", "final error in dead zone", "median |e|",
                                     "90% |e|", "max |e|", "median tail |e|"], mc))
        verdicts = _schedule_verdicts(draws)
        if verdicts:
            parts.append(Text("\n".join(verdicts)))
    return parts


def _schedule_verdicts(draws: pd.DataFrame) -> list[str]:
    """Where each optimal schedule is, or is not, as accurate as the limit-cycle offset."""
    lines = []
    for family, group in draws.groupby("family", sort=True):
        offset = group[group.backend == "limit-cycle-offset"]
        if offset.empty:
            continue
        base_rate, base_median = offset["metric_in_dead_zone"].mean(), offset["metric_final_error"].median()
        for backend, g in group[group.backend.str.startswith("optimal-schedule")].groupby("backend", sort=True):
            rate, median = g["metric_in_dead_zone"].mean(), g["metric_final_error"].median()
            as_good = rate >= base_rate and median <= base_median
            verdict = "at least as accurate as" if as_good else "less accurate than"
            why = "" if as_good else (
                " A likely reason, not isolated here: its displacement table is measured from rest, while in the"
                " closed loop a pulse often starts with the bristles still loaded by the previous one and the PID"
                " acting too, so the predicted displacements are off; and it waits for the mass to stop, which"
                " costs time over the horizon.")
            lines.append(f"- {family}: {backend} ends in the dead zone on {100 * rate:.0f}% of the draws "
                         f"(median |e| {median:.3g}) against {100 * base_rate:.0f}% ({base_median:.3g}) for "
                         f"limit-cycle-offset: {verdict} it.{why}")
    return lines
