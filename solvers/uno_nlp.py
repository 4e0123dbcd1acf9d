"""Uno (Vanaret and Leyffer's unified SQP and barrier framework, through its Python interface
``unopy``) for kinds ``nlp``, ``nlp-sequence`` and ``ocp``: two of its presets as two backends,
``uno-ipopt`` (the ``ipopt`` preset: a line-search filter barrier method with primal-dual
inertia correction, MUMPS for its linear systems) and ``uno-filtersqp`` (the ``filtersqp``
preset: a trust-region filter SQP method, BQPD for its QPs). The subproblem solvers are named
(``_BASE``) rather than left to Uno's pick, which takes an HSL library where one is found at
run time: the rows of one machine and another then come from the same method.

Derivatives come from CasADi, built once per formulation (:class:`UnoSolver`): the objective,
its gradient, the constraints, the sparse constraint Jacobian (its structural nonzeros, whose
rows and columns Uno gets once) and the lower triangle of the sparse Hessian of the
Lagrangian. Each is evaluated through its CasADi buffer (``Function.buffer``) into arrays
bound once, with the instance's parameters ``p`` written into the bound parameter array
before each solve: a call costs a few microseconds instead of the 0.2 ms of a call that makes
CasADi DMs, which a sequence's hundreds of small solves would feel.

Sign convention. Uno's own Lagrangian is sigma f(x) - y^T c(x) (``MULTIPLIER_NEGATIVE``, its
default); the model here declares ``MULTIPLIER_POSITIVE``, CasADi's sigma f(x) + lambda^T g(x),
so Uno flips the multipliers it hands the Hessian callback, and those of its result, to that
convention: the callback evaluates the Hessian of sigma f + lambda^T g as CasADi writes it, and
``Result.constraint_dual_solution`` is CasADi's ``lam_g`` (on HS071 both Ipopts give lambda =
(-0.552294, 0.161469); with the Hessian's sign flipped Uno still converges, in 66 iterations
instead of 8 with the ipopt preset and in 59 instead of 5 with filtersqp: ``tests/test_uno.py``).

Statuses: Uno reports an optimization status (how the loop ended) and a solution status (what
the last iterate is), mapped by :func:`status_of`. A stop at Uno's acceptable level (its
``acceptable_tolerance``, as Ipopt's) reports the same ``FEASIBLE_KKT_POINT`` as a stop at its
tolerances, so both are ``optimal``; the problem's verification judges the answer either way.
The solver's own time is ``Result.cpu_time``, which in Uno 2.9 is its wall clock
(``statistics.timers.wallclock``). A time limit is Uno's ``time_limit`` (seconds of wall time,
tested after every iteration: ``TIME_LIMIT_OPTIONS``).

Solves are cold: Uno builds its strategies and subproblem solvers anew in every ``optimize``
and the model's initial multipliers stay zero, so repeats of a case take the same iterations.

Uno installs its own SIGINT handler for the length of each solve (``InterruptGuard``), over the
``SIG_IGN`` a worker sets so that a Ctrl-C is the run's alone: a Ctrl-C would end the solve in
flight with ``USER_INTERRUPTION``. The solve therefore runs with SIGINT blocked in the calling
thread (:func:`_sigint_blocked`); a SIGINT that comes meanwhile is delivered when the solve is
done, to whatever handler the process had (a worker ignores it, ``--in-process`` stops the run).
That covers a process whose only thread solves, as a worker is (its BLAS pools pinned to one
thread); where another thread takes the signal (an OpenBLAS pool in an unpinned process, a Dask
worker's event loop) Uno still stops with ``USER_INTERRUPTION`` (an ``error`` row), and the
solve hands the SIGINT on to the process's own disposition, so that ``--in-process`` still stops.

No convergence history is recorded: Uno's per-iteration callback hands the iterate of the
reformulated model (slacks, function scaling) with its multipliers in Uno's internal
convention, not the (x, lambda) pair the histories are computed from.
"""

from __future__ import annotations

import contextlib
import signal

import numpy as np

from ocsuite.backend import SUCCESS_STATUSES, NLPBackend, Profile, SolveResult

# settings profile -> Uno options per preset, and the verification tolerance the profile is
# judged at (a factor on the instance file's): the one place options are mapped. "default" is
# each preset as Uno sets it (ipopt: primal and dual tolerances 1e-8, filtersqp: 1e-6; 2000
# iterations at most). "high_accuracy" asks what CasADi's Ipopt profile asks (ipopt.tol 1e-11 on
# the scaled error, constr_viol_tol 1e-10 on the unscaled constraint violation, 2000 iterations)
# and is judged at the same factor, 1e-3, so that the two Ipopts are judged alike. Ipopt's
# constr_viol_tol has two roles that Uno splits in two options: the unscaled constraint violation
# a solution may have (tight_unscaled_primal_infeasibility_tolerance) and the cap on how far the
# barrier method relaxes the bounds, min(cap, 1e-8 max(1, |bound|)) (constraint_violation_tolerance,
# used by the ipopt preset only). Both are 1e-4 by default, as in Ipopt; unlike Ipopt
# (honor_original_bounds), Uno does not project its answer back onto the bounds, so at the
# default cap the sliders of the planning problem end up to 1e-8 x 320 mm = 3.2e-6 mm beyond
# their limits, above the high_accuracy bound tolerance of 1e-8 mm
_TIGHT = {"primal_tolerance": 1e-11, "dual_tolerance": 1e-11,
          "tight_unscaled_primal_infeasibility_tolerance": 1e-10, "max_iterations": 2000}
PROFILES = {
    "default": Profile(tolerance_scale=1.0, options={
        "ipopt": {},
        "filtersqp": {},
    }),
    "high_accuracy": Profile(tolerance_scale=1e-3, options={
        "ipopt": {**_TIGHT, "constraint_violation_tolerance": 1e-10},
        "filtersqp": dict(_TIGHT),
    }),
}
# every solve: quiet, and the subproblem solvers named (see the module's docstring)
_BASE = {
    "ipopt": {"logger": "SILENT", "linear_solver": "MUMPS"},
    "filtersqp": {"logger": "SILENT", "QP_solver": "BQPD"},
}
# options key -> the options that make Uno stop itself at a time limit (seconds): the one place a
# time limit is mapped. Uno tests its wall clock against time_limit after every outer iteration
TIME_LIMIT_OPTIONS: dict[str, tuple[str, ...]] = {
    "ipopt": ("time_limit",),
    "filtersqp": ("time_limit",),
}


def time_limit_options(options_key: str, time_limit_s: float | None) -> dict:
    """The options that stop a preset at ``time_limit_s`` seconds (none without a limit)."""
    if time_limit_s is None:
        return {}
    return {name: float(time_limit_s) for name in TIME_LIMIT_OPTIONS.get(options_key, ())}


# Uno's solution status (the last iterate) -> ocsuite's status, where the loop ended on its own
# (optimization status SUCCESS). A Fritz John point (feasible, the objective multiplier 0: a
# constraint qualification fails there) and a feasible point where the step became too small
# are feasible answers without Uno's word that they are optimal; the verification decides.
# A diverging iterate or an unbounded objective is an error: ocsuite has no "unbounded"
_SOLUTION_STATUSES = {
    "FEASIBLE_KKT_POINT": "optimal",
    "FEASIBLE_FJ_POINT": "feasible",
    "FEASIBLE_SMALL_STEP": "feasible",
    "INFEASIBLE_STATIONARY_POINT": "infeasible",
    "INFEASIBLE_SMALL_STEP": "infeasible",
    "DIVERGING_ITERATE": "error",
    "UNBOUNDED_OBJECTIVE": "error",
    "NOT_OPTIMAL": "error",
}
# Uno's optimization status (how the loop ended), where it did not end on its own
_OPTIMIZATION_STATUSES = {
    "ITERATION_LIMIT": "max_iter",
    "TIME_LIMIT": "time_limit",
    "EVALUATION_ERROR": "error",     # a callback raised or returned a non-finite value
    "ALGORITHMIC_ERROR": "error",    # an exception inside Uno (a failed subproblem, ...)
    "USER_TERMINATION": "error",
    "USER_INTERRUPTION": "error",    # SIGINT reached Uno's own handler
}


def _name(status) -> str:
    """An unopy enum's name (``OptimizationStatus.SUCCESS`` -> ``"SUCCESS"``)."""
    return getattr(status, "name", None) or str(status).rsplit(".", 1)[-1]


def status_of(optimization_status, solution_status) -> str:
    """ocsuite's status for Uno's pair of statuses (enums or their names)."""
    optimization, solution = _name(optimization_status), _name(solution_status)
    if optimization == "SUCCESS":
        return _SOLUTION_STATUSES.get(solution, "error")
    return _OPTIMIZATION_STATUSES.get(optimization, "error")


@contextlib.contextmanager
def _sigint_blocked():
    """SIGINT blocked in this thread for the block's length (where the platform can), so that
    Uno's own handler never sees it; a SIGINT that came meanwhile is delivered on leaving."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


class _Buffered:
    """A CasADi Function evaluated into bound arrays: ``inputs`` are bound once (the caller
    writes into them), ``out`` holds the nonzeros of its one output after ``__call__``."""

    def __init__(self, function, inputs: list[np.ndarray]):
        self.function = function  # the buffer points into it: keep it alive
        self.out = np.zeros(function.nnz_out(0))
        self.buffer, self.evaluate = function.buffer()
        for i, array in enumerate(inputs):
            self.buffer.set_arg(i, memoryview(array))
        self.buffer.set_res(0, memoryview(self.out))

    def __call__(self) -> np.ndarray:
        self.evaluate()
        return self.out


class UnoSolver:
    """One Uno model and solver per formulation; ``solve`` sets an instance's ``p``, start
    point and bounds on them."""

    def __init__(self, preset: str, name: str, formulation, options: dict, time_limit_s: float | None = None):
        import casadi as ca
        import unopy

        f = formulation
        self.preset, self.name, self.f = preset, name, formulation
        n, m = int(f.x.numel()), int(f.g.numel())
        self.n, self.m = n, m
        symbol = type(f.x)
        sigma, lam = symbol.sym("sigma"), symbol.sym("lam", m)
        jacobian = ca.jacobian(f.g, f.x)
        lagrangian = sigma * f.f + ca.dot(lam, f.g) if m else sigma * f.f
        hessian = ca.tril(ca.hessian(lagrangian, f.x)[0])
        # the arrays the callbacks write x into and the solve writes p into, bound once
        self._x, self._p = np.zeros(n), np.zeros(int(f.p.numel()))
        self._sigma, self._lam = np.zeros(1), np.zeros(m)
        xp = [f.x, f.p]
        self._objective = _Buffered(ca.Function("uno_f", xp, [f.f]), [self._x, self._p])
        self._gradient = _Buffered(ca.Function("uno_grad_f", xp, [ca.densify(ca.gradient(f.f, f.x))]),
                                   [self._x, self._p])
        self._constraints = _Buffered(ca.Function("uno_g", xp, [ca.densify(f.g)]), [self._x, self._p])
        self._jacobian = _Buffered(ca.Function("uno_jac_g", xp, [jacobian]), [self._x, self._p])
        self._hessian = _Buffered(ca.Function("uno_hess_l", [*xp, sigma, lam], [hessian]),
                                  [self._x, self._p, self._sigma, self._lam])
        self.lbx, self.ubx = (np.asarray(b, dtype=float).reshape(-1) for b in (f.lbx, f.ubx))

        model = unopy.Model(unopy.PROBLEM_NONLINEAR, n, self.lbx.tolist(), self.ubx.tolist(), unopy.ZERO_BASED_INDEXING)
        model.set_objective(unopy.MINIMIZE, self._evaluate_objective, self._evaluate_gradient)
        if m:
            rows, columns = jacobian.sparsity().get_triplet()
            model.set_constraints(m, self._evaluate_constraints,
                                  np.asarray(f.lbg, dtype=float).reshape(-1).tolist(),
                                  np.asarray(f.ubg, dtype=float).reshape(-1).tolist(),
                                  len(rows), rows, columns, self._evaluate_jacobian)
        rows, columns = hessian.sparsity().get_triplet()
        model.set_lagrangian_hessian(len(rows), unopy.LOWER_TRIANGLE, rows, columns, self._evaluate_hessian)
        model.set_lagrangian_sign_convention(unopy.MULTIPLIER_POSITIVE)
        self.model = model

        limit = time_limit_options(preset, time_limit_s)
        self.time_limit_s = time_limit_s if limit else None
        self.options = {**_BASE[preset], **options, **limit}
        self.solver = unopy.UnoSolver()
        # Uno layers its defaults, then the preset's options, then the options set here (in
        # whatever order they are set)
        self.solver.set_preset(preset)
        for key, value in self.options.items():
            self.solver.set_option(key, value)

    # the callbacks Uno calls (x is a read-only view of Uno's iterate, out a view of its array)
    def _evaluate_objective(self, x) -> float:
        self._x[:] = x
        return float(self._objective()[0])

    def _evaluate_gradient(self, x, out) -> None:
        self._x[:] = x
        out[:] = self._gradient()

    def _evaluate_constraints(self, x, out) -> None:
        self._x[:] = x
        out[:] = self._constraints()

    def _evaluate_jacobian(self, x, out) -> None:
        self._x[:] = x
        out[:] = self._jacobian()

    def _evaluate_hessian(self, x, sigma, lam, out) -> None:
        self._x[:] = x
        self._sigma[0] = sigma
        self._lam[:] = lam
        out[:] = self._hessian()

    def solve(self, data) -> SolveResult:
        self._p[:] = np.asarray(data.p, dtype=float).reshape(-1)
        lbx = self.lbx if data.lbx is None else np.broadcast_to(np.asarray(data.lbx, dtype=float).reshape(-1), (self.n,))
        ubx = self.ubx if data.ubx is None else np.broadcast_to(np.asarray(data.ubx, dtype=float).reshape(-1), (self.n,))
        self.model.set_variables_lower_bounds(lbx.tolist())
        self.model.set_variables_upper_bounds(ubx.tolist())
        self.model.set_initial_primal_iterate(np.asarray(data.x0, dtype=float).reshape(-1).tolist())
        with _sigint_blocked():
            result = self.solver.optimize(self.model)
        optimization, solution = _name(result.optimization_status), _name(result.solution_status)
        if optimization == "USER_INTERRUPTION":
            # a SIGINT reached Uno's handler through another thread: hand it on to the process's
            # own disposition, which Uno has restored (ignored in a worker; --in-process stops)
            signal.raise_signal(signal.SIGINT)
        status = status_of(optimization, solution)
        iterations = int(result.number_iterations)
        message = ""
        if status not in SUCCESS_STATUSES:
            message = (f"{self.name}: {optimization} ({solution}) after {iterations} iterations; primal infeasibility "
                       f"{result.solution_primal_feasibility:.3g}, stationarity {result.solution_stationarity:.3g}, "
                       f"complementarity {result.solution_complementarity:.3g}")
            if optimization == "TIME_LIMIT":
                message += f" (stopped at the time limit, {self.time_limit_s:.3g} s)"
        return SolveResult(
            x=np.array(result.primal_solution, dtype=float).reshape(-1),
            status=status,
            backend_status=f"{optimization}/{solution}",
            iterations=iterations,
            backend_time_s=float(result.cpu_time),
            message=message,
        )


# variables above which uno-filtersqp declines an NLP (Backend.skip): BQPD, its QP solver, works
# on a dense reduced Hessian of the null space's size. On the slider-planning transcription it
# took 2.3 s (11 SQP iterations) at 36 points (648 variables) and did not finish within 120 s at
# 360 points (6474 variables); Uno's own automatic preset leaves filtersqp for ipopt from
# n + m = 2000 on
FILTERSQP_MAX_VARIABLES = 1000


class UnoNLPBackend(NLPBackend):
    kinds = ("nlp", "nlp-sequence", "ocp")
    packages = ("unopy", "casadi")
    profiles = PROFILES

    def __init__(self, preset: str, max_variables: int | None = None):
        self.preset = self.options_key = preset
        self.name = f"uno-{preset}"
        self.max_variables = max_variables

    def build_nlp(self, nlp, settings: str, time_limit_s: float | None = None) -> UnoSolver:
        return UnoSolver(self.preset, self.name, nlp, self.options_for(nlp, settings), time_limit_s)


BACKENDS = [UnoNLPBackend("ipopt"), UnoNLPBackend("filtersqp", max_variables=FILTERSQP_MAX_VARIABLES)]

# each backend's colour in every figure of every report: an entry of ocsuite.plotting.PALETTE
# that no other backend has, kept for good. The bundled backends had taken all of the first 30
# entries (SPARE_FROM), so Uno's are the next two, PALETTE[30] and PALETTE[31]
COLOURS = {
    "uno-ipopt": "#5254a3",
    "uno-filtersqp": "#8ca252",
}
for _backend in BACKENDS:
    _backend.colour = COLOURS.get(_backend.name, "")
