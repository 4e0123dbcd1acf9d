"""The figures of van Duin et al. drawn from a run: the displacement table (Fig. 6), the errors
near the set-point (Figs. 7, 9) and the Monte-Carlo errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ocsuite.plotting import backend_colour
from ocsuite.plotting import load_artifacts as _load
from ocsuite.plotting import pyplot as _pyplot
from ocsuite.plotting import safe_name
from ocsuite.plotting import save as _save
from ocsuite.problems.friction.impulse_scheduling import is_draw

READ_LABELS = {"rest": "at rest", "period": "one impulse period after the pulse started", "peak": "at its peak"}


def _bundled_table(instance: str) -> dict | None:
    """The displacement table of the bundled instance of that name (None: no such instance)."""
    from ocsuite.problems.friction import impulse_scheduling as im
    from ocsuite.problems.instances import bundled_file, load_instance_file

    found = [i for i in load_instance_file(bundled_file(im.INSTANCE_FILE)) if i.name == instance]
    return im.table_artifacts(found[0]) if found else None


def impulse_scheduling(frame: pd.DataFrame, run_dir: Path, out_dir: Path) -> list[tuple[str, Path]]:
    """Fig. 6 (displacement table), Figs. 7 and 9 (responses) and the Monte-Carlo errors."""
    plt = _pyplot()
    out = []
    frame = frame[frame.problem == "impulse_scheduling"]
    rows = frame[frame.verified & ~frame.instance.map(is_draw).astype(bool)]
    if rows.empty:
        return out
    stored = rows[rows["artifact"].notna()].sort_values(["instance", "backend", "settings", "repeat"])
    arrays = _load(run_dir, stored.iloc[0]) if len(stored) else None
    if arrays is not None and "table" not in arrays:  # a row stored before its table was: the bundled instance's
        arrays = _bundled_table(stored.iloc[0].instance)
    if arrays is not None:
        fig, ax = plt.subplots(figsize=(6, 3.6))
        widths_ms = arrays["table_widths_ms"]
        ax.plot(widths_ms, arrays["table"], "o-", ms=3, label=f"{READ_LABELS[str(arrays['displacement_read'])]} (the controllers' table)")
        ax.plot(widths_ms, arrays["table_seen"], "s--", ms=2, lw=0.8, label="one impulse period after the pulse started")
        step_ms = widths_ms[0]
        ax.axvspan(0, widths_ms[int(arrays["table_first_plastic"])] - step_ms / 2, color="0.9", label="mostly elastic (springs back)")
        for name, value in zip(("d1", "d2"), arrays["table_d1_d2"]):
            ax.axhline(value, color="tab:red" if name == "d1" else "tab:orange", lw=0.8, label=f"{name} = {value:.3g}")
        ax.set_yscale("log")
        ax.set_xlabel("pulse width (ms)")
        ax.set_ylabel("net displacement")
        ax.set_title(f"displacement per pulse width (Fig. 6), |f_p| = {float(arrays['pulse_height']):g}", fontsize=9)
        ax.legend(fontsize=7)
        path = Path(out_dir) / "impulse_scheduling_displacements.png"
        _save(plt, fig, path)
        out.append(("displacement table (Fig. 6)", path))

    for instance in sorted(rows.instance.unique()):
        panels = []
        for backend, label in (("pid-impulse", "PID + impulse (Fig. 7)"), ("limit-cycle-offset", "limit-cycle offset (Fig. 9)")):
            candidates = frame[(frame.instance == instance) & (frame.backend == backend) & (frame.smoother == "none")
                               & frame.verified & frame["artifact"].notna()]
            if candidates.empty:
                continue
            row = candidates.sort_values(["settings", "repeat"]).iloc[0]
            arrays = _load(run_dir, row)
            if arrays is not None:
                panels.append((label, row, arrays))
        if len(panels) < 2:
            continue
        fig, axes = plt.subplots(len(panels), 1, figsize=(7, 2.6 * len(panels)), sharex=True)
        for ax, (label, row, arrays) in zip(axes, panels):
            error = arrays["reference"] - arrays["position"]
            ax.plot(arrays["t"], error, lw=0.8, color=backend_colour(row.backend))
            bound = row.get("metric_disable_bound", row.metric_dead_zone)  # where the controller switches off
            ax.axhspan(-bound, bound, color="tab:green", alpha=0.2, label="dead zone")
            ax.set_ylim(-4 * row.metric_d1, 4 * row.metric_d1)
            ax.set_ylabel("error")
            ax.set_title(f"{instance}: {label}", fontsize=9)
            ax.legend(fontsize=7, loc="upper right")
        axes[-1].set_xlabel("time (s)")
        path = Path(out_dir) / f"impulse_scheduling_{safe_name(instance)}_response.png"
        _save(plt, fig, path)
        out.append((f"{instance}: error near the set-point (Figs. 7 and 9)", path))

    draws = frame[frame.verified & frame.instance.map(is_draw).astype(bool)]
    if len(draws):
        fig, ax = plt.subplots(figsize=(6, 3.6))
        bins = np.logspace(-9, -3, 40)
        for backend, g in sorted(draws.groupby("backend")):
            ax.hist(g["metric_final_error"].clip(lower=1e-9), bins=bins, histtype="step", label=f"{backend} ({len(g)})",
                    color=backend_colour(backend))
        bound = draws["metric_disable_bound"] if "metric_disable_bound" in draws else draws["metric_dead_zone"]
        ax.axvline(bound.iloc[0], color="0.4", ls="--", lw=1, label="dead-zone bound (nominal)")
        ax.set_xscale("log")
        ax.set_xlabel("final |error|")
        ax.set_ylabel("draws")
        ax.set_title("Monte Carlo: final errors", fontsize=9)
        ax.legend(fontsize=7)
        path = Path(out_dir) / "impulse_scheduling_monte_carlo.png"
        _save(plt, fig, path)
        out.append(("Monte-Carlo final errors per controller", path))
    return out


