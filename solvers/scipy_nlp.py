"""scipy.optimize.minimize (SLSQP, trust-constr) for kind ``nlp``.

CasADi supplies exact derivatives: the objective gradient, the constraint Jacobian
and, for trust-constr, the Hessians of the objective and of each constraint row
(weighted by scipy's multipliers). scipy has no timer of its own.
"""

from __future__ import annotations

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
        # ftol is relative to |f| (about 1.7 on the planning path): at 1e-13 the line search
        # fails (exit mode 8) at the rounding floor of f
        "slsqp": {"ftol": 1e-11, "maxiter": 1000},
        "trust-constr": {"gtol": 1e-11, "xtol": 1e-13, "maxiter": 5000},
    }),
}


def _status(method: str, result) -> str:
    if method == "slsqp":
        return {0: "optimal", 9: "max_iter"}.get(int(result.status), "error")
    return {1: "optimal", 2: "optimal", 0: "max_iter"}.get(int(result.status), "error")


class ScipySolver:
    def __init__(self, method: str, formulation, options: dict):
        import casadi as ca

        f = formulation
        self.method, self.options, self.f = method, options, formulation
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
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = minimize(fun, np.asarray(data.x0, dtype=float), jac=True, hess=hess,
                              bounds=bounds, constraints=constraints, method=self.method,
                              options=self.options)
        iterations = getattr(result, "nit", None)
        return SolveResult(
            x=np.asarray(result.x, dtype=float),
            status=_status(self.method, result),
            backend_status=f"{result.status}: {result.message}",
            iterations=int(iterations) if iterations is not None else None,
        )


class ScipyNLPBackend(NLPBackend):
    packages = ("scipy", "casadi")
    profiles = PROFILES

    def __init__(self, method: str):
        self.method = self.options_key = method
        self.name = f"scipy-{method}"

    def build_nlp(self, nlp, settings: str) -> ScipySolver:
        return ScipySolver(self.method, nlp, self.options(settings))


BACKENDS = [ScipyNLPBackend(m) for m in ("slsqp", "trust-constr")]

# each backend's colour in every figure of every report: an entry of ocsuite.plotting.PALETTE
# that no other backend has, kept for good (a new backend takes an unused one)
COLOURS = {
    "scipy-slsqp": "#dbdb8d",
    "scipy-trust-constr": "#9edae5",
}
for _backend in BACKENDS:
    _backend.colour = COLOURS.get(_backend.name, "")
