"""The claims table: the claims each registered problem checks (``Problem.claims``), the
paper's value, the suite's value, a verdict (the claim record and the helpers a paper
package writes its claims with are in :mod:`ocsuite.claims`).

Each claim names where the paper makes it, states it, gives the printed value, and
computes the suite's value from a run's rows (or from the model where the claim is a
property of the model alone, such as a cone's volume fraction). A claim whose rows the
run does not have is ``not run``. The verdicts are the comparison rule written beside
each claim; nothing here is tuned to make a claim hold.
"""

from __future__ import annotations

import pandas as pd

from ocsuite.benchmarks.reporting import document
from ocsuite.claims import SCOPES


def _verdict(result: tuple[str, bool] | None) -> tuple[str, str]:
    if result is None:
        return "-", "not run"
    return result[0], "yes" if result[1] else "no"


NO_CLAIMS = "no claims for the problems of this run"


def _judged(frame: pd.DataFrame):
    """(problem, claim, suite value, verdict, sensitivity rows) for every claim of the
    registered problems that have rows in the run."""
    from ocsuite.problems import problems

    present = set(frame["problem"]) if "problem" in frame else set()
    for problem in problems().values():
        if problem.name not in present:
            continue
        for claim in problem.claims():
            value, verdict = _verdict(claim.check(frame))
            variants = claim.sensitivity(frame) if claim.sensitivity is not None and verdict != "not run" else None
            yield problem, claim, value, verdict, variants


def sensitivity_summary(verdict: str, variants: list | None) -> str:
    """"robust" when no alternative flips the verdict; otherwise the choices it hinges on."""
    if verdict == "not run":
        return "-"
    if variants is None:
        return "not assessed"
    if not variants:
        return "no unprinted choice"
    flips = {}
    for v in variants:
        if v.reproduced is not None and ("yes" if v.reproduced else "no") != verdict:
            flips.setdefault(v.choice, []).append(v.alternative)
    judged = sum(v.reproduced is not None for v in variants if not v.default)
    if not flips:
        return f"robust ({judged} alternatives of {len({v.choice for v in variants})} choices)"
    return "hinges on " + "; ".join(f"{choice} (flipped by {', '.join(alts)})" for choice, alts in flips.items())


def claims_tables(frame: pd.DataFrame) -> tuple[document.Table, document.Table]:
    """The claims table (the claims of every registered problem with rows in the run, in
    registry order, judged on the run's rows, each with its scope and how its verdict depends on unprinted choices) and
    the sensitivity table (the verdict under each alternative of each such choice)."""
    rows, sensitivity = [], []
    for problem, claim, value, verdict, variants in _judged(frame):
        note = claim.cause() if verdict == "no" and claim.cause is not None else ""
        rows.append([claim.key, claim.scope, problem.name, claim.paper, claim.statement, claim.paper_value, value,
                     claim.rule, verdict, sensitivity_summary(verdict, variants), note])
        for v in variants or []:
            sensitivity.append([claim.key, claim.scope, v.choice, v.alternative, "yes" if v.default else "", v.suite_value,
                                "-" if v.reproduced is None else ("yes" if v.reproduced else "no")])
    claims = document.table("claims", ["claim", "scope", "problem", "paper", "statement", "paper value", "suite value", "rule",
                                       "reproduced", "sensitivity", "note"], rows)
    table = document.table("claims-sensitivity", ["claim", "scope", "choice", "alternative", "suite default", "suite value",
                                                  "reproduced"], sensitivity)
    return claims, table


def claims_table(frame: pd.DataFrame) -> document.Table:
    return claims_tables(frame)[0]


def scope_counts(claims: pd.DataFrame) -> dict[str, dict[str, int]]:
    """Per scope, the verdict counts of a claims table (as written to ``tables/claims.csv``)."""
    out = {}
    for scope in SCOPES:
        verdicts = claims.loc[claims["scope"] == scope, "reproduced"].value_counts() if "scope" in claims else pd.Series(dtype=int)
        out[scope] = {v: int(verdicts.get(v, 0)) for v in ("yes", "no", "not run")}
    return out


def scope_summary(claims: pd.DataFrame) -> str:
    """"paper claims: 9 yes, 4 no, 2 not run; suite extensions (robustness, mechanism): ...": a
    "no" of an extension never reads as the paper failing; :data:`NO_CLAIMS` for a table without claims."""
    if not len(claims):
        return NO_CLAIMS
    counts = scope_counts(claims)

    def line(c: dict) -> str:
        return ", ".join(f"{c[v]} {v}" for v in ("yes", "no", "not run"))

    extension = {v: counts["robustness"][v] + counts["mechanism"][v] for v in ("yes", "no", "not run")}
    return (f"paper claims: {line(counts['paper'])}; suite extensions (robustness {sum(counts['robustness'].values())}, "
            f"mechanism {sum(counts['mechanism'].values())}): {line(extension)}")
