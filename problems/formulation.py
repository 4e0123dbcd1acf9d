"""What a problem hands to a backend or a smoother: formulations by kind, their data, motions.

A formulation is built once per ``key`` and reused across instances; the numbers
that change from one instance to the next travel separately as ``NLPData``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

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
    least-squares problem min |M x - y|^2 / 2 (then P = M^T M, q = -M^T y)."""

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


@dataclass(frozen=True)
class LPBatch:
    """Independent LPs min c^T x s.t. A_ub x <= b_ub, A_eq x = b_eq, bounds (kind ``lp-batch``);
    each entry of ``problems`` is a dict with those keys (scipy.optimize.linprog's names)."""

    key: str
    problems: list
    kind: str = field(default="lp-batch", init=False)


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
