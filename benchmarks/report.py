"""The report of a stored run: Markdown, CSV tables, figures and one HTML page.

Per problem: per backend and settings profile the cases, success rate, median solve
time and the failures by status; the aggregates and a performance profile; per
instance the best and the median objective over the successful rows (in the sense
of the problem's criterion); the problem's own tables and the papers' figures. Then
the claims of the papers against the suite's values, the trend across the runs of
the history table, a comparison with a base run where one is given, and the
environment. Output is a pure function of the run directory (and of the history
table and the base run), so the same input gives the same bytes.
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from benchmarks import document
from benchmarks.aggregates import aggregate_table, performance_profiles
from benchmarks.document import Figure, Heading, Table, Text
from benchmarks.figures import FIGURES, PROFILE_TAUS, commit_label, performance_profile, trend
from benchmarks.history import read_history
from benchmarks.limitations import limitations_table
from benchmarks.store import load_results
from problems.errors import InputError
from solvers.base import STATUSES


def _fmt(value, digits: int = 4) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


def backend_table(frame: pd.DataFrame, name: str) -> Table:
    rows = []
    for (backend, settings), group in frame.groupby(["backend", "settings"], sort=True):
        failures = group.loc[~group["success"], "status"].value_counts()
        ok_verified_false = int(((group["status"].isin(["optimal", "feasible"])) & ~group["verified"]).sum())
        failure_text = ", ".join(f"{s} {int(failures[s])}" for s in STATUSES if s in failures) or "-"
        if ok_verified_false:
            failure_text += f" (of which {ok_verified_false} reported solved but failed verification)"
        solve = group.loc[group["status"] != "unavailable", "solve_time_s"].dropna()
        rows.append([
            backend, settings, str(len(group)), f"{100.0 * group['success'].mean():.1f}%",
            _fmt(solve.median() * 1e3 if len(solve) else math.nan),
            _fmt(group.loc[group["success"], "solve_time_s"].min() * 1e3 if group["success"].any() else math.nan),
            failure_text,
        ])
    return document.table(name, ["backend", "settings", "cases", "success", "median solve (ms)", "min solve (ms)",
                                 "failures by status"], rows)


def aggregates_blocks(frame: pd.DataFrame, name: str) -> list:
    table = aggregate_table(frame)
    rows = [[r.settings, r.backend, str(r.rows), f"{100 * r.success_rate:.1f}%", f"{100 * r.false_success_rate:.1f}%",
             _fmt(r.shifted_geomean_s * 1e3), f"{r.relative_to_best:.2f}"] for r in table.itertuples()]
    return [Text("Shifted geometric mean of solve time (shift 1 ms; a failure costs its time limit), and its ratio "
                 "to the best backend of the same settings."),
            document.table(name, ["settings", "backend", "rows", "success", "false success", "shifted geomean (ms)",
                                  "x best"], rows)]


def instance_table(frame: pd.DataFrame, name: str) -> Table:
    rows = []
    for instance, group in frame.groupby("instance", sort=True):
        sense = group["objective_sense"].dropna()
        sense = sense.iloc[0] if len(sense) else "min"
        ok = group[group["success"]]
        if len(ok):
            best_index = ok["objective"].idxmax() if sense == "max" else ok["objective"].idxmin()
            best = ok.loc[best_index]
            best_text = f"{_fmt(float(best['objective']), 6)} ({best['backend']}, {best['formulation']})"
            median = _fmt(float(ok["objective"].median()), 6)
        else:
            best_text, median = "-", "-"
        rows.append([instance, sense, f"{len(ok)}/{len(group)}", best_text, median])
    return document.table(name, ["instance", "sense", "successful rows", "best objective (backend, formulation)",
                                 "median objective"], rows)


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


def region_table(frame: pd.DataFrame) -> list:
    """Fig. 10: what the paper says of the region against what the suite finds."""
    rows = []
    verified = frame[frame.verified].sort_values(["instance", "backend", "settings", "repeat"])
    for _, r in verified.drop_duplicates(["instance", "backend"]).iterrows():  # its first settings and repeat
        rows.append([r.instance, r.backend,
                     "inside the band between the left and right cylinder axes",
                     f"{100 * r.metric_region_between_side_axes:.1f}% of region points inside the band (width {r.metric_side_axes_width:.4f})"])
        rows.append([r.instance, r.backend,
                     "a parallelogram: the two axes and two lines parallel to the middle cylinder",
                     f"mismatch with that parallelogram {100 * r.metric_parallelogram_mismatch:.1f}% of its points; "
                     f"middle-parallel lines at {r.metric_middle_line_low:.4f} and {r.metric_middle_line_high:.4f} from the middle axis"])
        rows.append([r.instance, r.backend,
                     "eq. 19 (beta diag(3, 1, gamma), 0 <= gamma <= 8) covers the region",
                     f"closed form for every gamma in [{r.metric_family_gamma_low:g}, {r.metric_family_gamma_high:g}] with "
                     f"diag({r.metric_family_a:g}, {r.metric_family_b:g}, gamma): {int(r.metric_family_lp_mismatch)} grid points "
                     f"differ from the LP region; at gamma = 0 exactly every point qualifies (the diagonal is singular)"])
    return [document.table("accommodation_region-paper", ["instance", "backend", "paper (Section 4.2)", "suite"], rows)]


def cone_table(frame: pd.DataFrame) -> list:
    """Section 2.4: the dominant fraction of the PSD cross-section, exact and sampled."""
    from problems.accommodation import dominant_fraction_exact, dominant_fraction_sample

    rows = []
    for n in range(2, 7):
        tilt = 0.0 if n <= 4 else 3.5
        estimate, low, high = dominant_fraction_sample(n, 400_000, seed=n, tilt=tilt)
        exact = dominant_fraction_exact(n)
        rows.append([str(n), f"{exact:.6g}", f"{estimate:.6g}", f"[{low:.6g}, {high:.6g}]",
                     "yes" if low <= exact <= high else "no", "uniform" if not tilt else f"det^{tilt:g} importance"])
    return [document.table("inverse_accommodation-cones", ["n", "exact 1/Gamma_n((n+1)/2)", "sampled", "95% interval",
                                                           "exact inside", "sampler"], rows)]


def impulse_table(frame: pd.DataFrame) -> list:
    """Per controller: the single instances, and the Monte-Carlo draws aggregated
    (success = final error within the dead zone; error quantiles)."""
    rows = []
    frame = frame[frame["verified"]]
    single = frame[~frame["instance"].str.contains("/draw=")]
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
    draws = frame[frame["instance"].str.contains("/draw=")].copy()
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


PROBLEM_TABLES = {"impulse_scheduling": ("Controllers", impulse_table),
                  "slider_planning": ("Paths", slider_planning_table),
                  "accommodation_region": ("Paper and suite", region_table),
                  "inverse_accommodation": ("Cones (Section 2.4; n = 2 is 2/pi)", cone_table)}


def environment_table(info: dict) -> Table:
    keys = ["run_id", "suite", "started_utc", "command", "git_commit", "git_dirty", "suite_hash", "python", "os",
            "cpu_model", "cores", "executor", "workers", "scheduler", "shard", "plugins"]
    rows = [[key, " ".join(info[key]) if key == "command" else _fmt(info[key])]
            for key in keys if info.get(key) not in (None, [], "")]
    rows += [[f"threads: {k}", str(v)] for k, v in sorted((info.get("threads") or {}).items())]
    rows += [[f"package: {k}", str(v)] for k, v in sorted((info.get("packages") or {}).items()) if v]
    rows += [["merged from", ", ".join(m.get("run_id") or "?" for m in info["merged_from"])]] if info.get("merged_from") else []
    return document.table("environment", ["key", "value"], rows)


def history_blocks(history: pd.DataFrame, out_dir: Path) -> list:
    """Trend of solve time and success per backend across the runs of the history table."""
    blocks = [Heading(2, "History"),
              Text(f"{_count(history['run_id'].nunique(), 'run')} of suite {history['suite'].iloc[0]} in the history table, "
                   "oldest first; each point is labelled with its commit.")]
    runs = history.drop_duplicates("run_id")[["run_id", "started_utc", "git_commit", "git_dirty"]]
    blocks.append(document.table("history-runs", ["run", "started (UTC)", "commit"],
                                 [[r.run_id, r.started_utc, commit_label(r.git_commit, r.git_dirty)] for r in runs.itertuples()]))
    for problem in sorted(history["problem"].unique()):
        path = trend(history, problem, out_dir)
        blocks.append(Figure(f"{problem}: shifted geometric mean of solve time and success rate per backend across runs", path))
    return blocks


def compare_blocks(base_dir: Path, run_dir: Path) -> list:
    from benchmarks.compare import Thresholds, compare, summary_blocks

    return [Heading(2, f"Comparison with {Path(base_dir).name}"),
            *summary_blocks(compare(base_dir, run_dir, Thresholds()), Thresholds(), level=3)]


def blocks_of(frame: pd.DataFrame, info: dict, figures: dict, history: pd.DataFrame | None,
              out_dir: Path, base_dir: Path | None, run_dir: Path) -> list:
    from benchmarks.claims import claims_table

    blocks = [Heading(1, f"Run {info.get('run_id', '?')}: suite {info.get('suite', '?')}"),
              Text(f"{len(frame)} rows; commit {info.get('git_commit') or 'unknown'}"
                   f"{' (dirty)' if info.get('git_dirty') else ''}; {info.get('cpu_model', '?')}, "
                   f"{info.get('cores', '?')} cores; executor {info.get('executor', '?')} with "
                   f"{info.get('workers', '?')} workers."),
              Text("Success = status optimal or feasible and verified by the problem's own model. "
                   "Times are the solve alone (build apart), medians over rows.")]
    for problem, group in frame.groupby("problem", sort=True):
        blocks += [Heading(2, problem), Heading(3, "Backends"), backend_table(group, f"{problem}-backends"),
                   Heading(3, "Aggregates"), *aggregates_blocks(group, f"{problem}-aggregates"),
                   Heading(3, "Instances"), instance_table(group, f"{problem}-instances")]
        if problem in PROBLEM_TABLES:
            title, make = PROBLEM_TABLES[problem]
            blocks += [Heading(3, title), *make(group)]
        if figures.get(problem):
            blocks += [Heading(3, "Figures"), *(Figure(title, path) for title, path in figures[problem])]
    blocks += [Heading(2, "Claims of the papers"),
               Text("Each claim the suite checks: the paper's value, the suite's value from this run's rows, and "
                    "whether it is reproduced ('not run' where this run has no rows for it)."),
               claims_table(frame),
               Heading(2, "Known limitations"),
               Text("Every backend and settings profile below 100% success, with the cause of its failed rows: "
                    "solver (a limit or defect of the solver), formulation (a formulation the solver cannot "
                    "accept, kept on purpose) or suite (ours, not yet fixed), and the evidence "
                    "(problems/triage/known_limitations.toml). 'not triaged' means no known cause covers the rows."),
               limitations_table(frame)]
    if history is not None and len(history):
        blocks += history_blocks(history, out_dir)
    if base_dir is not None:
        blocks += compare_blocks(base_dir, run_dir)
    blocks += [Heading(2, "Environment"), environment_table(info)]
    return blocks


def write_report(run_dir: Path, out: Path | None = None, base: Path | None = None) -> Path:
    """Write ``report.md``, ``report.html``, ``tables/*.csv`` and the figures; return the Markdown's path."""
    frame, info = load_results(run_dir)
    if base is not None:
        load_results(base)  # a bad base run stops the report before anything is written
    out_dir = Path(out) if out else Path(run_dir)
    if any(p.exists() and not p.is_dir() for p in (out_dir, *out_dir.parents)):
        raise InputError(f"--out: {out_dir} is (inside) a file; expected a directory")
    history = read_history(Path(run_dir), info)
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = {problem: draw(frame, Path(run_dir), out_dir)
               for problem, draw in FIGURES.items() if problem in set(frame["problem"])}
    profiles = {problem: performance_profiles(frame[frame["problem"] == problem], PROFILE_TAUS)
                for problem in sorted(set(frame["problem"]))}
    for problem, profile in profiles.items():
        figure = performance_profile(profile, problem, out_dir)
        if figure is not None:
            figures.setdefault(problem, []).append(figure)
    blocks = blocks_of(frame, info, figures, history, out_dir, base, Path(run_dir))
    document.write_tables(blocks, out_dir / "tables")
    for problem, profile in profiles.items():  # the data of each profile figure
        if len(profile):
            profile.to_csv(out_dir / "tables" / f"{problem}_performance_profile.csv", index=False, float_format="%.6g")
    title = f"ocsuite: run {info.get('run_id', '?')}, suite {info.get('suite', '?')}"
    (out_dir / "report.html").write_text(document.to_html(blocks, title))
    path = out_dir / "report.md"
    path.write_text(document.to_markdown(blocks))
    return path
