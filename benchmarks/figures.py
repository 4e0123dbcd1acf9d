"""Figures (PNG) drawn from a stored run, one function per problem that has figures.

Each function takes the results table, the run directory (for the arrays stored beside
the rows) and an output directory, and returns ``[(title, path)]``.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams["svg.hashsalt"] = "ocsuite"
    return plt


def _save(plt, fig, path: Path) -> None:
    """Lay out, write without the (version-dependent) Software stamp, close."""
    fig.tight_layout()
    fig.savefig(path, dpi=90, metadata={"Software": None})
    plt.close(fig)


def _load(run_dir: Path, row) -> dict | None:
    if not isinstance(row.get("artifact"), str):
        return None
    path = Path(run_dir) / row["artifact"]
    if not path.is_file():
        return None
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def _pick(frame: pd.DataFrame, instance: str, formulation: str, smoother: str = "none"):
    """The verified row of the first backend (by name) for this instance and formulation."""
    rows = frame[(frame.instance == instance) & (frame.formulation == formulation)
                 & (frame.smoother == smoother) & frame.verified & frame["artifact"].notna()]
    if rows.empty:
        return None
    return rows.sort_values(["backend", "settings", "repeat"]).iloc[0]


def safe_name(name: str) -> str:
    """An instance name as a file name: every character but letters, digits, '.', '-' -> '_'."""
    return re.sub(r"[^A-Za-z0-9.-]", "_", name)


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




def accommodation_region(frame: pd.DataFrame, run_dir: Path, out_dir: Path) -> list[tuple[str, Path]]:
    """Fig. 10: the LP region, the eq. 19 family region (closed form) and the cylinder axes."""
    from problems.accommodation import planar_cylinder_axes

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
    from problems import accommodation as model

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


FIGURES = {"slider_planning": slider_planning, "accommodation_region": accommodation_region,
           "inverse_accommodation": inverse_accommodation}


def impulse_scheduling(frame: pd.DataFrame, run_dir: Path, out_dir: Path) -> list[tuple[str, Path]]:
    """Fig. 6 (displacement table), Figs. 7 and 9 (responses) and the Monte-Carlo errors."""
    from problems import impulse_scheduling as im

    plt = _pyplot()
    out = []
    frame = frame[frame.problem == "impulse_scheduling"]
    rows = frame[frame.verified & ~frame.instance.str.contains("/draw=")]
    if rows.empty:
        return out
    first = rows.sort_values("instance").iloc[0]
    controller = pd.read_json(Path(run_dir) / "cases.json").set_index("case_id").loc[first.case_id, "instance"]["data"]["controller"]
    design = im.design(tuple(sorted(controller.items())))
    fig, ax = plt.subplots(figsize=(6, 3.6))
    widths_ms = design["widths"] * design["sample"] * 1e3
    ax.plot(widths_ms, design["table"], "o-", ms=3)
    ax.axhline(design["elastic_limit"], color="0.5", ls="--", lw=1, label="elastic limit F_s / sigma_0")
    ax.axvspan(0, widths_ms[design["usable"][0]] - 0.25, color="0.9", label="pre-sliding (elastic)")
    for name in ("d1", "d2"):
        ax.axhline(design[name], color="tab:red" if name == "d1" else "tab:orange", lw=0.8, label=f"{name} = {design[name]:.3g}")
    ax.set_yscale("log")
    ax.set_xlabel("pulse width (ms)")
    ax.set_ylabel("net displacement")
    ax.set_title(f"displacement per pulse width (Fig. 6), |f_p| = {controller['pulse_height']:g}", fontsize=9)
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
            ax.plot(arrays["t"], error, lw=0.8)
            ax.axhspan(-row.metric_dead_zone, row.metric_dead_zone, color="tab:green", alpha=0.2, label="dead zone")
            ax.set_ylim(-4 * row.metric_d1, 4 * row.metric_d1)
            ax.set_ylabel("error")
            ax.set_title(f"{instance}: {label}", fontsize=9)
            ax.legend(fontsize=7, loc="upper right")
        axes[-1].set_xlabel("time (s)")
        path = Path(out_dir) / f"impulse_scheduling_{safe_name(instance)}_response.png"
        _save(plt, fig, path)
        out.append((f"{instance}: error near the set-point (Figs. 7 and 9)", path))

    draws = frame[frame.verified & frame.instance.str.contains("/draw=")]
    if len(draws):
        fig, ax = plt.subplots(figsize=(6, 3.6))
        bins = np.logspace(-9, -3, 40)
        for backend, g in sorted(draws.groupby("backend")):
            ax.hist(g["metric_final_error"].clip(lower=1e-9), bins=bins, histtype="step", label=f"{backend} ({len(g)})")
        ax.axvline(draws["metric_dead_zone"].iloc[0], color="0.4", ls="--", lw=1, label="dead zone (nominal)")
        ax.set_xscale("log")
        ax.set_xlabel("final |error|")
        ax.set_ylabel("draws")
        ax.set_title("Monte Carlo: final errors", fontsize=9)
        ax.legend(fontsize=7)
        path = Path(out_dir) / "impulse_scheduling_monte_carlo.png"
        _save(plt, fig, path)
        out.append(("Monte-Carlo final errors per controller", path))
    return out


FIGURES["impulse_scheduling"] = impulse_scheduling


PROFILE_TAUS = np.logspace(0, 3, 121)


def performance_profile(profile: pd.DataFrame, problem: str, out_dir: Path) -> tuple[str, Path] | None:
    """Dolan-More performance profiles of one problem's backends, one panel per settings
    profile (``profile``: the table of :func:`benchmarks.aggregates.performance_profiles`)."""
    if profile.empty or profile["backend"].nunique() < 2:
        return None
    plt = _pyplot()
    settings = sorted(profile["settings"].unique())
    fig, axes = plt.subplots(1, len(settings), figsize=(6 * len(settings), 3.8), sharey=True, squeeze=False)
    for ax, name in zip(axes[0], settings):
        for backend, g in profile[profile["settings"] == name].groupby("backend", sort=True):
            ax.step(g["tau"], g["share"], where="post", label=backend, lw=1)
        ax.set_xscale("log")
        ax.set_ylim(0, 1.02)
        ax.set_xlabel("tau (median solve time over the fastest backend's, per case)")
        ax.set_title(f"{problem}: performance profile ({name})", fontsize=9)
        ax.legend(fontsize=6, ncol=2)
    axes[0][0].set_ylabel("share of its cases solved")
    path = Path(out_dir) / f"{problem}_profile.png"
    _save(plt, fig, path)
    return (f"{problem}: performance profile (Dolan-More) per settings profile", path)


def commit_label(commit, dirty) -> str:
    """A commit as a point label: its first 10 hex digits, ``+`` when the tree was dirty."""
    text = str(commit)[:10] if isinstance(commit, str) and commit else "unknown"
    return text + ("+" if pd.notna(dirty) and bool(dirty) else "")


def trend(history: pd.DataFrame, problem: str, out_dir: Path) -> Path:
    """asv-style trend of one problem across runs: shifted geometric mean of solve time and
    success rate per backend and settings, one point per run labelled with its commit."""
    plt = _pyplot()
    rows = history[history.problem == problem]
    runs = list(dict.fromkeys(history["run_id"]))
    labels = [commit_label(*history.loc[history.run_id == r, ["git_commit", "git_dirty"]].iloc[0]) for r in runs]
    position = {r: i for i, r in enumerate(runs)}
    fig, (ax_time, ax_success) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for (backend, settings), g in rows.groupby(["backend", "settings"], sort=True):
        x = [position[r] for r in g["run_id"]]
        style = "-" if settings == "default" else "--"
        ax_time.plot(x, g["shifted_geomean_s"] * 1e3, style, marker="o", ms=3, lw=1, label=f"{backend} ({settings})")
        ax_success.plot(x, 100 * g["success_rate"], style, marker="o", ms=3, lw=1)
    ax_time.set_yscale("log")
    ax_time.set_ylabel("shifted geomean (ms)")
    ax_success.set_ylabel("success (%)")
    ax_success.set_ylim(-2, 102)
    ax_success.set_xticks(range(len(runs)), labels, rotation=45, ha="right", fontsize=7)
    ax_success.set_xlabel("run (commit)")
    ax_time.set_title(f"{problem}: trend across runs", fontsize=9)
    ax_time.legend(fontsize=6, ncol=3)
    path = Path(out_dir) / f"{problem}_trend.png"
    _save(plt, fig, path)
    return path
