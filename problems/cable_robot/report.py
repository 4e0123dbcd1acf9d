"""The report tables of Zhou et al.: eq. 9's reachability map and the slider paths."""

from __future__ import annotations

from functools import lru_cache

import pandas as pd

from ocsuite import document
from ocsuite.document import fmt as _fmt

MAP = "directional-map"
# a pair of the map counts as reached within this axis error, at kappa >= MIN_DIRECTIONAL_KAPPA
REACHED_AXIS_ERROR_DEG = 0.1


def _name_values(name: str) -> dict[str, float]:
    """``directional-map/x=0,y=-60,u=90`` -> {"x": 0, "y": -60, "u": 90}."""
    return {key: float(value) for key, value in (part.split("=") for part in name.split("/", 1)[1].split(","))}


def directional_map(frame: pd.DataFrame) -> pd.DataFrame | None:
    """One row per (point, u) of the eq. 9 map: x, y, u, the best successful row's axis
    error and kappa (NaN without one) and ``reached``; None if the run has no map rows."""
    from ocsuite.claims import rows_of
    from ocsuite.problems.cable_robot.stiffness_shaping import MIN_DIRECTIONAL_KAPPA

    every = rows_of(frame, "stiffness_shaping", f"{MAP}/*", formulations=("squared", "eq9"), successful=False)
    if every.empty:
        return None
    good = rows_of(frame, "stiffness_shaping", f"{MAP}/*", formulations=("squared", "eq9"))
    out = []
    for name in sorted(set(every["instance"])):
        rows = good[good["instance"] == name]
        if "metric_axis_error_deg" in rows:
            rows = rows[rows["metric_axis_error_deg"].notna()]
        best = rows.loc[rows["metric_axis_error_deg"].idxmin()] if len(rows) else None
        error = float(best["metric_axis_error_deg"]) if best is not None else float("nan")
        kappa = float(best["metric_kappa"]) if best is not None else float("nan")
        reached = bool(len(rows) and ((rows["metric_axis_error_deg"] <= REACHED_AXIS_ERROR_DEG)
                                      & (rows["metric_kappa"] >= MIN_DIRECTIONAL_KAPPA)).any())
        out.append({**_name_values(name), "axis_error_deg": error, "kappa": kappa, "reached": reached})
    return pd.DataFrame(out).sort_values(["y", "x", "u"], ignore_index=True)


@lru_cache(maxsize=None)
def sampled_map_errors(point: tuple[float, float], directions: tuple[float, ...]) -> tuple[float, ...]:
    """The model's best axis error per u at a point over sampled configurations
    (``stiffness_shaping.sampled_configurations``, the paper's robot), no solver involved."""
    from ocsuite.problems.cable_robot import stiffness_shaping as ss
    from ocsuite.problems.cable_robot.model import CableRobot

    _, angles = ss.sampled_configurations(CableRobot.from_paper(), point)
    return tuple(ss.sampled_axis_error(angles, u) for u in directions)


def directional_map_table(frame: pd.DataFrame) -> list:
    """Per point of the eq. 9 map: the directions reached, those not, the worst axis error,
    and the model's best axis error at that u over sampled configurations."""
    pairs = directional_map(frame)
    if pairs is None:
        return []
    rows = []
    for (y, x), group in pairs.groupby(["y", "x"], sort=True):
        missed = group[~group["reached"]]
        worst = group.loc[group["axis_error_deg"].fillna(90.0).idxmax()]
        sampled = sampled_map_errors((float(x), float(y)), tuple(float(u) for u in group["u"]))
        model_worst = sampled[list(group["u"]).index(worst["u"])]
        rows.append([f"({x:g}, {y:g})", f"{int(group['reached'].sum())}/{len(group)}",
                     ", ".join(f"{u:g}" for u in missed["u"]) or "-",
                     f"{_fmt(float(worst['axis_error_deg']))} at u = {worst['u']:g}", _fmt(model_worst)])
    per_u = pairs.groupby("u")["reached"].mean()
    rows.append(["every point", f"{int(pairs['reached'].sum())}/{len(pairs)}",
                 "per u reached: " + ", ".join(f"{u:g}: {100 * s:.0f}%" for u, s in per_u.items()), "-", "-"])
    header = ["point (mm)", "u reached", "u not reached (deg)", "worst axis error (deg)",
              "model's best at that u (deg, sampled)"]
    return [document.table("stiffness_shaping-directional-map", header, rows)]


def slider_planning_table(frame: pd.DataFrame) -> list:
    """Per instance, formulation, backend and smoother: the path scores."""
    cols = ["metric_mean_max_stiffness_index", "metric_loss_vs_raw_pct", "metric_largest_step_mm",
            "metric_step_limit_mm", "metric_velocity_limit_ratio", "metric_acceleration_limit_ratio",
            "metric_jerk_limit_ratio", "metric_duration_s", "metric_path_deviation_max_mm",
            "metric_failed_points"]
    rows = []
    keys = ["instance", "formulation", "backend", "settings", "smoother"]
    for key, group in frame.groupby(keys, sort=True):
        first = group.iloc[0]
        rows.append([*key, f"{int(group['success'].sum())}/{len(group)}",
                     _fmt(group["solve_time_s"].median() * 1e3)]
                    + [_fmt(float(first[c])) if c in group and pd.notna(first[c]) else "-" for c in cols])
    header = keys + ["success", "median solve (ms)", "mean eq. 10", "loss vs raw (%)", "largest step (mm)",
                     "step limit (mm)", "|v|/V", "|a|/A", "|j|/J", "duration (s)", "path deviation (mm)",
                     "failed points"]
    return [document.table("slider_planning-paths", header, rows)]
