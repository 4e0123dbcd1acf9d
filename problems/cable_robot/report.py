"""The report tables of Zhou et al.: the slider paths."""

from __future__ import annotations


import pandas as pd

from ocsuite.benchmarks import document
from ocsuite.benchmarks.document import fmt as _fmt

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
