"""The figures of Zhou et al. drawn from a run: slider paths (Figs. 7-8) and stiffness ellipses."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ocsuite.plotting import load_artifacts as _load
from ocsuite.plotting import pick_row as _pick
from ocsuite.plotting import pyplot as _pyplot
from ocsuite.plotting import safe_name
from ocsuite.plotting import save as _save

SLIDER_NAMES = [f"l{i}{j}" for i in (1, 2, 3) for j in (1, 2)]


def slider_planning(frame: pd.DataFrame, run_dir: Path, out_dir: Path) -> list[tuple[str, Path]]:
    plt = _pyplot()
    out = []
    frame = frame[frame.problem == "slider_planning"]
    if "artifact" not in frame:
        return out
    for instance in sorted(frame.instance.unique()):
        panels = []
        for formulation, smoother, label in (("raw", "none", "raw (Fig. 7)"),
                                              ("rate-limited", "none", "rate-limited (Fig. 8)"),
                                              ("rate-limited", "toppra", "rate-limited, TOPP-RA retimed"),
                                              ("rate-limited", "ruckig", "rate-limited, Ruckig")):
            row = _pick(frame, instance, formulation, smoother)
            arrays = _load(run_dir, row) if row is not None else None
            if arrays is None:
                continue
            if smoother == "none":
                panels.append((f"{label}: {row.backend}", arrays["times"], arrays["sliders"]))
            elif "smoothed_t" in arrays:
                panels.append((f"{label}: {row.backend}", arrays["smoothed_t"], arrays["smoothed_position"]))
        if panels:
            fig, axes = plt.subplots(len(panels), 1, figsize=(8, 2.4 * len(panels)), sharey=True)
            for ax, (title, t, q) in zip(np.atleast_1d(axes), panels):
                for j in range(q.shape[1]):
                    ax.plot(t, q[:, j], lw=1, label=SLIDER_NAMES[j])
                ax.set_title(title, fontsize=9)
                ax.set_ylabel("slider (mm)")
            np.atleast_1d(axes)[-1].set_xlabel("time (s)")
            np.atleast_1d(axes)[0].legend(ncol=6, fontsize=7, loc="upper right")
            path = Path(out_dir) / f"slider_planning_{safe_name(instance)}_sliders.png"
            _save(plt, fig, path)
            out.append((f"{instance}: slider trajectories", path))

        row = _pick(frame, instance, "rate-limited")
        arrays = _load(run_dir, row) if row is not None else None
        if arrays is not None:
            out.append((f"{instance}: stiffness ellipses along the path", _ellipses(plt, instance, row, arrays, out_dir)))
    return out


def _ellipses(plt, instance: str, row, arrays: dict, out_dir: Path) -> Path:
    """Fig. 6 style: K as an ellipse (semi-axes proportional to its eigenvalues) at a
    subset of path points, the major axis as a line."""
    points, stiffness = arrays["points"], arrays["stiffness"]
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    ax.plot(points[:, 0], points[:, 1], color="0.6", lw=1)
    step = max(1, len(points) // 16)
    scale = 60.0 / 4.0 / np.max(np.linalg.eigvalsh([[[k[0], k[1]], [k[1], k[2]]] for k in stiffness]))
    theta = np.linspace(0, 2 * np.pi, 60)
    for point, k in zip(points[::step], stiffness[::step]):
        values, vectors = np.linalg.eigh(np.array([[k[0], k[1]], [k[1], k[2]]]))
        shape = vectors @ np.diag(values * scale) @ np.vstack([np.cos(theta), np.sin(theta)])
        ax.plot(point[0] + shape[0], point[1] + shape[1], color="tab:red", lw=1)
        major = vectors[:, 1] * values[1] * scale
        ax.plot([point[0] - major[0], point[0] + major[0]], [point[1] - major[1], point[1] + major[1]],
                color="tab:green", lw=1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(f"{instance}: rate-limited, {row.backend}", fontsize=9)
    path = Path(out_dir) / f"slider_planning_{safe_name(instance)}_ellipses.png"
    _save(plt, fig, path)
    return path




