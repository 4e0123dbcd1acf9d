"""The report of a stored run: Markdown, CSV tables, figures and one HTML page.

Per problem: per backend and settings profile the cases, success rate, median solve
time and the failures by status; the aggregates and a performance profile; per
instance the best and the median objective over the successful rows (in the sense
of the problem's criterion); the problem's own tables and the papers' figures. Then
the claims of the papers against the suite's values, the trend across the runs of
the history table, a comparison with a base run where one is given, and the
environment. Output is a pure function of the run directory (and of the history
table and the base run), so the same input gives the same bytes. The HTML page adds an
interactive dashboard of the same data (:mod:`benchmarks.dashboard`).

Figures are drawn only when what they are drawn from changed: each drawing is keyed by a
hash of its rows, the arrays and instance files they read and the code that draws it
(:func:`benchmarks.figures.cached_figures`), and a progress line on stderr (on a
terminal) names the step under way.
"""

from __future__ import annotations

import math
import sys
from functools import partial
from pathlib import Path

import pandas as pd
from tqdm import tqdm

from ocsuite.benchmarks.reporting import document
from ocsuite.benchmarks.reporting.aggregates import aggregate_table, performance_profiles
from ocsuite.benchmarks.reporting.claims import scope_summary
from ocsuite.benchmarks.reporting.overview import overview_html
from ocsuite.benchmarks.reporting.dashboard import dashboard_data
from ocsuite.benchmarks.reporting.document import Figure, Heading, Table, Text
from ocsuite.benchmarks.reporting.document import fmt as _fmt
from ocsuite.benchmarks.reporting.environment import pin_rows
from ocsuite.benchmarks.reporting.figures import PROFILE_TAUS, commit_label, convergence_figures, performance_profile, trend
from ocsuite.plotting import cached_figures, file_digest, frame_digest
from ocsuite.benchmarks.comparing.history import change_blocks, read_history
from ocsuite.benchmarks.reporting.limitations import limitations_table
from ocsuite.benchmarks.reporting.scaling import MEASURES, scaling_blocks, scaling_figures
from ocsuite.benchmarks.running.store import REPORT_MARKER, RunStore, check_report_dir, load_results, mark_report_dir
from ocsuite import cache
from ocsuite.problems import get_problem, problem_names
from ocsuite.errors import InputError
from ocsuite.backend import STATUSES, SUCCESS_STATUSES


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


def backend_table(frame: pd.DataFrame, name: str) -> Table:
    rows = []
    for (backend, settings), group in frame.groupby(["backend", "settings"], sort=True):
        failures = group.loc[~group["success"], "status"].value_counts()
        ok_verified_false = int(((group["status"].isin(SUCCESS_STATUSES)) & ~group["verified"]).sum())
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
             _fmt(r.shifted_geomean_s * 1e3), f"{r.relative_to_best:.2f}", _fmt(r.peak_rss_mb_median, 4),
             _fmt(r.peak_rss_mb_max, 4)] for r in table.itertuples()]
    return [Text("Shifted geometric mean of solve time (shift 1 ms; a failure costs its time limit), and its ratio "
                 "to the best backend of the same settings; the median and the largest peak resident memory of "
                 "the rows (peak_rss_mb)."),
            document.table(name, ["settings", "backend", "rows", "success", "false success", "shifted geomean (ms)",
                                  "x best", "median peak RSS (MiB)", "max peak RSS (MiB)"], rows)]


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


def environment_table(info: dict) -> Table:
    keys = ["run_id", "suite", "started_utc", "command", "git_commit", "git_dirty", "suite_hash", "python", "os",
            "cpu_model", "cores", "executor", "workers", "scheduler", "shard", "plugins"]
    rows = [[key, " ".join(info[key]) if key == "command" else _fmt(info[key])]
            for key in keys if info.get(key) not in (None, [], "")]
    rows += [[f"threads: {k}", str(v)] for k, v in sorted((info.get("threads") or {}).items())]
    rows += [[f"package: {k}", str(v)] for k, v in sorted((info.get("packages") or {}).items()) if v]
    # what another distribution or a plugin module provided (run.json's providers names ocsuite's own too)
    rows += [[f"provider: {kind.removesuffix('s')} {name}", str(source)]
             for kind, named in sorted((info.get("providers") or {}).items()) for name, source in sorted(named.items())
             if not str(source).startswith("ocsuite ")]
    rows += pin_rows(info)
    rows += [["merged from", ", ".join(m.get("run_id") or "?" for m in info["merged_from"])]] if info.get("merged_from") else []
    return document.table("environment", ["key", "value"], rows)


def history_blocks(history: pd.DataFrame, trends: dict[str, list]) -> list:
    """Trend of solve time and success per backend across the runs of the history table
    (``trends``: each problem's trend figure, drawn by :func:`figure_jobs`'s job)."""
    blocks = [Heading(2, "History"),
              Text(f"{_count(history['run_id'].nunique(), 'run')} of suite {history['suite'].iloc[0]} in the history table, "
                   "oldest first; each point is labelled with its commit.")]
    runs = history.drop_duplicates("run_id")[["run_id", "started_utc", "git_commit", "git_dirty"]]
    blocks.append(document.table("history-runs", ["run", "started (UTC)", "commit"],
                                 [[r.run_id, r.started_utc, commit_label(r.git_commit, r.git_dirty)] for r in runs.itertuples()]))
    blocks += change_blocks(history)
    for problem in sorted(history["problem"].unique()):
        blocks += [Figure(title, path) for title, path in trends.get(problem, [])]
    return blocks


def compare_blocks(base_dir: Path, run_dir: Path) -> list:
    from ocsuite.benchmarks.comparing.compare import Thresholds, compare, summary_blocks

    return [Heading(2, f"Comparison with {Path(base_dir).name}"),
            *summary_blocks(compare(base_dir, run_dir, Thresholds()), Thresholds(), level=3)]


def blocks_of(frame: pd.DataFrame, info: dict, figures: dict, history: pd.DataFrame | None,
              trends: dict, base_dir: Path | None, run_dir: Path) -> list:
    from ocsuite.benchmarks.reporting.claims import NO_CLAIMS, claims_tables, scope_summary
    from ocsuite.problems.configuration import configuration_rows

    blocks = [Heading(1, f"Run {info.get('run_id', '?')}: suite {info.get('suite', '?')}"),
              Text(f"{len(frame)} rows; commit {info.get('git_commit') or 'unknown'}"
                   f"{' (dirty)' if info.get('git_dirty') else ''}; {info.get('cpu_model', '?')}, "
                   f"{info.get('cores', '?')} cores; executor {info.get('executor', '?')} with "
                   f"{info.get('workers', '?')} worker{'' if info.get('workers') == 1 else 's'}."),
              Text("Success = status optimal or feasible and verified by the problem's own model. "
                   "Times are the solve alone (build apart), medians over rows.")]
    for problem, group in frame.groupby("problem", sort=True):
        blocks += [Heading(2, problem), Heading(3, "Backends"), backend_table(group, f"{problem}-backends"),
                   Heading(3, "Aggregates"), *aggregates_blocks(group, f"{problem}-aggregates"),
                   Heading(3, "Instances"), instance_table(group, f"{problem}-instances")]
        if problem in problem_names():
            blocks += get_problem(problem).report_blocks(group)
        if figures.get(problem):
            blocks += [Heading(3, "Figures"), *(Figure(title, path) for title, path in figures[problem])]
    blocks += scaling_blocks(frame)
    claims, sensitivity = claims_tables(frame)
    # the papers' sections are those of the problems with rows in the run (a plugin's run has none of the bundled)
    configuration = configuration_rows(sorted(set(frame["problem"])))
    blocks.append(Heading(2, "Claims of the papers"))
    if len(claims.frame):
        blocks += [
            Text("Each claim the suite checks: the paper's value, the suite's value from this run's rows, and "
                 "whether it is reproduced ('not run' where this run has no rows for it). Its scope says what it "
                 "asks: 'paper', the paper's sentence on the paper's case; 'robustness', the same claim over perturbed "
                 "draws, other steps or points; 'mechanism', an ablation of the stated cause. Robustness and "
                 "mechanism rows are the suite's extensions: their 'no' is not the paper failing. A note beside a "
                 "'no' says 'cause' only where an experiment removed the cause in a model variant and the claim then "
                 "held."),
            Text(scope_summary(claims.frame)),
            claims,
            Heading(3, "Sensitivity of the verdicts"),
            Text("For each claim, the choices its verdict depends on that the paper does not print, each alternative "
                 "tried one at a time (the others at the suite's default), and the verdict under it: re-judged on "
                 "this run's rows for a reading of the rule, re-simulated on the model for a configuration. A claim "
                 "whose verdict no alternative flips is robust; otherwise it hinges on the choices named in the "
                 "claims table."),
            sensitivity]
    else:
        blocks.append(Text(f"{NO_CLAIMS.capitalize()}."))
    if configuration:
        blocks += [
            Heading(3, "Printed configuration"),
            Text("Every value of the papers' configurations that the bundled instance files use: printed by the "
                 "paper (with where and the sentence), or a documented choice (with its reason and the sentence it "
                 "serves). The values are read from the instance files (configuration.toml of each paper package)."),
            document.table("configuration", ["paper", "file", "key", "value", "source", "where", "paper's sentence", "reason"],
                           [[e.paper, e.file, e.key, _value(e.value), e.source, e.where, e.quote, e.reason]
                            for e in configuration])]
    blocks += [
        Heading(2, "Known limitations"),
        Text("Every backend and settings profile below 100% success, with the cause of its failed rows: "
             "solver (a limit or defect of the solver), formulation (a formulation the solver cannot "
             "accept, kept on purpose) or suite (ours, not yet fixed), and the evidence "
             "(the known_limitations.toml of each paper package). 'not triaged' means no known cause covers the rows."),
        limitations_table(frame)]
    if history is not None and len(history):
        blocks += history_blocks(history, trends)
    if base_dir is not None:
        blocks += compare_blocks(base_dir, run_dir)
    blocks += [Heading(2, "Environment"), environment_table(info)]
    return blocks


def _value(value) -> str:
    if isinstance(value, dict):
        return ", ".join(f"{k} = {_value(v)}" for k, v in value.items())
    return str(value)


def _profile_figure(profile: pd.DataFrame, problem: str, out_dir: Path) -> list:
    figure = performance_profile(profile, problem, out_dir)
    return [figure] if figure is not None else []


def _trend_figure(history: pd.DataFrame, problem: str, out_dir: Path) -> list:
    return [(f"{problem}: shifted geometric mean of solve time and success rate per backend across runs",
             trend(history, problem, out_dir))]


def _artifacts_digest(run_dir: Path, rows: pd.DataFrame, column: str = "artifact") -> str:
    names = sorted({a for a in rows[column] if isinstance(a, str)}) if column in rows else []
    return cache.digest(*((name, file_digest(Path(run_dir) / name)) for name in names))


# what the convergence figures read of the rows (besides the histories themselves)
CONVERGENCE_COLUMNS = ["instance", "formulation", "backend", "settings", "smoother", "repeat", "verified", "objective",
                       "objective_sense", "convergence"]


# what the harness measured: a problem's figures draw answers, not these, so a new run of
# the same code and answers finds its figures drawn
MEASURED = ["run_id", "build_time_s", "solve_time_s", "smooth_time_s", "wall_time_s", "backend_solve_time_s",
            "peak_rss_mb"]


def figure_jobs(frame: pd.DataFrame, run_dir: Path, out_dir: Path, profiles: dict,
                history: pd.DataFrame | None) -> list[tuple[str, tuple, partial]]:
    """(name, inputs, draw) of every drawing: a problem's own figures (its rows but their
    ``MEASURED`` columns, the arrays they name, the planned instances and the package's
    code), its performance profile, its convergence histories (where the run has them:
    the rows' answers and the history files) and its trend."""
    import ocsuite.problems

    shared = cache.source_hash(Path(ocsuite.problems.__file__).parent)
    # the planned instance files by their SHA-256 (cases.json itself names the run)
    planned = cache.digest(sorted((n, s.sha256) for n, s in RunStore(Path(run_dir)).sources().items()))
    jobs = []
    for problem in sorted(set(frame["problem"])):
        if problem in problem_names():
            rows = frame[frame["problem"] == problem]
            spec = get_problem(problem)
            inputs = (frame_digest(rows.drop(columns=MEASURED, errors="ignore")), planned, _artifacts_digest(run_dir, rows),
                      shared, cache.source_hash(spec.package_dir))
            jobs.append((f"{problem}/figures", inputs, partial(spec.figures, rows, Path(run_dir), out_dir)))
        jobs.append((f"{problem}/profile", (frame_digest(profiles[problem]),),
                     partial(_profile_figure, profiles[problem], problem, out_dir)))
        rows = frame[frame["problem"] == problem]
        if "size" in rows and rows["size"].notna().any():
            columns = [c for c in ("size", "formulation", "backend", "settings", "success", "repeat",
                                   *(m for m, _ in MEASURES)) if c in rows]
            jobs.append((f"{problem}/scaling", (frame_digest(rows[columns]), problem),
                         partial(scaling_figures, rows, problem, out_dir)))
        if "convergence" in rows and rows["convergence"].notna().any():
            inputs = (frame_digest(rows[CONVERGENCE_COLUMNS]), _artifacts_digest(run_dir, rows, "convergence"), problem)
            jobs.append((f"{problem}/convergence", inputs, partial(convergence_figures, rows, Path(run_dir), problem, out_dir)))
    for problem in sorted(history["problem"].unique()) if history is not None and len(history) else []:
        jobs.append((f"{problem}/trend", (frame_digest(history), problem), partial(_trend_figure, history, problem, out_dir)))
    return jobs


def write_report(run_dir: Path, out: Path | None = None, base: Path | None = None) -> Path:
    """Write ``report.md``, ``report.html``, ``tables/*.csv`` and the figures; return the Markdown's path."""
    frame, info = load_results(run_dir)
    if base is not None:
        load_results(base)  # a bad base run stops the report before anything is written
    out_dir = Path(out) if out else Path(run_dir)
    if any(p.exists() and not p.is_dir() for p in (out_dir, *out_dir.parents)):
        raise InputError(f"--out: {out_dir} is (inside) a file; expected a directory")
    check_report_dir(out_dir)  # nothing of a user's is overwritten
    history = read_history(Path(run_dir), info)
    out_dir.mkdir(parents=True, exist_ok=True)
    if not (out_dir / REPORT_MARKER).exists():
        mark_report_dir(out_dir, [])  # ours from the first file on, even if the report stops half-way
    profiles = {problem: performance_profiles(frame[frame["problem"] == problem], PROFILE_TAUS)
                for problem in sorted(set(frame["problem"]))}
    jobs = figure_jobs(frame, Path(run_dir), out_dir, profiles, history)
    with tqdm(total=len(jobs) + 2, desc="report", unit="step", file=sys.stderr, disable=None, leave=False) as progress:
        drawn = {}
        for name, inputs, draw in jobs:
            progress.set_postfix_str(name, refresh=True)
            drawn[name] = cached_figures(name, inputs, draw, out_dir)
            progress.update()
        figures = {p: drawn.get(f"{p}/figures", []) + drawn[f"{p}/profile"] + drawn.get(f"{p}/scaling", [])
                   + drawn.get(f"{p}/convergence", [])
                   for p in profiles}
        trends = {name.split("/")[0]: found for name, found in drawn.items() if name.endswith("/trend")}
        progress.set_postfix_str("tables and claims", refresh=True)
        blocks = blocks_of(frame, info, figures, history, trends, base, Path(run_dir))
        written = document.write_tables(blocks, out_dir / "tables")
        for problem, profile in profiles.items():  # the data of each profile figure
            if len(profile):
                written.append(out_dir / "tables" / f"{problem}_performance_profile.csv")
                profile.to_csv(written[-1], index=False, float_format="%.6g")
        path = out_dir / "report.md"
        path.write_text(document.to_markdown(blocks))
        progress.update()
        progress.set_postfix_str("page", refresh=True)
        # the page draws the profiles and trends itself, interactive
        harness = {png for name, found in drawn.items() if not name.endswith("/figures") for _, png in found}
        page = [b for b in blocks if not (isinstance(b, Figure) and b.path in harness)]
        title = f"ocsuite: run {info.get('run_id', '?')}, suite {info.get('suite', '?')}"
        data = dashboard_data(frame, profiles, history, Path(run_dir))
        claims = next((b.frame for b in blocks if isinstance(b, document.Table) and b.name == "claims"), pd.DataFrame())
        data["claims"] = scope_summary(claims)
        data["overview"] = overview_html(frame, claims)
        (out_dir / "report.html").write_text(document.to_html(page, title, data))
        progress.update()
    mark_report_dir(out_dir, [path, out_dir / "report.html", *written, *(png for found in drawn.values() for _, png in found)])
    cache.prune()
    return path
