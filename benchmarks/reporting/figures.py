"""Figures (PNG) of the harness: performance profiles, trends, convergence histories
(drawn with the helpers of :mod:`ocsuite.plotting`, which the paper packages use too)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ocsuite.plotting import backend_colour, pyplot, safe_name, save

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
            ax.step(g["tau"], g["share"], where="post", label=backend, lw=1, color=backend_colour(backend))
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
        colour = backend_colour(backend)
        ax_time.plot(x, g["shifted_geomean_s"] * 1e3, style, marker="o", ms=3, lw=1, label=f"{backend} ({settings})", color=colour)
        ax_success.plot(x, 100 * g["success_rate"], style, marker="o", ms=3, lw=1, color=colour)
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


# a gap below this share of max(1, |best|) is drawn at it (a log axis has no zero)
GAP_FLOOR = 1e-16
CONVERGENCE_PANELS = (("gap", "|objective - best verified|"), ("primal_infeasibility", "primal infeasibility"),
                      ("dual_infeasibility", "dual infeasibility"))
MAX_CONVERGENCE_FIGURES = 12  # PNGs per problem; the dashboard has every instance


def best_objectives(frame: pd.DataFrame) -> dict[str, float]:
    """Per instance, the best objective among its verified rows, in the problem's sense."""
    best = {}
    for instance, group in frame[frame["verified"].astype(bool) & frame["objective"].notna()].groupby("instance", sort=True):
        sense = group["objective_sense"].dropna()
        values = group["objective"].astype(float)
        best[instance] = float(values.max() if len(sense) and sense.iloc[0] == "max" else values.min())
    return best


def convergence_histories(frame: pd.DataFrame, run_dir: Path) -> dict[tuple[str, str], list[dict]]:
    """Per (instance, formulation), one history per backend and settings profile: the rows'
    first with a history (smoother ``none`` first, then by smoother and repeat), with its
    objective gap to the instance's best verified objective."""
    if "convergence" not in frame:
        return {}
    best = best_objectives(frame)
    rows = frame[frame["convergence"].notna()].copy()
    rows["_plain"] = rows["smoother"] != "none"
    rows = rows.sort_values(["instance", "formulation", "backend", "settings", "_plain", "smoother", "repeat"])
    out: dict[tuple[str, str], list[dict]] = {}
    for (instance, formulation, backend, settings), group in rows.groupby(["instance", "formulation", "backend", "settings"], sort=True):
        row = group.iloc[0]
        path = Path(run_dir) / row["convergence"]
        if not path.is_file():
            continue
        with np.load(path) as data:
            history = {k: data[k] for k in data.files}
        if instance in best:
            floor = GAP_FLOOR * max(1.0, abs(best[instance]))
            history["gap"] = np.maximum(np.abs(history["objective"] - best[instance]), floor)
        else:  # no verified row: no best answer to measure a gap to
            history["gap"] = np.full(len(history["objective"]), np.nan)
        out.setdefault((instance, formulation), []).append({"backend": backend, "settings": settings, **history})
    return out


def convergence_figures(frame: pd.DataFrame, run_dir: Path, problem: str, out_dir: Path) -> list[tuple[str, Path]]:
    """Benchopt-style convergence of one problem's NLP backends, per instance and formulation
    (the first ``MAX_CONVERGENCE_FIGURES``, named instances before members of families):
    the objective gap and the infeasibilities against iteration and against time, one line
    per backend (dashed: ``high_accuracy``)."""
    histories = convergence_histories(frame, run_dir)
    out = []
    plt = pyplot()
    # named instances first, then the members of expanded families (grid points, maps: "family/...")
    pairs = sorted(histories, key=lambda pair: ("/" in pair[0], pair))
    for instance, formulation in pairs[:MAX_CONVERGENCE_FIGURES]:
        lines = histories[(instance, formulation)]
        fig, axes = plt.subplots(len(CONVERGENCE_PANELS), 2, figsize=(9, 7), sharex="col")
        for line in lines:
            style = "-" if line["settings"] == "default" else "--"
            for row, (key, _) in enumerate(CONVERGENCE_PANELS):
                values = np.where(line[key] > 0, line[key], np.nan)
                for col, x in enumerate((line["iteration"], 1e3 * line["time_s"])):
                    axes[row][col].plot(x, values, style, marker=".", ms=3, lw=1, color=backend_colour(line["backend"]),
                                        label=f"{line['backend']} ({line['settings']})")
        for row, (key, label) in enumerate(CONVERGENCE_PANELS):
            if any(np.any(line[key] > 0) for line in lines):
                for col in (0, 1):
                    axes[row][col].set_yscale("log")
            axes[row][0].set_ylabel(label, fontsize=8)
        axes[-1][0].xaxis.get_major_locator().set_params(integer=True)
        axes[-1][0].set_xlabel("iteration")
        axes[-1][1].set_xlabel("time in the recording solve (ms)")
        axes[0][0].set_title(f"{problem}: {instance} ({formulation})", fontsize=9, loc="left")
        axes[0][1].legend(fontsize=6)
        path = Path(out_dir) / f"{problem}_{safe_name(instance)}_{safe_name(formulation)}_convergence.png"
        save(plt, fig, path)
        out.append((f"{instance} ({formulation}): convergence of the NLP backends", path))
    return out
