"""The report tables of van Duin et al.: the controllers on single steps and on the Monte-Carlo
draws."""

from __future__ import annotations

import math

import pandas as pd

from ocsuite import document
from ocsuite.problems.friction.impulse_scheduling import is_draw
from ocsuite.document import Text, fmt as _fmt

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
    parts += displacement_table(frame)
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
        parts.append(offset_ablation(draws))
        verdicts = _schedule_verdicts(draws)
        if verdicts:
            parts.append(Text("\n".join(verdicts)))
    return parts


def displacement_table(frame: pd.DataFrame) -> list:
    """The displacement table of the bundled controller settings (``impulse_scheduling.toml``),
    both ways: at rest (what the controllers use) and one impulse period after the pulse
    started (where the closed loop decides the next one)."""
    from ocsuite.problems.friction import impulse_scheduling as im
    from ocsuite.problems.instances import bundled_file, load_instance_file

    if "metric_d1" not in frame or frame.empty:
        return []
    instance = next(i for i in load_instance_file(bundled_file(im.INSTANCE_FILE)) if i.name == "paper-step")
    d = im.design(tuple(sorted(instance.data["controller"].items())))
    rows = []
    plastic = set(d["usable"].tolist())
    labels = {int(d["usable"][0]): "d1", int(d["usable"][1]): "d2"}
    for k, width in enumerate(d["widths"]):
        rows.append([f"{width * d['sample'] * 1e3:g}", f"{d['table_peak'][k]:.4g}", f"{d['table_seen'][k]:.4g}",
                     f"{d['table'][k]:.4g}", f"{d['table_seen'][k] / d['table'][k]:.3f}",
                     "yes" if k in plastic else "no", labels.get(k, "")])
    return [Text("Displacement table (Fig. 6) of the bundled controller settings: each pulse from rest, "
                 "its peak, where it is when the next pulse is decided (one impulse period after it started) and at "
                 "rest; a width is plastic when it keeps more than half its peak at rest (Sec. 3.1)."),
            document.table("impulse_scheduling-displacements",
                           ["width (ms)", "peak", "after one period", "at rest", "period / rest", "plastic", ""], rows)]


def offset_ablation(draws: pd.DataFrame) -> document.Table:
    """Sec. 3.4 over the Monte-Carlo draws: the limit-cycle offset against pid-impulse and
    against the dead zone alone, with how often a pulse was decided in eq. 9's band
    [dead zone, switching bound): the pulses limit-cycle-offset widened, and those the
    other two would have."""
    rows = []
    for family, group in draws.groupby("family", sort=True):
        for backend, g in group[group.backend.isin(["pid-impulse", "dead-zone-only", "limit-cycle-offset"])].groupby(
                "backend", sort=True):
            ratio = g.get("metric_improvement_vs_pid_impulse", pd.Series(dtype=float))
            vs_dz = g.get("metric_improvement_vs_dead_zone_only", pd.Series(dtype=float))
            acted = (g["metric_offset_pulses"] > 0).mean() if "metric_offset_pulses" in g else math.nan
            rows.append([family, backend, str(len(g)), f"{g['metric_tail_error'].median():.3g}",
                         f"{g['metric_tail_error'].quantile(0.1):.3g}-{g['metric_tail_error'].quantile(0.9):.3g}",
                         _fmt(float(ratio.median())), _fmt(float(vs_dz.median())),
                         f"{100 * acted:.0f}%" if not math.isnan(acted) else "-",
                         _fmt(float(g["metric_offset_pulses"].median())) if "metric_offset_pulses" in g else "-"])
    return document.table("impulse_scheduling-offset-ablation",
                          ["Monte Carlo", "controller", "draws", "median tail |e|", "tail |e| 10-90%",
                           "median x better than pid-impulse", "median x better than dead-zone-only",
                           "draws with a pulse decided in eq. 9's band", "median such pulses"], rows)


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
