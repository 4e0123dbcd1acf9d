"""The interface every paper problem implements, and the records it hands to the harness.

A problem is a :class:`Problem` object registered under the entry-point group
``ocsuite.problems``. The required members say what the problem is and how a case of it
is built and checked; the optional hooks default to nothing, so a new problem writes
only what it has. Problems know nothing about backends: a formulation names the
formulation kinds it is, and any backend of a matching kind can solve it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, ClassVar

from ocsuite.problems.formulation import SampledTrajectory, Verification
from ocsuite.problems.instances import Instance

if TYPE_CHECKING:
    import pandas as pd


#: What a claims-table row asks. ``paper``: the paper's sentence on the paper's case, as
#: close to its wording as the text allows. ``robustness``: the same claim over perturbed
#: draws, other steps or other points (the suite's question, not the paper's).
#: ``mechanism``: an ablation asking whether the stated cause produces the effect.
SCOPES = ("paper", "robustness", "mechanism")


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
    scope: str = "paper"  # one of SCOPES
    sensitivity: Callable[[pd.DataFrame], list[Sensitivity]] | None = None

    def __post_init__(self) -> None:
        if self.scope not in SCOPES:
            raise ValueError(f"claim {self.key}: scope: expected one of {', '.join(SCOPES)}, got {self.scope!r}")


class Problem:
    """One paper problem. Subclasses set the class attributes and implement the methods
    above the line; the hooks below it are optional."""

    name: ClassVar[str]
    #: bumped when the model, a formulation or the verification changes (rows carry a hash of it)
    formulation_version: ClassVar[int]
    #: what the smoothers receive: "point-to-point", "path" or "none"
    motion_kind: ClassVar[str]
    #: JSON schema of the problem's instance file
    schema: ClassVar[dict]
    #: bundled instance files, paths relative to ``package_dir``
    instance_files: ClassVar[tuple[str, ...]] = ()
    #: the folder of the paper package (bundled instance files, known limitations)
    package_dir: ClassVar[Path]
    #: "answer": the smoother shapes the solver's answer; "reference": it shapes the
    #: reference the answer must follow, before the solve (``reference_motion``)
    smooths: ClassVar[str] = "answer"
    #: the paper, as the report names it
    paper: ClassVar[str] = ""
    #: the bundled instance a quick conformance check solves (default: the first one)
    smoke_instance: ClassVar[str | None] = None

    def expand(self, doc: dict, source: str) -> list[Instance]:
        """The concrete instances of a validated instance file."""
        raise NotImplementedError

    def formulations(self, instance: Instance) -> tuple[str, ...]:
        raise NotImplementedError

    def formulation_kinds(self, formulation: str) -> frozenset[str]:
        """The formulation kinds (``nlp``, ``qp``, ...) a formulation is; backends match on them."""
        raise NotImplementedError

    def formulation_key(self, instance: Instance, formulation: str) -> str:
        """Equal keys share one built solver (a parametric formulation serves many instances)."""
        raise NotImplementedError

    def objective_sense(self, instance: Instance) -> str:
        """``min`` or ``max``: which objective is better."""
        raise NotImplementedError

    def build(self, instance: Instance, formulation: str) -> Any:
        """The formulation handed to a backend (see :mod:`ocsuite.problems.formulation`)."""
        raise NotImplementedError

    def data(self, instance: Instance, formulation: str, reference: SampledTrajectory | None = None) -> Any:
        """What one solve of the built formulation takes for this instance."""
        raise NotImplementedError

    def verify(self, instance: Instance, formulation: str, x, data: Any = None) -> Verification:
        """The problem's own check of an answer, by its model (never the solver's word)."""
        raise NotImplementedError

    # -- optional hooks -------------------------------------------------------------------------
    def motion(self, instance: Instance, formulation: str, x) -> Any | None:
        """The motion a smoother turns the answer into (None: nothing to smooth)."""
        return None

    def score_motion(self, instance: Instance, formulation: str, x, trajectory: SampledTrajectory) -> dict:
        return {}

    def reference_motion(self, instance: Instance) -> Any | None:
        """With ``smooths = "reference"``: the reference to shape (None: nothing to shape)."""
        return None

    def derive(self, frame: pd.DataFrame) -> pd.DataFrame:
        """Columns that compare rows with each other, added to the results table."""
        return frame

    def report_blocks(self, frame: pd.DataFrame) -> list:
        """The problem's own report tables (:mod:`ocsuite.benchmarks.document` blocks)."""
        return []

    def figures(self, frame: pd.DataFrame, run_dir: Path, out_dir: Path) -> list[tuple[str, Path]]:
        """The paper's figures drawn from a run: (title, PNG path) pairs."""
        return []

    def claims(self) -> list[Claim]:
        """The paper's claims this problem checks."""
        return []

    def known_limitations_file(self) -> Path | None:
        """A TOML file of known causes of failed rows (see :mod:`ocsuite.benchmarks.limitations`)."""
        path = self.package_dir / "known_limitations.toml"
        return path if path.is_file() else None

    def configuration_file(self) -> Path | None:
        """A TOML file naming every value of the paper's configuration that the instance
        files use: printed by the paper, or a documented choice (see
        :mod:`ocsuite.problems.configuration`)."""
        path = self.package_dir / "configuration.toml"
        return path if path.is_file() else None
