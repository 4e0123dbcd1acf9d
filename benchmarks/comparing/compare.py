"""Compare two stored runs case by case (in the spirit of asv's ``compare``).

Cases are matched on (problem, instance, formulation, backend, settings, smoother); the
repeats of a case are its samples. A case whose ``formulation_version`` differs between
the runs (its instance data or its problem's formulation changed) is listed as
"formulation changed" and not compared further: a different problem is no regression.
Otherwise a case regresses when:

- ``time``: its median solve time grew by more than ``factor`` (default 1.25) and a
  one-sided Mann-Whitney rank test says so at ``alpha`` (default 0.05); that needs at
  least 3 repeats on each side, and a case with fewer is listed as "time not tested",
  never as a regression; cases whose medians are both below ``min_time_s`` (default
  1 ms) are not timed, as their differences are noise on these machines;
- ``success``: it succeeded in the base run and not in the new one;
- ``objective``: among rows that succeeded in both, the new objective is worse (in the
  problem's sense) than the base one by more than ``objective_rtol`` (relative, with
  an absolute floor of the same size);
- ``status``: its set of statuses changed to include one the base run did not have;
- ``missing``: it is in the base run and not in the new one.

Gained successes, speed-ups (confirmed by the same rank test) and new cases are
reported but never fail. Bad lines of a run's ``rows.jsonl`` are left out (with a
warning, :mod:`benchmarks.readers`); the comparison says how many, and a case missing
from a new run that has them says so.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from ocsuite.benchmarks.reporting import document
from ocsuite.benchmarks.reporting.document import Heading, Text
from ocsuite.benchmarks.running.store import RunData, load_run

KEY = ["problem", "instance", "formulation", "backend", "settings", "smoother"]
CHECKS = ("time", "success", "objective", "status", "missing")


@dataclass
class Thresholds:
    factor: float = 1.25
    alpha: float = 0.05
    min_time_s: float = 1e-3
    objective_rtol: float = 1e-6
    fail_on: tuple[str, ...] = CHECKS


@dataclass
class Comparison:
    regressions: list[dict] = field(default_factory=list)
    improvements: list[dict] = field(default_factory=list)
    changed: list[dict] = field(default_factory=list)  # formulation changed: not compared
    untimed: list[dict] = field(default_factory=list)  # too few repeats for the rank test
    new_cases: int = 0
    matched: int = 0
    notes: list[str] = field(default_factory=list)  # what the readers left out of either run


MIN_REPEATS = 3  # a side, for the rank test: with 3 a side the smallest p is exactly 0.05


def _time_verdict(base: pd.Series, new: pd.Series, t: Thresholds) -> tuple[str, float, float | None]:
    """("slower" | "faster" | "same" | "untested" | "untimed", median ratio, p-value)."""
    base, new = base.dropna(), new.dropna()
    if base.empty or new.empty:
        return "untimed", float("nan"), None
    ratio = float(new.median() / base.median()) if base.median() > 0 else float("inf")
    if max(base.median(), new.median()) < t.min_time_s:
        return "untimed", ratio, None
    if len(base) < MIN_REPEATS or len(new) < MIN_REPEATS:
        return "untested", ratio, None
    from scipy.stats import mannwhitneyu

    if ratio > t.factor:
        p = float(mannwhitneyu(new, base, alternative="greater").pvalue)
        return ("slower" if p <= t.alpha else "same"), ratio, p
    if ratio < 1.0 / t.factor:
        p = float(mannwhitneyu(new, base, alternative="less").pvalue)
        return ("faster" if p <= t.alpha else "same"), ratio, p
    return "same", ratio, None


def _versions(frame: pd.DataFrame) -> set:
    if "formulation_version" not in frame:
        return set()
    return set(frame["formulation_version"].dropna())


def _left_out(label: str, directory: Path, run: RunData) -> list[str]:
    if not run.left_out:
        return []
    lines = f"{run.left_out} bad line{'' if run.left_out == 1 else 's'}"
    return [f"The {label} run's rows.jsonl ({directory}) has {lines} (not JSON, cut off, or not a row of a planned case), "
            "left out: their cases count as missing."]


def compare(base_dir: Path, new_dir: Path, t: Thresholds) -> Comparison:
    base_run, new_run = load_run(base_dir), load_run(new_dir)
    base, new = base_run.frame, new_run.frame
    out = Comparison(notes=_left_out("base", base_dir, base_run) + _left_out("new", new_dir, new_run))
    missing = "not in the new run" + (f" (its rows.jsonl has {new_run.left_out} bad line{'' if new_run.left_out == 1 else 's'}, "
                                      "left out)" if new_run.left_out else "")
    base_groups = dict(tuple(base.groupby(KEY, sort=True)))
    new_groups = dict(tuple(new.groupby(KEY, sort=True)))
    out.new_cases = len(set(new_groups) - set(base_groups))
    for key, b in sorted(base_groups.items()):
        case = " | ".join(str(k) for k in key)
        n = new_groups.get(key)
        if n is None:
            out.regressions.append({"case": case, "check": "missing", "detail": missing})
            continue
        out.matched += 1
        old_versions, new_versions = _versions(b), _versions(n)
        if old_versions and new_versions and old_versions != new_versions:
            out.changed.append({"case": case, "detail": f"formulation version {', '.join(sorted(old_versions))} -> "
                                                         f"{', '.join(sorted(new_versions))}"})
            continue
        verdict, ratio, p = _time_verdict(b["solve_time_s"], n["solve_time_s"], t)
        medians = f"({b['solve_time_s'].median():.3g} s -> {n['solve_time_s'].median():.3g} s)"
        if verdict == "slower":
            out.regressions.append({"case": case, "check": "time",
                                    "detail": f"median solve time x{ratio:.2f} {medians}, rank test p = {p:.3g}"})
        elif verdict == "faster":
            out.improvements.append({"case": case, "check": "time", "detail": f"median solve time x{ratio:.2f}, rank test p = {p:.3g}"})
        elif verdict == "untested":
            out.untimed.append({"case": case, "detail": f"median solve time x{ratio:.2f} {medians}; "
                                                        f"{len(b)} and {len(n)} repeats, {MIN_REPEATS} a side needed"})
        if b["success"].any() and not n["success"].any():
            out.regressions.append({"case": case, "check": "success", "detail": f"success lost (now {', '.join(sorted(set(n['status'])))})"})
        elif n["success"].any() and not b["success"].any():
            out.improvements.append({"case": case, "check": "success", "detail": "success gained"})
        both_b, both_n = b[b["success"]]["objective"], n[n["success"]]["objective"]
        if len(both_b) and len(both_n):
            sense = b["objective_sense"].dropna().iloc[0] if b["objective_sense"].notna().any() else "min"
            old, now = float(both_b.median()), float(both_n.median())
            worse = (now - old) if sense == "min" else (old - now)
            if worse > t.objective_rtol * max(1.0, abs(old)):
                out.regressions.append({"case": case, "check": "objective",
                                        "detail": f"objective {old:.6g} -> {now:.6g} ({sense})"})
        new_statuses = set(n["status"]) - set(b["status"])
        if new_statuses:
            out.regressions.append({"case": case, "check": "status", "detail": f"new status {', '.join(sorted(new_statuses))}"})
    out.regressions = [r for r in out.regressions if r["check"] in t.fail_on] + \
        [dict(r, ignored=True) for r in out.regressions if r["check"] not in t.fail_on]
    return out


def summary_blocks(result: Comparison, t: Thresholds, level: int = 2) -> list:
    """The comparison as report blocks: the thresholds, the regressions, the improvements."""
    failing = [r for r in result.regressions if not r.get("ignored")]
    ignored = [r for r in result.regressions if r.get("ignored")]
    return [
        Text(f"{result.matched} case{'' if result.matched == 1 else 's'} matched, {result.new_cases} new; thresholds: time x{t.factor:g} "
             f"(rank test at {t.alpha:g}, {MIN_REPEATS}+ repeats a side, medians under {t.min_time_s:g} s not timed), "
             f"objective rtol {t.objective_rtol:g}; failing checks: {', '.join(t.fail_on)}."),
        *(Text(note) for note in result.notes),
        Heading(level, f"Regressions ({len(failing)})"),
        Text("Each fails the run (exit status 1)."),
        document.table("compare-regressions", ["case", "check", "detail"],
                       [[r["case"], r["check"], r["detail"]] for r in failing]),
        Heading(level, f"Regressions not failing the run ({len(ignored)})"),
        Text("Regressions of the checks left out of --fail-on: listed, never failing."),
        document.table("compare-regressions-not-failing", ["case", "check", "detail"],
                       [[r["case"], r["check"], r["detail"]] for r in ignored]),
        Heading(level, f"Improvements ({len(result.improvements)})"),
        document.table("compare-improvements", ["case", "check", "detail"],
                       [[r["case"], r["check"], r["detail"]] for r in result.improvements]),
        Heading(level, f"Formulation changed ({len(result.changed)})"),
        Text("Cases whose formulation version differs (instance data or the problem's formulation changed): "
             "not compared, never a regression."),
        document.table("compare-formulation-changed", ["case", "detail"], [[r["case"], r["detail"]] for r in result.changed]),
        Heading(level, f"Time not tested ({len(result.untimed)})"),
        Text(f"Cases with fewer than {MIN_REPEATS} repeats on a side: their solve times are listed, never judged."),
        document.table("compare-time-not-tested", ["case", "detail"], [[r["case"], r["detail"]] for r in result.untimed]),
    ]


def render(result: Comparison, base_dir: Path, new_dir: Path, t: Thresholds) -> str:
    return document.to_markdown([Heading(1, f"Comparison: {base_dir} -> {new_dir}"), *summary_blocks(result, t)])
