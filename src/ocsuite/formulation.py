"""What a problem hands to a backend or a smoother: formulations by kind, their data, motions.

A formulation is built once per ``key`` and reused across instances; the numbers
that change from one instance to the next travel separately as ``NLPData``.

The contract of each kind, checked by :func:`check_formulation` when the harness builds a
formulation (a formulation that breaks it is refused, the row says which rule):

- ``nlp``: ``x`` and ``p`` are CasADi symbols (``p`` too when the formulation has no
  parameter: ``casadi.SX.sym("p", 0)``); ``lbx``/``ubx`` have ``x.numel()`` entries,
  ``lbg``/``ubg`` have ``g.numel()``; lower bounds are at most the upper ones. A row with
  ``lbg == ubg`` is an equality (fatrop reads its ``equality`` flags from them).
- ``ocp``: an ``nlp`` ordered stage by stage, ``x = (x_0, u_0, x_1, u_1, ..., x_N)`` and
  ``g`` = stage 0's rows, then stage 1's, ...; a stage's rows are its gap constraints
  followed by its path constraints. Two rules are checked on the constraint Jacobian:
  *stage order* (the last variable each row involves never goes back) and *explicit gaps*
  (an equality row that brings in a new variable is a gap ``x_{k+1} - F(x_k, u_k)``: its
  coefficient on that variable is the constant +1 or -1, never an implicit
  ``F(x_k, u_k, x_{k+1}) = 0``).
- ``qp``: ``P`` square of the size of ``q``, and each of ``G``/``h``, ``A``/``b`` given together.
- ``nlp-sequence``: its ``nlp`` keeps the ``nlp`` contract.
- every kind with ``solver_options``: a dict of dicts (options key -> that solver's options).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Optional, Protocol, Union

import numpy as np

#: every formulation kind, once: a problem's formulations are of these kinds, a backend accepts some
FORMULATION_KINDS = frozenset({"nlp", "nlp-sequence", "ocp", "qp", "least-squares", "lp-batch", "control"})


@dataclass(frozen=True)
class NLP:
    """min f(x, p) s.t. lbg <= g(x, p) <= ubg, lbx <= x <= ubx, with CasADi symbols.

    ``kind`` is ``nlp``, or ``ocp`` when x and g are ordered stage by stage as an optimal
    control problem (x_0, u_0, x_1, ...; each stage's gap constraints
    x_{k+1} - f(x_k, u_k) = 0 followed by its path constraints), which structure-exploiting
    solvers such as fatrop and hpipm need.

    ``solver_options``: options that this formulation needs from particular solvers, keyed
    by a backend family's options key (``Backend.options_key``: ``"ipopt"``, ``"fatrop"``,
    ``"sqpmethod"``, ``"slsqp"``, ...), each a dict of that solver's options. They hold for
    every settings profile and are merged over the profile's options when the backend
    builds its solver (the formulation's win; nested dicts such as ``qpsol_options`` are
    merged key by key: ``Backend.options_for``). A profile's tolerances and iteration
    budgets stay the family's: they are what the profile is judged at. Example, the
    barrier update that the slider-planning transcription is solved with::

        NLP(..., kind="ocp", solver_options={"fatrop": {"fatrop.mu_linear_decrease_factor": 0.1}})
    """

    key: str
    x: Any
    p: Any
    f: Any
    g: Any
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    kind: str = "nlp"
    solver_options: dict[str, dict[str, Any]] = field(default_factory=dict)


@dataclass(frozen=True)
class NLPData:
    """Parameter values and initial guess for one instance of an :class:`NLP`;
    ``lbx``/``ubx`` replace the formulation's bounds when given."""

    p: np.ndarray
    x0: np.ndarray
    lbx: np.ndarray | None = None
    ubx: np.ndarray | None = None


@dataclass(frozen=True)
class NLPSequence:
    """A chain of solves of one :class:`NLP` (kind ``nlp-sequence``): step k's data
    depends on the answers of the steps before it (warm starts, rate limits)."""

    key: str
    nlp: NLP
    kind: str = field(default="nlp-sequence", init=False)


@dataclass(frozen=True)
class SequenceData:
    """``step(k, answers)`` gives step k's :class:`NLPData` from the answers of steps < k."""

    count: int
    step: Callable[[int, list], NLPData]


@dataclass(frozen=True)
class QP:
    """min 1/2 x^T P x + q^T x s.t. G x <= h, A x = b, lb <= x <= ub (qpsolvers' convention,
    dense arrays; None where absent). ``least_squares = (M, y)`` when the QP is the bounded
    least-squares problem min |M x - y|^2 / 2 (then P = M^T M, q = -M^T y).
    ``solver_options``: as :class:`NLP`'s."""

    key: str
    P: np.ndarray
    q: np.ndarray
    G: np.ndarray | None = None
    h: np.ndarray | None = None
    A: np.ndarray | None = None
    b: np.ndarray | None = None
    lb: np.ndarray | None = None
    ub: np.ndarray | None = None
    least_squares: tuple | None = None
    kind: str = field(default="qp", init=False)
    solver_options: dict[str, dict[str, Any]] = field(default_factory=dict)


@dataclass(frozen=True)
class LPBatch:
    """Independent LPs min c^T x s.t. A_ub x <= b_ub, A_eq x = b_eq, bounds (kind ``lp-batch``);
    each entry of ``problems`` is a dict with those keys (scipy.optimize.linprog's names);
    ``solver_options``: as :class:`NLP`'s."""

    key: str
    problems: list
    kind: str = field(default="lp-batch", init=False)
    solver_options: dict[str, dict[str, Any]] = field(default_factory=dict)


@dataclass(frozen=True)
class PointToPoint:
    """A rest-to-rest joint motion for a smoother: start, goal and per-joint limits."""

    start: np.ndarray
    goal: np.ndarray
    max_velocity: np.ndarray
    max_acceleration: np.ndarray
    max_jerk: np.ndarray
    sample_rate_hz: float
    kind: str = field(default="point-to-point", init=False)


@dataclass(frozen=True)
class PathMotion:
    """Waypoints (N, dof) reached at ``times`` (the time law), with per-joint limits."""

    waypoints: np.ndarray
    times: np.ndarray
    max_velocity: np.ndarray
    max_acceleration: np.ndarray
    max_jerk: np.ndarray
    sample_rate_hz: float
    kind: str = field(default="path", init=False)


@dataclass(frozen=True)
class SampledTrajectory:
    """A smoothed motion sampled at ``t`` (s): positions, velocities, accelerations (N, dof)."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0


@dataclass(frozen=True)
class Verification:
    """A problem's own check of an answer: ``metrics`` become ``metric_<name>`` columns;
    ``artifacts`` (arrays) are stored beside the row for figures."""

    verified: bool
    objective: float
    primal_residual: float
    metrics: dict
    artifacts: dict = field(default_factory=dict)


class ControlFormulation(Protocol):
    """A closed loop (kind ``control``) that a paper's own controllers run; its dataclass
    lives in the paper package (for example ``ocsuite.problems.friction.impulse_scheduling``)."""

    key: str
    kind: str


#: What ``Problem.build`` returns.
Formulation = Union[NLP, NLPSequence, QP, LPBatch, ControlFormulation]
#: What ``Problem.data`` returns: an NLP's parameter values and start point, a sequence's
#: steps, or what a kind without per-instance numbers needs (None for a fully built QP).
FormulationData = Optional[Union[NLPData, SequenceData, np.ndarray, dict]]


def formulation_size(formulation: Any) -> dict[str, int | None]:
    """How large a built formulation is: its variables, constraints and the nonzeros of its
    constraint Jacobian (an NLP: from the CasADi sparsity; a QP: of G and A; a sequence:
    one step's NLP; None where a kind has no such count)."""
    nlp = formulation.nlp if isinstance(formulation, NLPSequence) else formulation
    if isinstance(nlp, NLP):
        import casadi

        return {"variables": int(nlp.x.numel()), "constraints": int(nlp.g.numel()),
                "nonzeros": int(casadi.jacobian_sparsity(nlp.g, nlp.x).nnz())}
    if isinstance(nlp, QP):
        rows = [m for m in (nlp.G, nlp.A) if m is not None]
        return {"variables": int(len(np.atleast_1d(nlp.q))), "constraints": int(sum(np.shape(m)[0] for m in rows)),
                "nonzeros": int(sum(np.count_nonzero(m) for m in rows))}
    return {"variables": None, "constraints": None, "nonzeros": None}


class FormulationError(ValueError):
    """A formulation breaks the contract of its kind; ``str(err)`` names the rule."""


def check_formulation(formulation: Any, kinds: frozenset[str] | None = None) -> None:
    """Raise :class:`FormulationError` naming the rule a built formulation breaks (see the
    module's docstring); ``kinds`` are the kinds its problem declares for it."""
    kind = getattr(formulation, "kind", None)
    if kind not in FORMULATION_KINDS:
        raise FormulationError(f"formulation kind: expected one of {', '.join(sorted(FORMULATION_KINDS))}, got {kind!r}")
    if kinds is not None and kind not in kinds:
        raise FormulationError(f"formulation kind: built a {kind!r} formulation, but the problem declares {sorted(kinds)}")
    if isinstance(formulation, NLPSequence):
        _check_nlp(formulation.nlp)
    elif isinstance(formulation, NLP):
        _check_nlp(formulation)
        if kind == "ocp":
            _check_stages(formulation)
    elif isinstance(formulation, QP):
        n = len(np.atleast_1d(formulation.q))
        if np.shape(formulation.P) != (n, n):
            raise FormulationError(f"qp: P has shape {np.shape(formulation.P)}, expected ({n}, {n}) for q of size {n}")
        for a, b in (("G", "h"), ("A", "b")):
            if (getattr(formulation, a) is None) != (getattr(formulation, b) is None):
                raise FormulationError(f"qp: {a} and {b} are given together or not at all")
    declared = getattr(formulation.nlp if isinstance(formulation, NLPSequence) else formulation, "solver_options", {})
    if not isinstance(declared, dict) or not all(isinstance(k, str) and isinstance(v, dict) for k, v in declared.items()):
        raise FormulationError("solver_options: expected a dict of options key -> dict of that solver's options, "
                               f"got {declared!r:.80}")


def _check_nlp(nlp: NLP) -> None:
    import casadi

    for name in ("x", "p"):
        value = getattr(nlp, name)
        if not isinstance(value, (casadi.SX, casadi.MX)) or not value.is_valid_input():
            raise FormulationError(f"nlp: {name} must be a CasADi symbol (SX or MX; casadi.SX.sym('p', 0) when there is "
                                   f"no parameter), got {type(value).__name__}")
    sizes = {"lbx": nlp.x.numel(), "ubx": nlp.x.numel(), "lbg": nlp.g.numel(), "ubg": nlp.g.numel()}
    for name, size in sizes.items():
        if np.size(getattr(nlp, name)) != size:
            raise FormulationError(f"nlp: {name} has {np.size(getattr(nlp, name))} entries, expected {size}")
    for low, high in (("lbx", "ubx"), ("lbg", "ubg")):
        bad = np.flatnonzero(np.asarray(getattr(nlp, low), float) > np.asarray(getattr(nlp, high), float))
        if bad.size:
            raise FormulationError(f"nlp: {low} > {high} at entry {int(bad[0])}")


def _check_stages(nlp: NLP) -> None:
    import casadi

    jacobian = casadi.jacobian(nlp.g, nlp.x)
    pattern = jacobian.sparsity()
    rows, cols = pattern.get_triplet()
    last = np.full(nlp.g.numel(), -1)
    np.maximum.at(last, np.asarray(rows, int), np.asarray(cols, int))
    equality = np.asarray(nlp.lbg, float) == np.asarray(nlp.ubg, float)
    # a gap block: consecutive equality rows each bringing in a new variable (x_{k+1});
    # the rows after block b belong to stage k (x_k, u_k) or later, never only to earlier stages
    frontier, stage_start, block_start, in_block = -1, 0, 0, False
    introducing = []
    for row, column in enumerate(last):
        if column < 0:
            continue
        if column > frontier:
            if not equality[row]:
                raise FormulationError(f"ocp: stage order: constraint {row}, an inequality, involves variable {int(column)} "
                                       "before the gap constraints that bring it in (a stage's gaps come before its path "
                                       "constraints, stage by stage)")
            if not in_block:
                stage_start, block_start, in_block = block_start, frontier + 1, True
            introducing.append((row, int(column)))
            frontier = column
            continue
        in_block = False
        if column < stage_start:
            raise FormulationError(f"ocp: stage order: constraint {row} involves only variables before {stage_start}, of a "
                                   "stage whose constraints came earlier (order x and g stage by stage)")
    if not introducing:
        return
    f = casadi.Function("jacobian", [nlp.x, nlp.p], [jacobian])
    rng = np.random.default_rng(0)
    lbx, ubx = np.asarray(nlp.lbx, float), np.asarray(nlp.ubx, float)
    points = [np.clip(rng.uniform(-1.0, 1.0, nlp.x.numel()), lbx, ubx) for _ in range(2)]
    p = np.zeros(nlp.p.numel())
    values = [f(point, p) for point in points]
    for row, column in introducing:
        coefficients = [float(v[row, column]) for v in values]
        if not all(abs(abs(c) - 1.0) <= 1e-12 for c in coefficients) or coefficients[0] != coefficients[1]:
            raise FormulationError(f"ocp: explicit gaps: constraint {row} brings in variable {column} with the coefficient "
                                   f"{coefficients[0]:.3g}; a gap is x_{{k+1}} - F(x_k, u_k) (coefficient +1 or -1 on x_{{k+1}})")
