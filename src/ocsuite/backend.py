"""The backend interface: the uniform signature, the settings profiles, the result a
backend hands back, and the smoother interface. Backend families (``ocsuite.solvers``, a
paper's controllers, a plugin's module) import this module and nothing above it.

A backend accepts formulation kinds, never a paper problem. ``build`` is called once
per solver group (formulation and settings profile); the returned solver's ``solve``
is then called for every case of the group, in plan order.

Settings profiles: each backend family (a module) keeps one table, ``PROFILES``, that
maps every profile to the options of each of its solvers and to the verification
tolerance the profile is judged at (a factor on the instance file's tolerances), as
qpbenchmark pairs its solver settings with a tolerance.
"""

from __future__ import annotations

import abc
import importlib.util
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, Protocol, get_args

import numpy as np

from ocsuite.formulation import FORMULATION_KINDS

if TYPE_CHECKING:
    from ocsuite.formulation import SampledTrajectory

#: A row's status. ``optimal``/``feasible``: the backend's word that it solved the case
#: (the problem's own check decides ``success``); ``time_limit``: the solver stopped itself
#: at the case's time limit; ``timeout``: the worker was stopped at it; ``skipped``: the
#: backend declined the formulation (:meth:`Backend.skip`) and the case did not run.
Status = Literal["optimal", "feasible", "infeasible", "max_iter", "time_limit", "timeout", "crashed",
                 "error", "unavailable", "skipped"]
STATUSES: tuple[str, ...] = get_args(Status)
SUCCESS_STATUSES = ("optimal", "feasible")  # a backend's word that it solved the case
#: A settings profile: the solvers' own defaults, or tight tolerances.
Settings = Literal["default", "high_accuracy"]
SETTINGS: tuple[str, ...] = get_args(Settings)


@dataclass(frozen=True)
class Profile:
    """One settings profile of a backend family.

    ``options`` maps a solver of the family (its options key) to the options handed to
    it; ``tolerance_scale`` multiplies every tolerance of the instance file when the
    answer is verified (the instance files give the ``default`` profile's tolerances).
    """

    options: dict[str, dict[str, Any]]
    tolerance_scale: float = 1.0


@dataclass
class SolveResult:
    """What one solve hands back: the answer (None where the solver has none), the status
    mapped onto :data:`Status`, the solver's own status text, its iteration count and its own
    time, and a message (a failure's whole text; the row keeps it)."""

    x: np.ndarray | None
    status: Status
    backend_status: str
    iterations: int | None = None
    backend_time_s: float | None = None
    message: str = ""


@dataclass
class Convergence:
    """One solve, iteration by iteration (iteration 0 is the start point, so a solve of n
    iterations has n + 1 entries): the iterate, the solver's objective, the primal
    infeasibility (largest violation of a bound or constraint), the dual infeasibility
    (inf-norm of the gradient of the Lagrangian at the iterate's multipliers) and the
    time since the solve began, less the time the recording itself took."""

    iterates: np.ndarray  # (entries, n): x at each iteration
    solver_objective: np.ndarray
    primal_infeasibility: np.ndarray
    dual_infeasibility: np.ndarray
    time_s: np.ndarray
    iterations: int | None  # the solve's own iteration count


class BuiltSolver(Protocol):
    """``solve`` maps the backend's answer onto a :class:`SolveResult`. A cold solver whose
    library keeps something from one solve to the next (OSQP's adapted rho) also has
    ``reset()``, which the worker calls, untimed, before each timed solve. A solver that
    can log its iterations also has ``record(data) -> Convergence | None``: an untimed
    solve of the case by a second, identically configured solver that logs each
    iteration, so that the solver the timed repeats use is never touched."""

    def solve(self, data: Any) -> SolveResult: ...


class Backend(abc.ABC):
    """Base class: ``name``, accepted ``kinds``, the Python packages it needs, and its
    family's settings table (``profiles``, keyed by profile, options under ``options_key``).
    A subclass must set ``name`` and ``kinds`` and implement :meth:`build`; registration
    refuses one that does not, naming the member (:func:`check_backend_members`).

    ``warm_start`` says whether a built solver carries state from one ``solve`` to the
    next (a hot-started active set): the worker then solves each case once, untimed,
    before its timed repeats, so that every timed repeat starts from the state that the
    case's own solve leaves. A cold backend's solves are independent of each other.
    """

    name: str = ""
    kinds: tuple[str, ...] = ()
    packages: tuple[str, ...] = ()
    profiles: dict[str, Profile] = {}
    options_key: str = ""
    warm_start: bool = False
    #: the backend's colour in every figure (an entry of :data:`ocsuite.plotting.PALETTE`);
    #: empty: one of the palette's spare entries, by a hash of the name
    colour: str = ""

    def available(self) -> bool:
        return all(importlib.util.find_spec(p) is not None for p in self.packages)

    def install_hint(self) -> str:
        """How to install the backend where it is not installed ("" where that is unknown)."""
        missing = [p for p in self.packages if importlib.util.find_spec(p) is None]
        return f"pip install {' '.join(missing)}" if missing else ""

    def options(self, settings: str) -> dict[str, Any]:
        """The solver options of a settings profile (from the family's table; none for a
        backend without a table, such as a test plugin)."""
        profile = self.profiles.get(settings)
        return dict(profile.options[self.options_key]) if profile is not None else {}

    def tolerance_scale(self, settings: str) -> float:
        """Factor on the instance file's verification tolerances for this profile."""
        profile = self.profiles.get(settings)
        return profile.tolerance_scale if profile is not None else 1.0

    @abc.abstractmethod
    def build(self, formulation: Any, settings: str) -> BuiltSolver:
        """A solver for one built formulation (one of ``kinds``) under a settings profile;
        its ``solve(data)`` is then called once per case of the group."""


def check_backend_members(backend: Backend) -> list[str]:
    """What a backend lacks, one line each (empty: it can be registered)."""
    out = []
    if not isinstance(getattr(backend, "name", None), str) or not backend.name:
        out.append("member name: expected a non-empty string")
    kinds = getattr(backend, "kinds", None)
    if not isinstance(kinds, tuple) or not kinds:
        out.append("member kinds: expected a non-empty tuple of formulation kinds")
    elif not set(kinds) <= FORMULATION_KINDS:
        out.append(f"member kinds: {sorted(set(kinds) - FORMULATION_KINDS)} not formulation kinds "
                   f"(expected some of {', '.join(sorted(FORMULATION_KINDS))})")
    return out


class NLPBackend(Backend):
    """An NLP solver; it also runs ``nlp-sequence`` formulations, one solve per step."""

    kinds = ("nlp", "nlp-sequence")

    @abc.abstractmethod
    def build_nlp(self, nlp: Any, settings: str) -> BuiltSolver:
        """A solver for one :class:`~ocsuite.formulation.NLP`."""

    def build(self, formulation: Any, settings: str) -> BuiltSolver:
        if formulation.kind == "nlp-sequence":
            return SequenceSolver(self.build_nlp(formulation.nlp, settings))
        return self.build_nlp(formulation, settings)


class SequenceSolver:
    """Solves the steps of a sequence in order; the answer is every step's x, stacked.

    A step that fails still hands its x (or, without a finite one, the previous answer)
    to the next step; the problem's verification counts the failed points.
    """

    def __init__(self, inner: BuiltSolver):
        self.inner = inner

    def solve(self, data: Any) -> SolveResult:
        answers: list[np.ndarray] = []
        statuses: list[str] = []
        iterations, backend_time = 0, 0.0
        first_text = ""
        for k in range(data.count):
            step = data.step(k, answers)
            result = self.inner.solve(step)
            x = result.x if result.x is not None and np.all(np.isfinite(result.x)) else None
            answers.append(x if x is not None else (answers[-1] if answers else np.asarray(step.x0, float)))
            statuses.append(result.status)
            if not first_text and result.status not in SUCCESS_STATUSES:
                first_text = result.message or result.backend_status
            iterations += result.iterations or 0
            backend_time = backend_time + result.backend_time_s if result.backend_time_s is not None else None
        bad = [(k, s) for k, s in enumerate(statuses) if s not in SUCCESS_STATUSES]
        if not bad:
            status = "optimal" if all(s == "optimal" for s in statuses) else "feasible"
        else:
            counts: dict[str, int] = {}
            for _, s in bad:
                counts[s] = counts.get(s, 0) + 1
            status = max(counts, key=counts.get)
        message = (f"{len(bad)}/{data.count} steps not solved (first: step {bad[0][0]}, {bad[0][1]}: {first_text})"
                   if bad else "")
        return SolveResult(
            x=np.concatenate(answers), status=status,
            backend_status=f"{data.count - len(bad)}/{data.count} steps solved",
            iterations=iterations, backend_time_s=backend_time, message=message,
        )


class Smoother(abc.ABC):
    """Turns a problem's motion (``point-to-point`` or ``path``) into a sampled trajectory;
    registered in ``SMOOTHERS`` lists under the entry-point group ``ocsuite.smoothers``."""

    name: str = ""
    kinds: tuple[str, ...] = ()
    packages: tuple[str, ...] = ()

    def available(self) -> bool:
        return all(importlib.util.find_spec(p) is not None for p in self.packages)

    @abc.abstractmethod
    def smooth(self, motion) -> SampledTrajectory | None:
        """The sampled trajectory of ``motion`` (None: nothing to smooth)."""
