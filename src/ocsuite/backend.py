"""The backend interface: the uniform signature, the settings profiles, the result a
backend hands back, and the smoother interface. Backend families (``ocsuite.solvers``, a
paper's controllers, a plugin's module) import this module and nothing above it.

A backend accepts formulation kinds, never a paper problem. ``build`` is called once
per solver group (formulation and settings profile); the returned solver's ``solve``
is then called for every case of the group, in plan order.

Settings profiles: each backend family (a module) keeps one table, ``PROFILES``, that
maps every profile to the options of each of its solvers and to the verification
tolerance the profile is judged at (a factor on the instance file's tolerances), as
qpbenchmark pairs its solver settings with a tolerance. A profile holds what a profile
means (tolerances, iteration budgets, quiet output); options that one problem's
formulation needs (a convexification of its indefinite Hessian, a barrier update tuned on
it) are declared by the formulation (``solver_options``) and merged over the profile's
(:meth:`Backend.options_for`).

Time limits: ``build`` gets the wall time one solve may take; each family maps it onto its
solvers' own limits in one table beside its ``PROFILES`` (``TIME_LIMIT_OPTIONS``), and a
solve that stops there says ``time_limit``. A solver without a limit of its own is left to
the worker's hard timeout.
"""

from __future__ import annotations

import abc
import importlib.util
import inspect
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, Protocol, get_args

import numpy as np

from ocsuite.formulation import FORMULATION_KINDS

if TYPE_CHECKING:
    from ocsuite.formulation import SampledTrajectory

#: A row's status. ``optimal``/``feasible``: the backend's word that it solved the case
#: (the problem's own check decides ``success``); ``time_limit``: the solver stopped itself
#: at the case's time limit; ``timeout``: the worker was stopped at it; ``skipped``: the
#: case did not run (the backend declined the formulation, :meth:`Backend.skip`; the
#: problem lists it as a known timeout; or there is nothing to smooth).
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
    iteration, so that the solver the timed repeats use is never touched.

    A solver whose mapping onto :class:`SolveResult` costs time next to its solve (reading
    CasADi's ``stats()``, converting the answer) may split ``solve`` into ``call(data)``,
    the library's call alone, whose return value it hands to ``result(raw)``, the mapping.
    The worker then times ``call`` only, as a user calling the library directly would time
    it (``solve(data)`` stays ``result(call(data))`` for every other caller)."""

    def solve(self, data: Any) -> SolveResult: ...


def merge_options(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``over`` merged over it, recursively where both values are dicts (a
    problem that adds one ``qpsol_options`` entry keeps the family's others).

    >>> merge_options({"tol": 1e-8, "qpsol_options": {"printLevel": "none"}},
    ...               {"qpsol_options": {"enableRegularisation": True}})
    {'tol': 1e-08, 'qpsol_options': {'printLevel': 'none', 'enableRegularisation': True}}
    """
    merged = dict(base)
    for key, value in over.items():
        merged[key] = (merge_options(merged[key], value) if isinstance(value, dict) and isinstance(merged.get(key), dict)
                       else value)
    return merged


def declared_options(formulation: Any, options_key: str) -> dict[str, Any]:
    """The options a formulation declares for one solver (its ``solver_options`` entry under
    ``options_key``; a sequence's come from its NLP); empty where it declares none."""
    inner = getattr(formulation, "nlp", None) if getattr(formulation, "kind", None) == "nlp-sequence" else None
    declared = getattr(inner if inner is not None else formulation, "solver_options", None) or {}
    return dict(declared.get(options_key, {}))


def variable_count(formulation: Any) -> int | None:
    """The number of variables one solve of a formulation has: an NLP's ``x``, a sequence
    step's, a QP's ``q``; None for a kind without one (a control loop, a batch of LPs)."""
    if getattr(formulation, "kind", None) == "nlp-sequence":
        formulation = formulation.nlp
    x = getattr(formulation, "x", None)
    if x is not None and hasattr(x, "numel"):
        return int(x.numel())
    q = getattr(formulation, "q", None)
    return int(np.size(q)) if q is not None else None


def takes_time_limit(method: Any) -> bool:
    """Whether a backend's ``build`` (or ``build_nlp``) takes ``time_limit_s``: one written
    before the argument existed is still built, without a time limit (the worker's hard
    timeout still stops it)."""
    try:
        parameters = inspect.signature(method).parameters
    except (TypeError, ValueError):
        return False
    return "time_limit_s" in parameters or any(p.kind is p.VAR_KEYWORD for p in parameters.values())


class Backend(abc.ABC):
    """Base class of a solver backend. A subclass must set :attr:`name` and :attr:`kinds`
    and implement :meth:`build`; registration refuses one that does not, naming the member
    (:func:`check_backend_members`). Everything else has a default.

    Example, a backend of one solver with a settings table::

        class MySolver(Backend):
            name, kinds, packages = "my-solver", ("qp",), ("my_solver",)
            profiles = {"default": Profile({"my-solver": {}}),
                        "high_accuracy": Profile({"my-solver": {"eps": 1e-10}}, tolerance_scale=0.1)}
            options_key = "my-solver"

            def build(self, formulation, settings, time_limit_s=None):
                return MyBuiltSolver(formulation, self.options_for(formulation, settings), time_limit_s)
    """

    name: str = ""
    """The backend's name in rows, suites and on the command line (``casadi-ipopt``)."""
    kinds: tuple[str, ...] = ()
    """The formulation kinds it accepts (some of :data:`ocsuite.formulation.FORMULATION_KINDS`);
    the planner pairs it with every formulation of one of them."""
    packages: tuple[str, ...] = ()
    """The importable modules it needs; :meth:`available` is False while one is missing."""
    profiles: dict[str, Profile] = {}
    """The family's settings table: profile name -> :class:`Profile` (empty: no options, and
    every profile is judged at the instance file's tolerances)."""
    options_key: str = ""
    """This backend's key in each profile's ``options`` (and in a formulation's
    ``solver_options``): backends of one family share a table and differ in their key."""
    warm_start: bool = False
    """Whether a built solver carries state from one ``solve`` to the next (a hot-started
    active set): the worker then solves each case once, untimed, before its timed repeats,
    so that every timed repeat starts from the state that the case's own solve leaves. A
    cold backend's solves are independent of each other."""
    colour: str = ""
    """The backend's colour in every figure (an entry of :data:`ocsuite.plotting.PALETTE`);
    empty: one of the palette's spare entries, by a hash of the name."""

    def available(self) -> bool:
        """Whether every module of :attr:`packages` can be imported here (found, not imported).

        Returns:
            False makes every case of the backend an ``unavailable`` row, and ``ocsuite list``
            prints :meth:`install_hint`.
        """
        return all(importlib.util.find_spec(p) is not None for p in self.packages)

    def install_hint(self) -> str:
        """How to install the backend where it is not installed.

        Returns:
            A command such as ``"pip install my_solver"``; "" where nothing is missing or the
            way is unknown.
        """
        missing = [p for p in self.packages if importlib.util.find_spec(p) is None]
        return f"pip install {' '.join(missing)}" if missing else ""

    def options(self, settings: str) -> dict[str, Any]:
        """The solver options of a settings profile, from the family's table.

        Args:
            settings: a profile name (:data:`SETTINGS`).

        Returns:
            A copy of ``profiles[settings].options[options_key]``; empty for a profile the
            table lacks, or a backend without a table (a test plugin). A formulation's own
            options come on top of these: :meth:`options_for`.

        Example: ``registry.get_backend("casadi-ipopt").options("high_accuracy")["ipopt.tol"]``
        is ``1e-11``.
        """
        profile = self.profiles.get(settings)
        return dict(profile.options[self.options_key]) if profile is not None else {}

    def options_for(self, formulation: Any, settings: str) -> dict[str, Any]:
        """The options the solver gets for one built formulation under a profile.

        Args:
            formulation: what the problem built (its ``solver_options`` may hold options
                under :attr:`options_key`: see :class:`ocsuite.formulation.NLP`).
            settings: a profile name.

        Returns:
            :meth:`options` with the formulation's declared options merged over them (the
            formulation's win; nested dicts are merged, :func:`merge_options`).
        """
        return merge_options(self.options(settings), declared_options(formulation, self.options_key))

    def tolerance_scale(self, settings: str) -> float:
        """The factor on the instance file's verification tolerances for a profile.

        Args:
            settings: a profile name.

        Returns:
            ``profiles[settings].tolerance_scale``; 1.0 for a profile the table lacks. A
            row is judged at the instance's tolerances times this (``1e-3``: a thousand
            times tighter than the file's).
        """
        profile = self.profiles.get(settings)
        return profile.tolerance_scale if profile is not None else 1.0

    def skip(self, formulation: Any) -> str | None:  # noqa: ARG002 (the default declines nothing)
        """Whether the backend declines a built formulation, and why.

        Called by the worker after the formulation is built and before :meth:`build`: a
        reason makes every repeat of the case a ``skipped`` row with the reason as its
        message, no solver is built and the run goes on.

        Args:
            formulation: what the problem built, of one of :attr:`kinds`.

        Returns:
            None to solve it (the default), or one line saying why not, such as
            ``"casadi-sqpmethod: 6474 variables, above the 1000 a dense method is run on
            (its max_variables)"`` (:class:`NLPBackend` declines by ``max_variables``).
        """
        return None

    @abc.abstractmethod
    def build(self, formulation: Any, settings: str, time_limit_s: float | None = None) -> BuiltSolver:
        """A solver for one built formulation under a settings profile.

        Called once per solver group (formulation and profile); the returned solver's
        ``solve(data)`` is then called once per case of the group, in plan order.

        Args:
            formulation: what the problem built, of one of :attr:`kinds`.
            settings: a profile name; the options are :meth:`options_for`.
            time_limit_s: the wall time one ``solve`` may take, in seconds (None: no
                limit). A solver with a time limit of its own gets it (the family maps it
                in one table, beside its ``PROFILES``), and a solve that stops at it says
                ``time_limit``; a solver without one ignores it and is stopped by the
                worker's hard timeout (status ``timeout``).

        Returns:
            A :class:`BuiltSolver`.
        """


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
    """An NLP solver; it also runs ``nlp-sequence`` formulations, one solve per step.

    ``max_variables``: a dense method (one that factors n x n matrices every iteration)
    sets it, and :meth:`skip` declines an NLP with more variables (a sequence by the size
    of one step)."""

    kinds = ("nlp", "nlp-sequence")
    max_variables: int | None = None

    def skip(self, formulation: Any) -> str | None:
        count = variable_count(formulation)
        if self.max_variables is not None and count is not None and count > self.max_variables:
            return (f"{self.name}: {count} variables, above the {self.max_variables} a dense method is run on "
                    "(its max_variables)")
        return None

    @abc.abstractmethod
    def build_nlp(self, nlp: Any, settings: str, time_limit_s: float | None = None) -> BuiltSolver:
        """A solver for one :class:`~ocsuite.formulation.NLP` (arguments as :meth:`build`)."""

    def build(self, formulation: Any, settings: str, time_limit_s: float | None = None) -> BuiltSolver:
        """A solver for an NLP, or for a sequence (:class:`SequenceSolver`); for a sequence
        the time limit is the whole sequence's: each step's solver gets half of it, and no
        step starts after the other half has passed."""
        if formulation.kind == "nlp-sequence":
            half = None if time_limit_s is None else time_limit_s / 2
            return SequenceSolver(self._build_nlp(formulation.nlp, settings, half), half)
        return self._build_nlp(formulation, settings, time_limit_s)

    def _build_nlp(self, nlp: Any, settings: str, time_limit_s: float | None) -> BuiltSolver:
        if time_limit_s is None or not takes_time_limit(self.build_nlp):
            return self.build_nlp(nlp, settings)
        return self.build_nlp(nlp, settings, time_limit_s=time_limit_s)


class SequenceSolver:
    """Solves the steps of a sequence in order; the answer is every step's x, stacked.

    A step that fails still hands its x (or, without a finite one, the previous answer)
    to the next step; the problem's verification counts the failed points. With
    ``time_limit_s``, no step starts once the sequence has run that long: the solve then
    says ``time_limit`` and has no answer.
    """

    def __init__(self, inner: BuiltSolver, time_limit_s: float | None = None):
        self.inner = inner
        self.time_limit_s = time_limit_s

    def solve(self, data: Any) -> SolveResult:
        answers: list[np.ndarray] = []
        statuses: list[str] = []
        iterations, backend_time = 0, 0.0
        first_text = ""
        started = time.perf_counter()
        for k in range(data.count):
            if self.time_limit_s is not None and time.perf_counter() - started >= self.time_limit_s:
                return SolveResult(x=None, status="time_limit", backend_status=f"{k}/{data.count} steps run",
                                   iterations=iterations, backend_time_s=backend_time,
                                   message=f"stopped at the time limit ({self.time_limit_s:.3g} s) after {k} of "
                                           f"{data.count} steps")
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
