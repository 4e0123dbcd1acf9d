"""The claim record a paper package declares (``Problem.claims``), and the helpers it writes
its checks with.

A :class:`Claim` names where the paper makes it, states it, gives the printed value and
computes the suite's value from a run's rows (``check``); the harness judges every
registered claim on a run's rows and writes the claims table
(:mod:`ocsuite.benchmarks.reporting.claims`). Example::

    Claim(key="my-paper-fig3", paper="Author et al., Fig. 3", statement="the cone covers ...",
          paper_value="about 30 %", rule="within 5 points",
          check=lambda frame: (fmt(share(frame)), abs(share(frame) - 30) <= 5))
"""

from __future__ import annotations

from dataclasses import dataclass
from fnmatch import fnmatchcase
from typing import TYPE_CHECKING, Callable, Literal, get_args

if TYPE_CHECKING:
    import pandas as pd

#: What a claims-table row asks. ``paper``: the paper's sentence on the paper's case, as
#: close to its wording as the text allows. ``robustness``: the same claim over perturbed
#: draws, other steps or other points (the suite's question, not the paper's).
#: ``mechanism``: an ablation asking whether the stated cause produces the effect.
Scope = Literal["paper", "robustness", "mechanism"]
SCOPES: tuple[str, ...] = get_args(Scope)


@dataclass(frozen=True)
class Sensitivity:
    """A claim's verdict under one alternative of one choice the paper does not print
    (the suite's default is one of the alternatives, marked ``default``)."""

    choice: str         # what the paper leaves open, e.g. "when d1 is read"
    alternative: str    # this value of it, e.g. "one impulse period after the pulse"
    suite_value: str    # what the claim's check measures under it
    reproduced: bool | None  # None: the claim cannot be judged under it
    default: bool = False


@dataclass(frozen=True)
class Claim:
    """A claim of a paper that the suite checks against a run's rows.

    ``check(frame)`` returns (the suite's value as text, whether the rule holds), or None
    when the run has no rows for it. ``cause()`` is shown beside a "no": it says "cause"
    only when an experiment removed the cause in a model variant and the claim then held,
    otherwise what was measured and "cause not established". ``sensitivity(frame)`` lists
    the verdict under each alternative of each unprinted choice the verdict depends on
    (the claims' sensitivity table)."""

    key: str
    paper: str       # which paper and where
    statement: str
    paper_value: str
    rule: str        # when the suite's value counts as reproducing it
    check: Callable[[pd.DataFrame], tuple[str, bool] | None]  # None: no rows for it in this run
    cause: Callable[[], str] | None = None
    scope: Scope = "paper"
    sensitivity: Callable[[pd.DataFrame], list[Sensitivity]] | None = None

    def __post_init__(self) -> None:
        if self.scope not in SCOPES:
            raise ValueError(f"claim {self.key}: scope: expected one of {', '.join(SCOPES)}, got {self.scope!r}")



def rows_of(frame: pd.DataFrame, problem: str, instance: str, *, formulations: tuple[str, ...] = (),
          backend: str | None = None, smoother: str = "none", successful: bool = True) -> pd.DataFrame:
    """Rows of one problem whose instance matches the glob ``instance`` (successful ones by default).

    A successful row counts for a claim only if it passed the instance file's own
    tolerances (``tolerance_scale`` at most 1): a settings profile judged more loosely
    (the QP solvers' ``default``, at what their own defaults promise) ranks solvers, it
    does not support a paper's claim."""
    rows = frame[frame["problem"] == problem]
    rows = rows[rows["instance"].isin([name for name in rows["instance"].unique() if fnmatchcase(name, instance)])]
    if smoother is not None:
        rows = rows[rows["smoother"] == smoother]
    if formulations:
        rows = rows[rows["formulation"].isin(formulations)]
    if backend is not None:
        rows = rows[rows["backend"] == backend]
    if not successful:
        return rows
    rows = rows[rows["success"]]
    if "tolerance_scale" in rows:
        rows = rows[rows["tolerance_scale"].fillna(1.0) <= 1.0]
    return rows


def has_metrics(rows: pd.DataFrame, *metrics: str) -> bool:
    return len(rows) > 0 and all(f"metric_{m}" in rows and rows[f"metric_{m}"].notna().any() for m in metrics)


def fmt(value: float) -> str:
    return f"{value:.4g}"
