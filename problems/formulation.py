"""What a problem hands to a backend or a smoother (DESIGN.md section 2).

A formulation is built once per ``key`` and reused across instances; the numbers
that change from one instance to the next travel separately as ``NLPData``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class NLP:
    """min f(x, p) s.t. lbg <= g(x, p) <= ubg, lbx <= x <= ubx, with CasADi symbols."""

    key: str
    x: Any
    p: Any
    f: Any
    g: Any
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    kind: str = field(default="nlp", init=False)


@dataclass(frozen=True)
class NLPData:
    """Parameter values and initial guess for one instance of an :class:`NLP`."""

    p: np.ndarray
    x0: np.ndarray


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
class SampledTrajectory:
    """A smoothed motion sampled at ``t`` (s): positions, velocities, accelerations (N, dof)."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0
