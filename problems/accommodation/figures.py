"""The figures of Goswami and Peshkin drawn from a run: the region (Fig. 10) and the damper schedule."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ocsuite.plotting import load_artifacts as _load
from ocsuite.plotting import pick_row as _pick
from ocsuite.plotting import pyplot as _pyplot
from ocsuite.plotting import safe_name
from ocsuite.plotting import save as _save

def accommodation_region(frame: pd.DataFrame, run_dir: Path, out_dir: Path) -> list[tuple[str, Path]]:
    """Fig. 10: the LP region, the eq. 19 family region (closed form) and the cylinder axes."""
    from ocsuite.problems.accommodation.model import planar_cylinder_axes

    plt = _pyplot()
    out = []
    frame = frame[frame.problem == "accommodation_region"]
    if "artifact" not in frame:
        return out
    for instance in sorted(frame.instance.unique()):
        row = _pick(frame, instance, "lp")
        arrays = _load(run_dir, row) if row is not None else None
        if arrays is None:
            continue
        fig, ax = plt.subplots(figsize=(5.5, 5.5))
        ax.contourf(arrays["cx"], arrays["cy"], arrays["family_fine"].astype(float), levels=[0.5, 1.5],
                    colors=["#c6dbef"])
        region = arrays["t"] > 1e-9
        ax.scatter(arrays["x"][region], arrays["y"][region], s=6, color="tab:blue", label="LP: some positive diagonal A_t")
        for (point, direction), name in zip(planar_cylinder_axes(), ("left", "middle", "right")):
            line = np.array([point - 3 * direction, point + 3 * direction])
            ax.plot(line[:, 0], line[:, 1], lw=1, ls="--", color="tab:red" if name != "middle" else "tab:green")
            ax.plot([point[0], point[0] - direction[0]], [point[1], point[1] - direction[1]], lw=3,
                    color="0.2")
        ax.plot([-0.5, 0.5], [0.0, 0.0], lw=4, color="0.4")  # platform
        ax.plot([-1.0, 0.0], [-SIN60, -SIN60], lw=4, color="0.4")  # base
        ax.set_xlim(arrays["cx"].min(), arrays["cx"].max())
        ax.set_ylim(arrays["cy"].min(), arrays["cy"].max())
        ax.set_aspect("equal")
        ax.set_title(f"{instance}: centre-of-accommodation region (shaded: the eq. 19 family)", fontsize=8)
        ax.legend(fontsize=7, loc="lower right")
        path = Path(out_dir) / f"accommodation_region_{safe_name(instance)}.png"
        _save(plt, fig, path)
        out.append((f"{instance}: centre-of-accommodation region (Fig. 10)", path))
    return out


SIN60 = float(np.sin(np.radians(60.0)))


def inverse_accommodation(frame: pd.DataFrame, run_dir: Path, out_dir: Path) -> list[tuple[str, Path]]:
    """Figs. 7-9 (task-space quadrilateral area against configuration) and damper schedules."""
    from ocsuite.problems.accommodation import model

    plt = _pyplot()
    out = []
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    ys = np.linspace(0.05, 1.5, 120)
    axes[0].plot(ys, [model.task_quadrilateral_area(model.parallel_2dof_task_from_joint(0.0, y)) for y in ys])
    axes[0].set_xlabel("end point height y (base width 1; singular at y = 0)")
    axes[0].set_title("2-DOF parallel (Figs. 7, 9b)", fontsize=9)
    theta2 = np.linspace(0.01, np.pi - 0.01, 120)
    axes[1].plot(theta2, [model.task_quadrilateral_area(model.serial_2dof_task_from_joint(0.3, t)) for t in theta2])
    axes[1].set_xlabel("elbow angle theta2 (rad; singular at 0 and pi)")
    axes[1].set_title("2-DOF serial, unit links (Figs. 8, 9a)", fontsize=9)
    for ax in axes:
        ax.axhline(np.sqrt(2.0), color="0.5", ls="--", lw=1)
        ax.set_ylabel("task-space quadrilateral area")
    path = Path(out_dir) / "inverse_accommodation_quadrilaterals.png"
    _save(plt, fig, path)
    out.append(("task-space quadrilateral area against configuration (joint space: sqrt 2, dashed)", path))

    frame = frame[frame.problem == "inverse_accommodation"]
    if "artifact" not in frame:
        return out
    for instance in sorted(frame.loc[frame.artifact.notna(), "instance"].unique()):
        row = _pick(frame, instance, "nearest", "ruckig")
        arrays = _load(run_dir, row) if row is not None else None
        if arrays is None or "smoothed_t" not in arrays:
            continue
        fig, ax = plt.subplots(figsize=(8, 3.2))
        times = arrays["times"]
        used = np.flatnonzero(arrays["alpha"].max(axis=0) > 1e-9)
        for j in used:
            line, = ax.plot(arrays["smoothed_t"], arrays["smoothed_position"][:, j], lw=1)
            ax.plot(times, arrays["alpha"][:, j], ".", ms=3, color=line.get_color())
        ax.set_xlabel("time (s)")
        ax.set_ylabel("basis coefficient")
        ax.set_title(f"{instance}: damper schedule (dots: per-point optimum; lines: Ruckig), {row.backend}", fontsize=8)
        path = Path(out_dir) / f"inverse_accommodation_{safe_name(instance)}_schedule.png"
        _save(plt, fig, path)
        out.append((f"{instance}: damper schedule", path))
    return out


