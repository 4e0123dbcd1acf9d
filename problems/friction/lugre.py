"""A unit mass with LuGre friction (van Duin et al., eqs. 1-4) and the PID + impulse hybrid stage.

    dz/dt = v - |v| z / g(v)                                   (eq. 1)
    g(v) = (F_C + (F_s - F_C) exp(-(v / v_s)^2)) / sigma_0      (eq. 2)
    F = sigma_0 z + sigma_1(v) dz/dt + F_v v                    (eq. 3)
    sigma_1(v) = sigma_1 exp(-(v / v_d)^2)                      (eq. 4)
    m dv/dt = u - F,  dx/dt = v

The model has two time scales at rest (v = 0, the bristles linearised: m x'' + sigma_1 x'
+ sigma_0 x = 0 with the Fig. 7 table): a fast pole near -sigma_1/m = -12000 1/s and a
slow pre-sliding pole near -sigma_0/sigma_1 = -37.5 1/s, a time constant
sigma_1/sigma_0 = 26.7 ms. The slow pole is longer than the 10 ms impulse period: a pulse
has not settled when the next one is decided (one 1.5 ms pulse of height 3 has moved the
mass 1.24 times its final displacement 10 ms later), and the mass creeps back for about
0.2 s; ``REST_S`` = 1 s after a pulse it is at rest to 1e-20 rad/s. The model is
integrated with classical RK4 at a fixed substep (20 us by default, 25 substeps per
0.5 ms control sample), compiled with numba: the input is piecewise constant on the
control samples, so a fixed step that divides the sample never straddles a pulse edge;
the pulse displacements agree with scipy's Radau at tight tolerance to within 3e-6
relative for plastic widths (8e-6 for a 0.5 ms pulse, whose displacement is 30 times
smaller; the tests assert 1e-5). numba is chosen because the whole inner loop (plant
substeps and the PID) runs compiled while the impulse-level decisions, which solvers make at 100 Hz, stay
in Python; a compiled CasADi function would need a C compiler at run time for the same
speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

SAMPLE_PERIOD_S = 0.0005
SUBSTEPS = 25
REST_S = 1.0  # after a pulse: the slow pole's creep has decayed (see the module notes)


@dataclass(frozen=True)
class LuGreParams:
    """LuGre parameters (the Fig. 7 table) and the mass."""

    F_s: float = 2.0
    F_C: float = 1.0
    sigma_0: float = 4.5e5
    sigma_1: float = 12000.0
    F_v: float = 0.4
    v_s: float = 0.001
    v_d: float = 0.0004
    mass: float = 1.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"{f.name}: expected a finite number, got {value!r}")
            if f.name in ("F_v",):
                if value < 0:
                    raise ValueError(f"{f.name}: expected a non-negative value, got {value}")
            elif value <= 0:
                raise ValueError(f"{f.name}: expected a positive value, got {value}")
        if self.F_C > self.F_s:
            raise ValueError(f"F_C: expected Coulomb friction <= static friction F_s = {self.F_s}, got {self.F_C}")

    @classmethod
    def from_paper(cls) -> "LuGreParams":
        """F_s = 2, F_C = 1, sigma_0 = 4.5e5, sigma_1 = 12000, F_v = 0.4, v_s = 0.001,
        v_d = 0.0004 (Fig. 7), unit mass (Section 3.4)."""
        return cls()

    def as_array(self) -> np.ndarray:
        return np.array([self.F_s, self.F_C, self.sigma_0, self.sigma_1, self.F_v, self.v_s, self.v_d, self.mass])

    @property
    def elastic_limit(self) -> float:
        """F_s / sigma_0: the largest bristle deflection friction can hold (pre-sliding)."""
        return self.F_s / self.sigma_0








def _params(params: LuGreParams | None) -> LuGreParams:
    if params is None:
        return LuGreParams.from_paper()
    if not isinstance(params, LuGreParams):
        raise ValueError("params: expected a LuGreParams")
    return params


def simulate_inputs(inputs, params: LuGreParams | None = None, state=(0.0, 0.0, 0.0),
                    sample_period: float = SAMPLE_PERIOD_S, substeps: int = SUBSTEPS) -> np.ndarray:
    """States (x, v, z) at every sample boundary (N + 1, 3) for inputs held per sample."""
    inputs = np.ascontiguousarray(inputs, dtype=float)
    if inputs.ndim != 1 or not np.all(np.isfinite(inputs)):
        raise ValueError("inputs: expected a finite 1-D array of forces")
    if not sample_period > 0 or int(substeps) < 1:
        raise ValueError("sample_period: expected > 0 with substeps >= 1")
    from ocsuite.problems.friction.plant import simulate

    return simulate(inputs, np.asarray(state, dtype=float), float(sample_period), int(substeps), _params(params).as_array())


def simulate_inputs_radau(inputs, params: LuGreParams | None = None, state=(0.0, 0.0, 0.0),
                          sample_period: float = SAMPLE_PERIOD_S, rtol: float = 1e-10, atol: float = 1e-14) -> np.ndarray:
    """The same with scipy's implicit Radau at tight tolerance, restarted at every sample
    (the reference the fast integrator is checked against)."""
    from scipy.integrate import solve_ivp

    from ocsuite.problems.friction.plant import derivatives

    p = _params(params)

    def rhs(t, y, u):
        a, dz = derivatives(y[1], y[2], u, p.as_array())
        return [y[1], a, dz]

    out = [np.asarray(state, dtype=float)]
    for u in np.asarray(inputs, dtype=float):
        sol = solve_ivp(rhs, (0.0, sample_period), out[-1], args=(float(u),), method="Radau", rtol=rtol, atol=atol)
        out.append(sol.y[:, -1])
    return np.array(out)


def pulse_inputs(width_s: float, height: float, settle_s: float = REST_S, sample_period: float = SAMPLE_PERIOD_S) -> np.ndarray:
    pulse_samples = int(round(width_s / sample_period))
    total = pulse_samples + int(round(settle_s / sample_period))
    inputs = np.zeros(total)
    inputs[:pulse_samples] = height
    return inputs


def _pulse_states(width_s: float, height: float, params: LuGreParams | None, settle_s: float,
                  sample_period: float) -> np.ndarray:
    if not (math.isfinite(width_s) and width_s >= 0):
        raise ValueError(f"width_s: expected a non-negative pulse width, got {width_s}")
    if abs(width_s / sample_period - round(width_s / sample_period)) > 1e-9:
        raise ValueError(f"width_s: expected a multiple of the {sample_period:g} s control sample, got {width_s}")
    if not math.isfinite(height):
        raise ValueError("height: expected a finite force")
    return simulate_inputs(pulse_inputs(width_s, height, settle_s, sample_period), params, sample_period=sample_period)


def pulse_displacement(width_s: float, height: float, params: LuGreParams | None = None,
                       settle_s: float = REST_S, sample_period: float = SAMPLE_PERIOD_S) -> float:
    """Net displacement of the mass, from rest, for one rectangular pulse of the given width
    and height, ``settle_s`` after the pulse (input zero): by default at rest (Fig. 6)."""
    return float(_pulse_states(width_s, height, params, settle_s, sample_period)[-1, 0])


@dataclass(frozen=True)
class PulseResponse:
    """One pulse from rest: the largest displacement it reaches (``peak``), the displacement
    when the next pulse is decided, one impulse period after this one started (``seen``),
    and at rest (``rest``, ``REST_S`` after the pulse)."""

    peak: float
    seen: float
    rest: float

    @property
    def plastic(self) -> bool:
        """Section 3.1's "non elastic movement": the pulse keeps more than half of the
        largest displacement it reached; below that most of the motion is pre-sliding and
        springs back (Sec. 2.4, Fig. 5)."""
        return abs(self.rest) > 0.5 * abs(self.peak)


def pulse_response(width_s: float, height: float, period_s: float, params: LuGreParams | None = None,
                   sample_period: float = SAMPLE_PERIOD_S) -> PulseResponse:
    """The displacement table's entry for one width, both ways (see :class:`PulseResponse`)."""
    positions = _pulse_states(width_s, height, params, REST_S, sample_period)[:, 0]  # at t = k samples
    direction = 1.0 if height >= 0 else -1.0
    period = int(round(period_s / sample_period))
    return PulseResponse(peak=direction * float(np.max(direction * positions)),
                         seen=float(positions[min(period, len(positions) - 1)]), rest=float(positions[-1]))


def usable_widths(responses: list[PulseResponse]) -> np.ndarray:
    """Indices of the widths whose movement is plastic (:attr:`PulseResponse.plastic`)."""
    return np.flatnonzero([r.plastic for r in responses])
