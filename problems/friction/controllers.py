"""Controller backends for kind ``control``: once per impulse period, the pulse.

A control task (see :class:`problems.impulse_scheduling.ControlTask`) exposes the error,
the candidate widths with their displacement table, d1, d2, the switching bound and the
dead zone; a backend calls ``apply(width, sign, enabled)`` per period. The answer is the
decision sequence, (width in samples, sign, enabled) per period, which the problem
re-simulates itself.

- ``pid-impulse``: the pulse-width law of eqs. 6-7, width quantised to the grid and never
  below the smallest plastic width (so the loop limit-cycles about the set-point).
- ``limit-cycle-offset``: eqs. 9-12: one increment wider when switching bound > |e| >=
  the dead zone's bound, controller off (PID and pulse) inside the dead zone, on again
  when the error leaves it. The dead zone is read as the band |e| <= dead zone / 2 by
  default (eq. 12 and Sec. 3.4's "+/-1e-6"), or as |e| < dead zone
  (``dead_zone_reading = "full-width"``).
- ``optimal-schedule-highs`` / ``optimal-schedule-cbc``: every period a small integer
  program over the next ``planning_periods`` pulses (a width from the table or none,
  either sign) minimising the predicted |e - sum of displacements| plus a small charge
  per pulse (larger for later periods, so acting now wins ties), solved with HiGHS
  (scipy.optimize.milp) or CBC (CasADi conic); the first pulse is applied to the
  nonlinear plant and the plan is made again (receding horizon). The table holds for a
  mass at rest, so no pulse is planned while the mass still moves; the controller is off
  while the best plan is "no pulse".
- ``optimal-schedule-dp``: the same choice by exhaustive dynamic programming over the
  quantised displacement sums: the exact reference for the two integer programs.

Time limits: a loop with a time limit checks its clock once per impulse period and stops
at the limit (status ``time_limit``, no answer); the integer programs of one period are
small (about 0.6 s each) and run to their end.
"""

from __future__ import annotations

import itertools
import time

import numpy as np

from ocsuite.problems.friction.impulse_scheduling import eq6_width
from ocsuite.backend import Backend, Profile, SolveResult

CONTROLLERS = ("pid-impulse", "limit-cycle-offset", "dead-zone-only", "optimal-schedule-highs",
               "optimal-schedule-cbc", "optimal-schedule-dp")
# the controllers have no tolerance to set: both profiles run the same law, and a row is
# verified by re-simulating its decisions (no tolerance to scale)
PROFILES = {name: Profile(options={c: {} for c in CONTROLLERS}) for name in ("default", "high_accuracy")}
# no controller has a time option of its own: the loop's clock is the limit (_Loop)
PULSE_CHARGE = 1e-3  # per pulse, as a fraction of d1: breaks ties towards fewer pulses


def _quantised_width(task, error: float) -> int:
    """Eqs. 6-7 on the task's width grid, never below the smallest plastic width."""
    c = task.controller
    increment = int(round(c["width_increment_s"] * c["sample_rate_hz"]))
    return eq6_width(error, task.k_pwm, c["pulse_height"], task.period_samples, increment, task.min_width)


class _Loop:
    """Runs a decision rule over every impulse period of a task, within ``time_limit_s``."""

    def __init__(self, task, rule, time_limit_s: float | None = None):
        self.task, self.rule, self.time_limit_s = task, rule, time_limit_s

    def solve(self, data) -> SolveResult:
        task = self.task
        task.reset(data.reference)
        decisions = []
        state = {"enabled": True}
        started = time.perf_counter()
        for period in range(task.periods):
            if self.time_limit_s is not None and time.perf_counter() - started >= self.time_limit_s:
                return SolveResult(x=None, status="time_limit", backend_status=f"{period}/{task.periods} periods run",
                                   message=f"stopped at the time limit ({self.time_limit_s:.3g} s) after {period} of "
                                           f"{task.periods} impulse periods")
            width, sign, enabled = self.rule(task, task.error(), state)
            task.apply(width, sign, enabled)
            decisions.append((width, sign, int(enabled)))
        return SolveResult(x=np.asarray(decisions, dtype=float).reshape(-1), status="optimal",
                           backend_status="horizon completed")


def pid_impulse_rule(task, error, state):
    if error == 0.0:
        return 0, 0, True
    return _quantised_width(task, error), int(np.sign(error)), True


def limit_cycle_offset_rule(task, error, state):
    """Eqs. 9-12. "Disables itself when within a new specified error dead-zone" (Sec. 3.3):
    off while |e| < ``task.disable_bound`` (the band |e| <= dead zone / 2 of eq. 12 by
    default, or |e| < dead zone under the full-width reading); one increment wider while
    switching bound > |e| >= that bound (eq. 9)."""
    if abs(error) < task.disable_bound:
        return 0, 0, False
    width = _quantised_width(task, error)
    increment = int(round(task.controller["width_increment_s"] * task.controller["sample_rate_hz"]))
    if task.switching_bound > abs(error) >= task.disable_bound:  # eq. 9
        width = min(width + increment, task.period_samples)
    return width, int(np.sign(error)), True


def dead_zone_only_rule(task, error, state):
    """The ablation of the limit-cycle offset: the dead zone of eq. 11 without eq. 9's
    widening (eqs. 6-7 outside the dead zone, off inside it). Against limit-cycle-offset it
    isolates what the widened pulses contribute."""
    if abs(error) < task.disable_bound:
        return 0, 0, False
    return _quantised_width(task, error), int(np.sign(error)), True


class RuleBackend(Backend):
    kinds = ("control",)
    profiles = PROFILES

    def __init__(self, name: str, rule):
        self.name = self.options_key = name
        self.rule = rule

    def build(self, formulation, settings: str, time_limit_s: float | None = None) -> _Loop:
        return _Loop(formulation, self.rule, time_limit_s)


# -- receding-horizon schedules -----------------------------------------------------------------
def _options(task) -> tuple[np.ndarray, np.ndarray]:
    """Signed candidate pulses (width in samples, displacement), "no pulse" first."""
    widths = task.widths[task.usable]
    table = task.table[task.usable]
    return (np.concatenate([[0], widths, widths]), np.concatenate([[0.0], table, -table]))


def _finish(task, width, displacement, error):
    if width == 0:
        return 0, 0, False
    return int(width), int(np.sign(displacement)), True


class DPSchedule:
    """Exhaustive search over every sequence of ``planning_periods`` signed pulses."""

    def __init__(self, task):
        self.task = task
        widths, displacements = _options(task)
        horizon = int(task.controller.get("planning_periods", 2))
        combos = np.array(list(itertools.product(range(len(widths)), repeat=horizon)))
        self.first = widths[combos[:, 0]], displacements[combos[:, 0]]
        self.sums = displacements[combos].sum(axis=1)
        # a pulse in period j costs (1 + j) charges: acting now beats the same plan later
        self.charge = ((widths[combos] > 0) * (1.0 + np.arange(horizon))).sum(axis=1)

    def __call__(self, task, error, state):
        if task.moving():
            return 0, 0, True  # the table holds from rest: let the last pulse finish
        cost = np.abs(error - self.sums) + PULSE_CHARGE * task.d1 * self.charge
        best = int(np.argmin(cost))
        return _finish(task, self.first[0][best], self.first[1][best], error)


class MILPSchedule:
    """min |e - sum_j sum_w s d_w y_jw| + charge * pulses, sum_w y_jw <= 1 per period j."""

    def __init__(self, task, solver: str):
        self.task, self.solver = task, solver
        widths, displacements = _options(task)
        # in units of d1: the integer program's gap tolerances are absolute and relative
        # to O(1) numbers, while the displacements are micro-radians
        self.widths, self.displacements = widths[1:], displacements[1:] / task.d1
        self.horizon = int(task.controller.get("planning_periods", 2))

    def _problem(self, error):
        m, h = len(self.widths), self.horizon
        n = m * h + 1  # binaries y_jw, then the absolute residual r
        c = np.concatenate([np.repeat(PULSE_CHARGE * (1.0 + np.arange(h)), m), [1.0]])
        d = np.tile(self.displacements, h)
        A = [np.concatenate([d, [1.0]]), np.concatenate([-d, [1.0]])]  # r >= |e - d.y|
        lb = [error, -error]
        ub = [np.inf, np.inf]
        for j in range(h):
            row = np.zeros(n)
            row[j * m:(j + 1) * m] = 1.0
            A.append(row)
            lb.append(-np.inf)
            ub.append(1.0)
        return c, np.array(A), np.array(lb), np.array(ub), n, m

    def __call__(self, task, error, state):
        if task.moving():
            return 0, 0, True
        c, A, lb, ub, n, m = self._problem(error / task.d1)
        y = self._solve(c, A, lb, ub, n)
        chosen = np.flatnonzero(y[:m] > 0.5)
        if not len(chosen):
            return 0, 0, False
        return _finish(task, self.widths[chosen[0]], self.displacements[chosen[0]], error)

    def _solve(self, c, A, lb, ub, n):
        integrality = np.concatenate([np.ones(n - 1), [0]])
        bounds_lo = np.zeros(n)
        bounds_hi = np.concatenate([np.ones(n - 1), [np.inf]])
        if self.solver == "highs":
            from scipy.optimize import Bounds, LinearConstraint, milp

            result = milp(c, constraints=LinearConstraint(A, lb, ub), integrality=integrality,
                          bounds=Bounds(bounds_lo, bounds_hi))
            if result.x is None:
                raise RuntimeError(f"HiGHS MIP failed: {result.message}")
            return result.x

        solver = self._casadi(A.shape, n)
        sol = solver(g=c, a=A, lba=lb, uba=np.where(np.isinf(ub), 1e20, ub), lbx=bounds_lo,
                     ubx=np.where(np.isinf(bounds_hi), 1e20, bounds_hi))
        if not solver.stats().get("success", False):
            raise RuntimeError(f"CBC failed: {solver.stats().get('return_status')}")
        return np.asarray(sol["x"], dtype=float).reshape(-1)

    def _casadi(self, shape, n):
        if not hasattr(self, "_cbc"):
            import casadi as ca

            self._cbc = ca.conic("schedule", "cbc", {"a": ca.Sparsity.dense(*shape)},
                                 {"discrete": [True] * (n - 1) + [False], "error_on_fail": False,
                                  "cbc": {"loglevel": 0}})
        return self._cbc


DP_MAX_PLANS = 2e6  # plans the exhaustive search holds (each a sum, a charge and a first pulse)


class ScheduleBackend(Backend):
    kinds = ("control",)
    profiles = PROFILES

    def __init__(self, name: str, solver: str, packages: tuple[str, ...]):
        self.name = self.options_key = name
        self.solver, self.packages = solver, packages

    def available(self) -> bool:
        if not super().available():
            return False
        if self.solver == "cbc":
            import casadi as ca

            return bool(ca.has_conic("cbc"))
        return True

    def skip(self, formulation) -> str | None:
        """The exhaustive search enumerates (1 + 2 plastic widths)^horizon plans at once: past
        DP_MAX_PLANS its tables would not fit in memory (8 periods of 8 widths: 7e9 plans)."""
        if self.solver != "dp":
            return None
        horizon = int(formulation.controller.get("planning_periods", 2))
        plans = (1 + 2 * len(formulation.usable)) ** horizon
        return (f"the exhaustive search would enumerate {plans:.3g} plans over {horizon} periods "
                f"(more than {DP_MAX_PLANS:.0e}, whose tables would not fit in memory)") if plans > DP_MAX_PLANS else None

    def build(self, formulation, settings: str, time_limit_s: float | None = None) -> _Loop:
        rule = DPSchedule(formulation) if self.solver == "dp" else MILPSchedule(formulation, self.solver)
        return _Loop(formulation, rule, time_limit_s)


BACKENDS = [
    RuleBackend("pid-impulse", pid_impulse_rule),
    RuleBackend("limit-cycle-offset", limit_cycle_offset_rule),
    RuleBackend("dead-zone-only", dead_zone_only_rule),
    ScheduleBackend("optimal-schedule-highs", "highs", ("scipy",)),
    ScheduleBackend("optimal-schedule-cbc", "cbc", ("casadi",)),
    ScheduleBackend("optimal-schedule-dp", "dp", ("numpy",)),
]

# each backend's colour in every figure of every report: an entry of ocsuite.plotting.PALETTE
# that no other backend has, kept for good (a new backend takes an unused one)
COLOURS = {
    "dead-zone-only": "#bcbd22",
    "limit-cycle-offset": "#17becf",
    "optimal-schedule-cbc": "#393b79",
    "optimal-schedule-dp": "#637939",
    "optimal-schedule-highs": "#8c6d31",
    "pid-impulse": "#7b4173",
}
for _backend in BACKENDS:
    _backend.colour = COLOURS.get(_backend.name, "")
