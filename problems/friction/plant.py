"""The compiled LuGre plant (eqs. 1-4) and the PID + impulse hybrid stage (Fig. 3).

numba kernels behind :mod:`ocsuite.problems.friction.lugre`, which documents the model
and its integrator (classical RK4 at a fixed substep) and imports this module only where
it integrates, so that importing the model does not load numba. ``p`` is
:meth:`LuGreParams.as_array`: (F_s, F_C, sigma_0, sigma_1, F_v, v_s, v_d, m).
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def derivatives(v, z, u, p):
    g = (p[1] + (p[0] - p[1]) * math.exp(-(v / p[5]) ** 2)) / p[2]
    dz = v - abs(v) * z / g
    force = p[2] * z + p[3] * math.exp(-(v / p[6]) ** 2) * dz + p[4] * v
    return (u - force) / p[7], dz


@numba.njit(cache=True)
def advance(x, v, z, u, h, n, p):
    """n RK4 substeps of length h with a constant input u."""
    for _ in range(n):
        a1, z1 = derivatives(v, z, u, p)
        v2, q2 = v + 0.5 * h * a1, z + 0.5 * h * z1
        a2, z2 = derivatives(v2, q2, u, p)
        v3, q3 = v + 0.5 * h * a2, z + 0.5 * h * z2
        a3, z3 = derivatives(v3, q3, u, p)
        v4, q4 = v + h * a3, z + h * z3
        a4, z4 = derivatives(v4, q4, u, p)
        x += h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        z += h / 6.0 * (z1 + 2.0 * z2 + 2.0 * z3 + z4)
    return x, v, z


@numba.njit(cache=True)
def simulate(inputs, state, sample_period, substeps, p):
    out = np.empty((inputs.shape[0] + 1, 3))
    x, v, z = state[0], state[1], state[2]
    out[0, 0], out[0, 1], out[0, 2] = x, v, z
    h = sample_period / substeps
    for k in range(inputs.shape[0]):
        x, v, z = advance(x, v, z, inputs[k], h, substeps, p)
        out[k + 1, 0], out[k + 1, 1], out[k + 1, 2] = x, v, z
    return out


@numba.njit(cache=True)
def hybrid_period(state, pid, reference, pulse_force, pulse_samples, enabled, gains, samples,
                  sample_period, substeps, p):
    """One impulse period of the PID + impulse controller (Fig. 3) on the plant.

    ``state`` (x, v, z) and ``pid`` (integral, previous position) are updated in place.
    ``reference`` holds the set-point per sample of the period. The PID (gains kp, ki, kd,
    derivative on the measurement) runs every sample; the pulse ``pulse_force`` is added
    for the first ``pulse_samples`` samples. With ``enabled`` false the output is zero and
    the integrator holds. Returns (positions at the end of each sample, inputs)."""
    positions = np.empty(samples)
    inputs = np.empty(samples)
    h = sample_period / substeps
    x, v, z = state[0], state[1], state[2]
    for k in range(samples):
        error = reference[k] - x
        if enabled:
            pid[0] += error * sample_period
            u = gains[0] * error + gains[1] * pid[0] - gains[2] * (x - pid[1]) / sample_period
            if k < pulse_samples:
                u += pulse_force
        else:
            u = 0.0
        pid[1] = x
        x, v, z = advance(x, v, z, u, h, substeps, p)
        positions[k] = x
        inputs[k] = u
    state[0], state[1], state[2] = x, v, z
    return positions, inputs
