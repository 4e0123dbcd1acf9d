"""Figures (PNG) of the harness (performance profiles, trends) and the helpers the paper
packages draw their figures with (``Problem.figures``: the results table, the run
directory for the arrays stored beside the rows, an output directory -> ``[(title, path)]``).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams["svg.hashsalt"] = "ocsuite"
    return plt


def save(plt, fig, path: Path) -> None:
    """Lay out, write without the (version-dependent) Software stamp, close."""
    fig.tight_layout()
    fig.savefig(path, dpi=90, metadata={"Software": None})
    plt.close(fig)


def load_artifacts(run_dir: Path, row) -> dict | None:
    if not isinstance(row.get("artifact"), str):
        return None
    path = Path(run_dir) / row["artifact"]
    if not path.is_file():
        return None
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def pick_row(frame: pd.DataFrame, instance: str, formulation: str, smoother: str = "none"):
    """The verified row of the first backend (by name) for this instance and formulation."""
    rows = frame[(frame.instance == instance) & (frame.formulation == formulation)
                 & (frame.smoother == smoother) & frame.verified & frame["artifact"].notna()]
    if rows.empty:
        return None
    return rows.sort_values(["backend", "settings", "repeat"]).iloc[0]


def safe_name(name: str) -> str:
    """An instance name as a file name: every character but letters, digits, '.', '-' -> '_'."""
    return re.sub(r"[^A-Za-z0-9.-]", "_", name)


PROFILE_TAUS = np.logspace(0, 3, 121)


def performance_profile(profile: pd.DataFrame, problem: str, out_dir: Path) -> tuple[str, Path] | None:
    """Dolan-More performance profiles of one problem's backends, one panel per settings
    profile (``profile``: the table of :func:`benchmarks.aggregates.performance_profiles`)."""
    if profile.empty or profile["backend"].nunique() < 2:
        return None
    plt = pyplot()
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
    save(plt, fig, path)
    return (f"{problem}: performance profile (Dolan-More) per settings profile", path)


def commit_label(commit, dirty) -> str:
    """A commit as a point label: its first 10 hex digits, ``+`` when the tree was dirty."""
    text = str(commit)[:10] if isinstance(commit, str) and commit else "unknown"
    return text + ("+" if pd.notna(dirty) and bool(dirty) else "")


def trend(history: pd.DataFrame, problem: str, out_dir: Path) -> Path:
    """asv-style trend of one problem across runs: shifted geometric mean of solve time and
    success rate per backend and settings, one point per run labelled with its commit."""
    plt = pyplot()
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
    save(plt, fig, path)
    return path
