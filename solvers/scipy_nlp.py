"""scipy.optimize.minimize (SLSQP, trust-constr) for kind ``nlp``.

CasADi supplies exact derivatives: the objective gradient, the constraint Jacobian
and, for trust-constr, the Hessians of the objective and of each constraint row
(weighted by scipy's multipliers). scipy has no timer of its own.

Both methods work on dense matrices (SLSQP's least-squares subproblem, the dense
Jacobians and Hessians handed to trust-constr): they decline NLPs of more than
``ScipyNLPBackend.max_variables`` variables (``Backend.skip``).

Time limits: neither method has a wall-time option. Both call scipy's ``callback`` once per
iteration, and a callback that raises ``StopIteration`` ends the solve (trust-constr with
status 3; SLSQP leaves its loop, or, in a scipy whose SLSQP does not halt on it, the
exception leaves ``minimize`` and the last iterate the callback saw is the answer): the
solver stops itself at the limit with status ``time_limit``. The check is one clock read per
iteration (no measurable cost on a 25 ms SLSQP solve of 12 iterations). A single iteration
is never cut short; the worker's hard timeout covers one that outlasts the case.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from ocsuite.backend import NLPBackend, Profile, SolveResult

# settings profile -> options per method and the verification tolerance (a factor on the
# instance file's): the one place options are mapped
PROFILES = {
    "default": Profile(tolerance_scale=1.0, options={
        "slsqp": {"ftol": 1e-10, "maxiter": 200},
        "trust-constr": {"gtol": 1e-8, "xtol": 1e-10, "maxiter": 1000},
    }),
    "high_accuracy": Profile(tolerance_scale=1e-3, options={
        # ftol is relative to |f|: at 1e-13 the line search fails (exit mode 8) at the rounding
        # floor of f (seen at |f| about 1.7 on the slider-planning path)
        "slsqp": {"ftol": 1e-11, "maxiter": 1000},
        "trust-constr": {"gtol": 1e-11, "xtol": 1e-13, "maxiter": 5000},
    }),
}


# options key -> the option that stops the method at a time limit: none has one; the
# callback deadline above stands in for both
TIME_LIMIT_OPTIONS: dict[str, tuple[str, ...]] = {"slsqp": (), "trust-constr": ()}
# variables above which both methods decline an NLP (Backend.skip): they work on dense
# n x n matrices every iteration. One iteration on a chain NLP (x_{i+1} = x_i^2 / 2) took
# trust-constr 5.8, 29 and 87 s at 250, 500 and 1000 variables, SLSQP 1.1 s at 1000 (its
# least-squares subproblem costs n^3)
DENSE_MAX_VARIABLES = 1000


class _Deadline:
    """scipy's callback: raises StopIteration once the solve has run ``seconds``; keeps the
    last iterate it saw."""

    def __init__(self, seconds: float):
        self.at = time.perf_counter() + seconds
        self.reached = False
        self.x: np.ndarray | None = None

    def __call__(self, intermediate_result) -> None:
        self.x = np.array(intermediate_result.x, dtype=float)
        if time.perf_counter() >= self.at:
            self.reached = True
            raise StopIteration


def _status(method: str, result) -> str:
    if method == "slsqp":
        return {0: "optimal", 9: "max_iter"}.get(int(result.status), "error")
    return {1: "optimal", 2: "optimal", 0: "max_iter"}.get(int(result.status), "error")


class ScipySolver:
    def __init__(self, method: str, formulation, options: dict, time_limit_s: float | None = None):
        import casadi as ca

        f = formulation
        self.method, self.options, self.f = method, options, formulation
        self.time_limit_s = time_limit_s
        lam = ca.SX.sym("lam", f.g.numel())
        self._fun = ca.Function("f", [f.x, f.p], [f.f, ca.gradient(f.f, f.x)])
        self._g = ca.Function("g", [f.x, f.p], [f.g, ca.jacobian(f.g, f.x)])
        self._hf = ca.Function("hf", [f.x, f.p], [ca.hessian(f.f, f.x)[0]])
        self._hg = ca.Function("hg", [f.x, f.p, lam], [ca.hessian(ca.dot(lam, f.g), f.x)[0]])
        self.eq = np.flatnonzero(f.lbg == f.ubg)
        self.lower = np.flatnonzero((f.lbg != f.ubg) & np.isfinite(f.lbg))
        self.upper = np.flatnonzero((f.lbg != f.ubg) & np.isfinite(f.ubg))

    def solve(self, data) -> SolveResult:
        from scipy.optimize import Bounds, NonlinearConstraint, minimize

        f, p = self.f, data.p

        def fun(x):
            val, grad = self._fun(x, p)
            return float(val), np.asarray(grad, dtype=float).reshape(-1)

        def g(x):
            return np.asarray(self._g(x, p)[0], dtype=float).reshape(-1)

        def jac(x):
            return np.asarray(self._g(x, p)[1], dtype=float)

        bounds = Bounds(f.lbx if data.lbx is None else data.lbx, f.ubx if data.ubx is None else data.ubx)
        if self.method == "slsqp":
            constraints = [
                {"type": "eq", "fun": lambda x: g(x)[self.eq] - f.lbg[self.eq], "jac": lambda x: jac(x)[self.eq]},
                {"type": "ineq", "fun": lambda x: np.concatenate([g(x)[self.lower] - f.lbg[self.lower], f.ubg[self.upper] - g(x)[self.upper]]),
                 "jac": lambda x: np.vstack([jac(x)[self.lower], -jac(x)[self.upper]])},
            ]
            hess = None
        else:
            constraints = [NonlinearConstraint(
                g, f.lbg, f.ubg, jac=jac,
                hess=lambda x, v: np.asarray(self._hg(x, p, v), dtype=float))]
            hess = lambda x: np.asarray(self._hf(x, p), dtype=float)  # noqa: E731
        deadline = _Deadline(self.time_limit_s) if self.time_limit_s is not None else None
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                result = minimize(fun, np.asarray(data.x0, dtype=float), jac=True, hess=hess,
                                  bounds=bounds, constraints=constraints, method=self.method,
                                  options=self.options, callback=deadline)
            except StopIteration:  # a method that does not halt on it itself
                return SolveResult(x=deadline.x, status="time_limit", backend_status="stopped by the time limit",
                                   message=f"{self.method}: stopped at the time limit ({self.time_limit_s:.3g} s)")
        iterations = getattr(result, "nit", None)
        stopped = deadline is not None and deadline.reached
        return SolveResult(
            x=np.asarray(result.x, dtype=float),
            status="time_limit" if stopped else _status(self.method, result),
            backend_status=f"{result.status}: {result.message}",
            iterations=int(iterations) if iterations is not None else None,
            message=f"{self.method}: stopped at the time limit ({self.time_limit_s:.3g} s)" if stopped else "",
        )


class ScipyNLPBackend(NLPBackend):
    packages = ("scipy", "casadi")
    profiles = PROFILES
    max_variables = DENSE_MAX_VARIABLES

    def __init__(self, method: str):
        self.method = self.options_key = method
        self.name = f"scipy-{method}"

    def build_nlp(self, nlp, settings: str, time_limit_s: float | None = None) -> ScipySolver:
        return ScipySolver(self.method, nlp, self.options_for(nlp, settings), time_limit_s)


BACKENDS = [ScipyNLPBackend(m) for m in ("slsqp", "trust-constr")]

# each backend's colour in every figure of every report: an entry of ocsuite.plotting.PALETTE
# that no other backend has, kept for good (a new backend takes an unused one)
COLOURS = {
    "scipy-slsqp": "#dbdb8d",
    "scipy-trust-constr": "#9edae5",
}
for _backend in BACKENDS:
    _backend.colour = COLOURS.get(_backend.name, "")
