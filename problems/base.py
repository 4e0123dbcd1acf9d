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


@dataclass(frozen=True)
class Claim:
    """A claim of a paper that the suite checks against a run's rows."""

    key: str
    paper: str       # which paper and where
    statement: str
    paper_value: str
    rule: str        # when the suite's value counts as reproducing it
    check: Callable[[pd.DataFrame], tuple[str, bool] | None]  # None: no rows for it in this run
    #: where the suite does not reproduce the claim: the cause it has measured (shown with a "no")
    cause: Callable[[], str] | None = None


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
