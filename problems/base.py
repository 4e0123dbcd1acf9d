"""The interface every paper problem implements, and the records it hands to the harness.

A problem is a :class:`Problem` object registered under the entry-point group
``ocsuite.problems``. The required members say what the problem is and how a case of it
is built and checked; the optional hooks default to nothing, so a new problem writes
only what it has. Problems know nothing about backends: a formulation names the
formulation kinds it is, and any backend of a matching kind can solve it.
"""

from __future__ import annotations

import abc
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Literal, get_args

from ocsuite.claims import Claim
from ocsuite.formulation import Formulation, FormulationData, SampledTrajectory, Verification
from ocsuite.problems.instances import Instance

if TYPE_CHECKING:
    import pandas as pd

#: What a problem's answer hands the smoothers.
MotionKind = Literal["point-to-point", "path", "none"]
MOTION_KINDS: tuple[str, ...] = get_args(MotionKind)
#: Which objective is better.
Sense = Literal["min", "max"]

#: class attributes every problem sets, with what each must be
REQUIRED_ATTRIBUTES = {
    "name": (str, "a non-empty string (the problem's name in rows and on the command line)"),
    "formulation_version": (int, "an int, bumped when the model, a formulation or the verification changes"),
    "motion_kind": (str, f"one of {', '.join(MOTION_KINDS)}"),
    "schema": (dict, "the JSON schema of the problem's instance file (a dict)"),
    "package_dir": (Path, "a pathlib.Path: the folder of the bundled instance files"),
}


def check_problem_members(problem: "Problem") -> list[str]:
    """What a problem lacks, one line each naming the member (empty: it can be registered).
    Abstract methods are refused earlier, when the object is made."""
    out = []
    for member, (kind, expected) in REQUIRED_ATTRIBUTES.items():
        value = getattr(problem, member, None)
        if not isinstance(value, kind) or (kind is str and not value) or isinstance(value, bool):
            out.append(f"member {member}: expected {expected}, got {'nothing' if value is None else repr(value)[:60]}")
    if isinstance(getattr(problem, "motion_kind", None), str) and problem.motion_kind not in MOTION_KINDS:
        out.append(f"member motion_kind: expected one of {', '.join(MOTION_KINDS)}, got {problem.motion_kind!r}")
    if getattr(problem, "smooths", "answer") not in ("answer", "reference"):
        out.append(f"member smooths: expected 'answer' or 'reference', got {problem.smooths!r}")
    return out


class Problem(abc.ABC):
    """One paper problem. Subclasses set the class attributes and implement the abstract
    methods (above the line); the hooks below it are optional. Making an object of a
    subclass that lacks an abstract method fails (``TypeError`` naming it), and
    registration refuses one whose class attributes are missing or of the wrong type
    (:func:`check_problem_members`), in one line naming the entry point and the member.

    The contract a formulation keeps (the ``ocp`` stage layout, the explicit-gap rule,
    equality flags, ``p`` a CasADi symbol) is in :mod:`ocsuite.formulation` and checked
    when the harness builds it (:func:`ocsuite.formulation.check_formulation`); the
    verification tolerances are the instance file's ``tolerances`` table
    (:attr:`tolerances_key`), which a settings profile scales."""

    name: ClassVar[str]
    #: bumped when the model, a formulation or the verification changes (rows carry a hash of it)
    formulation_version: ClassVar[int]
    #: what the smoothers receive: "point-to-point", "path" or "none"
    motion_kind: ClassVar[MotionKind]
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

    #: the key of the instance file's table of verification tolerances (numbers a settings
    #: profile scales: ``high_accuracy`` judges at the file's values, a solver's ``default``
    #: at what its defaults promise); an instance without that table is refused at run time
    tolerances_key: ClassVar[str] = "tolerances"

    @abc.abstractmethod
    def expand(self, doc: dict, source: str) -> list[Instance]:
        """The concrete instances of a validated instance file.

        ``doc`` is the parsed TOML file (already checked against :attr:`schema`), ``source``
        how rows name the file. Each :class:`~ocsuite.problems.instances.Instance` carries
        the problem's name, a unique instance name and its data (with the
        :attr:`tolerances_key` table). Example: a grid file expands to one instance per
        point, ``Instance("my_problem", "grid/x=0.1", {...}, source)``."""

    @abc.abstractmethod
    def formulations(self, instance: Instance) -> tuple[str, ...]:
        """The names of the formulations an instance is solved as (``("transcription",)``)."""

    @abc.abstractmethod
    def formulation_kinds(self, formulation: str) -> frozenset[str]:
        """The formulation kinds a formulation is (some of
        :data:`ocsuite.formulation.FORMULATION_KINDS`: ``nlp``, ``ocp``, ``qp``, ...); a
        backend solves it when one of its ``kinds`` is among them. Example:
        ``frozenset({"ocp"})`` for a stage-ordered NLP."""

    @abc.abstractmethod
    def formulation_key(self, instance: Instance, formulation: str) -> str:
        """Equal keys share one built solver: a parametric formulation whose instances differ
        only in ``data`` returns the same key for all of them (``"eq10/n=36"``)."""

    @abc.abstractmethod
    def objective_sense(self, instance: Instance) -> Sense:
        """``"min"`` or ``"max"``: which objective is better (the report ranks by it)."""

    @abc.abstractmethod
    def build(self, instance: Instance, formulation: str) -> Formulation:
        """The formulation handed to a backend: one of the dataclasses of
        :mod:`ocsuite.formulation` (:class:`~ocsuite.formulation.NLP`, ``QP``, ...), whose
        ``kind`` is one of :meth:`formulation_kinds`. Built once per key; the harness checks
        it (:func:`ocsuite.formulation.check_formulation`) and refuses one that breaks the
        contract of its kind, naming the rule."""

    @abc.abstractmethod
    def data(self, instance: Instance, formulation: str, reference: SampledTrajectory | None = None) -> FormulationData:
        """What one solve of the built formulation takes for this instance (for an NLP its
        parameter values and start point, :class:`~ocsuite.formulation.NLPData`).
        ``reference`` is the smoothed reference when :attr:`smooths` is ``"reference"``."""

    @abc.abstractmethod
    def verify(self, instance: Instance, formulation: str, x, data: FormulationData | None = None) -> Verification:
        """The problem's own check of an answer ``x``, by its model, never the solver's word:
        :class:`~ocsuite.formulation.Verification` (verified at the instance's tolerances,
        the objective recomputed, the largest residual, metrics and artifacts). The
        instance's :attr:`tolerances_key` table is already scaled by the settings profile.
        A wrong answer must come back ``verified=False``."""

    # -- optional hooks -------------------------------------------------------------------------
    def size(self, instance: Instance) -> float | None:
        """The instance's size along the axis cost grows with (the path's points, the planning
        horizon, the matrix order), recorded in the rows' ``size`` column for the cost-against-
        size figures and slopes; None where the problem has no such axis."""
        return None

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
        """The problem's own report sections: :mod:`ocsuite.document` blocks (headings,
        paragraphs, tables) computed from the run's rows of this problem."""
        return []

    def figures(self, frame: pd.DataFrame, run_dir: Path, out_dir: Path) -> list[tuple[str, Path]]:
        """The paper's figures drawn from a run: (title, PNG path) pairs, written into
        ``out_dir`` (helpers in :mod:`ocsuite.plotting`; a row's arrays from
        :func:`ocsuite.plotting.load_artifacts`)."""
        return []

    def claims(self) -> list[Claim]:
        """The paper's claims this problem checks."""
        return []

    def known_limitations_file(self) -> Path | None:
        """A TOML file of known causes of failed rows (the format: ``docs/file-formats.md``)."""
        path = self.package_dir / "known_limitations.toml"
        return path if path.is_file() else None

    def known_timeouts_file(self) -> Path | None:
        """A TOML file of cases known to run out of time, which the harness skips (row status
        ``skipped``, message ``known timeout: ...``) instead of running; the format is in
        :mod:`ocsuite.benchmarks.running.known_timeouts`. Default: ``known_timeouts.toml``
        beside the instance files, where there is one."""
        path = self.package_dir / "known_timeouts.toml"
        return path if path.is_file() else None

    def configuration_file(self) -> Path | None:
        """A TOML file naming every value of the paper's configuration that the instance
        files use: printed by the paper, or a documented choice (see
        :mod:`ocsuite.problems.configuration`)."""
        path = self.package_dir / "configuration.toml"
        return path if path.is_file() else None
