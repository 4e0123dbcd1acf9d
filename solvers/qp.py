"""QP backends for kind ``qp`` (and ``least-squares``).

- ``qpsolvers-<name>``: every solver qpsolvers knows, through ``qpsolvers.solve_problem``;
  available when qpsolvers lists it as installed.
- ``osqp``: OSQP through its own API (setup once, solve many), its own timer.
- ``casadi-qpoases``, ``casadi-qrqp``: CasADi ``conic`` plugins.
- ``scipy-lsq``: scipy's bounded least squares (``lsq_linear``) on the least-squares form,
  the reference.

Settings: ``default`` leaves each solver at its own defaults; ``high_accuracy`` tightens
its tolerances. Both, and the verification tolerance each is judged at, are mapped in
one place: ``PROFILES``; a formulation's own ``solver_options`` are merged over them. Every
solve is cold (OSQP's warm start is off), except qpOASES, which hot-starts from its previous
working set by design. A time limit maps onto each solver's own (``TIME_LIMIT_OPTIONS``).
"""

from __future__ import annotations

import importlib.util
import time

import numpy as np

from ocsuite.backend import Backend, Profile, SolveResult

# the qpsolvers solvers offered, each with the PyPI distribution that installs it (and its
# import name: qpsolvers counts a solver available when that module imports)
QPSOLVERS = {"clarabel": "clarabel", "cvxopt": "cvxopt", "daqp": "daqp", "ecos": "ecos", "highs": "highspy",
             "osqp": "osqp", "piqp": "piqp", "proxqp": "proxsuite", "qpalm": "qpalm", "quadprog": "quadprog",
             "scs": "scs"}
_DEFAULTS = {name: {} for name in (*QPSOLVERS, "osqp-api", "casadi-qpoases", "casadi-qrqp")}
# settings profile -> options per QP solver and the verification tolerance (a factor on the
# instance file's KKT and bound tolerances, 1e-6 and 1e-7): the one place options are mapped.
# `default` leaves every solver at its own defaults and judges it at what those promise
# (first-order solvers stop at 1e-3 to 1e-5: KKT 1e-2, bounds 1e-3; qpbenchmark judges its
# default profile at 1.0); `high_accuracy` tightens each solver to about 1e-10 and judges at
# KKT 1e-7, bounds 1e-8.
PROFILES = {
    "default": Profile(tolerance_scale=1e4, options=_DEFAULTS),
    "high_accuracy": Profile(tolerance_scale=0.1, options={
        "clarabel": {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10},
        "cvxopt": {"abstol": 1e-10, "reltol": 1e-10, "feastol": 1e-10},
        "daqp": {"primal_tol": 1e-10, "dual_tol": 1e-10},
        "ecos": {"abstol": 1e-10, "reltol": 1e-10, "feastol": 1e-10},
        "highs": {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10},
        "osqp": {"eps_abs": 1e-9, "eps_rel": 1e-9, "polishing": True, "max_iter": 100000},
        "piqp": {"eps_abs": 1e-10, "eps_rel": 1e-10},
        "proxqp": {"eps_abs": 1e-10, "eps_rel": 0.0},
        "qpalm": {"eps_abs": 1e-10, "eps_rel": 1e-10},
        "quadprog": {},
        "scs": {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iters": 100000},
        "osqp-api": {"eps_abs": 1e-9, "eps_rel": 1e-9, "polishing": True, "max_iter": 100000},
        "casadi-qpoases": {},
        "casadi-qrqp": {"constr_viol_tol": 1e-12, "dual_inf_tol": 1e-12},
    }),
}
# the scipy references (bounded least squares, HiGHS LPs): the scipy family's tolerances
SCIPY_PROFILES = {
    "default": Profile(tolerance_scale=1.0, options={"scipy-lsq": {"tol": 1e-10}, "highs-lp": {}}),
    "high_accuracy": Profile(tolerance_scale=0.1, options={
        "scipy-lsq": {"tol": 1e-14},
        "highs-lp": {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10},
    }),
}


# options key -> the option that stops the solver itself at a time limit, in seconds: the
# one place a time limit is mapped (qpsolvers hands it on as a solver setting). A solve that
# stops there says time_limit: the solver's status text says so (Clarabel "MaxTime", OSQP
# "run time limit reached", QPALM "time limit exceeded", SCS "reached time_limit_secs",
# HiGHS "Time limit reached"), or, where qpsolvers keeps no text (DAQP, HiGHS), the failed
# solve took the whole limit. The solvers absent have no time limit and are stopped by the
# worker's hard timeout: cvxopt, ecos, piqp, proxqp (its solve refuses an unknown keyword),
# quadprog, qrqp, scipy's lsq_linear, and qpOASES through CasADi (its CPUtime option did not
# stop a 2 s solve at 1e-3 s).
TIME_LIMIT_OPTIONS: dict[str, str] = {
    "clarabel": "time_limit", "daqp": "time_limit", "highs": "time_limit", "osqp": "time_limit",
    "qpalm": "time_limit", "scs": "time_limit_secs",
    "osqp-api": "time_limit", "highs-lp": "time_limit",
}


def time_limit_options(options_key: str, time_limit_s: float | None) -> dict:
    """The option that stops a solver at ``time_limit_s`` seconds (none without a limit, or
    for a solver without one)."""
    name = TIME_LIMIT_OPTIONS.get(options_key)
    return {name: float(time_limit_s)} if name is not None and time_limit_s is not None else {}


def _reached_time_limit(text: str, elapsed_s: float, time_limit_s: float | None) -> bool:
    """Whether a failed solve stopped at its time limit: its status text says so, or it took
    the whole limit."""
    return time_limit_s is not None and ("time" in text.lower() or elapsed_s >= time_limit_s)


def _status_text(solution) -> str:
    """The solver's own status text, where qpsolvers keeps it in the solution's extras."""
    extras = getattr(solution, "extras", None) or {}
    status = extras.get("status", getattr(extras.get("info"), "status", None))
    return "" if status is None else str(status)


def _version(text: str) -> tuple[int, ...]:
    return tuple(int(part) for part in text.split(".")[:2] if part.isdigit())


def _finite_or_none(v):
    return None if v is None or not np.any(np.isfinite(v)) else np.where(np.isfinite(v), v, np.inf)


class QpsolversSolver:
    def __init__(self, solver: str, qp, options: dict, time_limit_s: float | None = None):
        import qpsolvers
        import scipy.sparse as sp

        self.solver = solver
        limit = time_limit_options(solver, time_limit_s)
        self.time_limit_s = time_limit_s if limit else None
        options = {**options, **limit}
        self.options = options
        if solver == "osqp" and _version(qpsolvers.__version__) >= (4, 13):
            # osqp >= 1.0 warns unless told whether a failure raises (it does not: it is a status);
            # qpsolvers hands raise_error on to it from 4.13 (before, it went to the settings)
            self.options = {"raise_error": False, **options}
        P, G, A = qp.P, qp.G, qp.A
        if solver not in qpsolvers.dense_solvers:  # a sparse-only solver: CSC once, not a conversion per solve
            P, G, A = (None if m is None else sp.csc_matrix(m) for m in (P, G, A))
        self.problem = qpsolvers.Problem(P, qp.q, G, qp.h, A, qp.b, _finite_or_none(qp.lb), _finite_or_none(qp.ub))

    def solve(self, data) -> SolveResult:
        import qpsolvers

        started = time.perf_counter()
        solution = qpsolvers.solve_problem(self.problem, solver=self.solver, **self.options)
        elapsed = time.perf_counter() - started
        found = bool(solution.found) and solution.x is not None
        text = _status_text(solution)
        if found:
            status = "optimal"
        else:
            status = "time_limit" if _reached_time_limit(text, elapsed, self.time_limit_s) else "error"
        return SolveResult(x=np.asarray(solution.x, dtype=float) if solution.x is not None else None,
                           status=status, backend_status=("found" if found else "not found") + (f" ({text})" if text else ""))


class QpsolversBackend(Backend):
    kinds = ("qp",)
    packages = ("qpsolvers",)
    profiles = PROFILES

    def __init__(self, solver: str):
        self.solver = self.options_key = solver
        self.name = f"qpsolvers-{solver}"

    def available(self) -> bool:
        # found, not imported: importing qpsolvers imports every solver it knows (0.2 s)
        return super().available() and importlib.util.find_spec(QPSOLVERS[self.solver]) is not None

    def install_hint(self) -> str:
        return f"{super().install_hint() or 'pip install'} {QPSOLVERS[self.solver]}"

    def build(self, formulation, settings: str, time_limit_s: float | None = None) -> QpsolversSolver:
        return QpsolversSolver(self.solver, formulation, self.options_for(formulation, settings), time_limit_s)


class OsqpSolver:
    STATUS = {"solved": "optimal", "solved inaccurate": "feasible", "maximum iterations reached": "max_iter",
              "primal infeasible": "infeasible", "dual infeasible": "infeasible",
              "run time limit reached": "time_limit", "time limit reached": "time_limit"}

    def __init__(self, qp, options: dict, time_limit_s: float | None = None):
        import osqp
        import scipy.sparse as sp

        n = len(qp.q)
        rows, lower, upper = [], [], []
        if qp.lb is not None or qp.ub is not None:
            rows.append(sp.identity(n, format="csc"))
            lower.append(qp.lb if qp.lb is not None else np.full(n, -np.inf))
            upper.append(qp.ub if qp.ub is not None else np.full(n, np.inf))
        if qp.G is not None:
            rows.append(sp.csc_matrix(qp.G))
            lower.append(np.full(len(qp.h), -np.inf))
            upper.append(qp.h)
        if qp.A is not None:
            rows.append(sp.csc_matrix(qp.A))
            lower.append(qp.b)
            upper.append(qp.b)
        self.model = osqp.OSQP()
        # cold solves: without warm_starting every solve starts from zero, so repeats are identical
        options = {"verbose": False, "warm_starting": False, **options, **time_limit_options("osqp-api", time_limit_s)}
        self.model.setup(P=sp.triu(sp.csc_matrix(qp.P), format="csc"), q=qp.q, A=sp.vstack(rows, format="csc"),
                         l=np.concatenate(lower), u=np.concatenate(upper), **options)
        self.rho = self.model.settings.rho  # adaptive rho changes it during a solve, and it stays changed
        self.rho_updates = 0

    def reset(self) -> None:
        """Back to the state after setup (called untimed before each timed solve): the
        initial rho, refactored only where a solve adapted it."""
        if self.rho_updates:
            self.model.update_settings(rho=self.rho)
            self.rho_updates = 0

    def solve(self, data) -> SolveResult:
        result = self.model.solve(raise_error=False)
        info = result.info
        self.rho_updates += int(getattr(info, "rho_updates", 0) or 0)
        status = str(info.status)
        return SolveResult(x=np.asarray(result.x, dtype=float) if result.x is not None else None,
                           status=self.STATUS.get(status, "error"), backend_status=status,
                           iterations=int(info.iter), backend_time_s=float(info.run_time))


class OsqpBackend(Backend):
    name, kinds, packages = "osqp", ("qp",), ("osqp", "scipy")
    profiles, options_key = PROFILES, "osqp-api"

    def build(self, formulation, settings: str, time_limit_s: float | None = None) -> OsqpSolver:
        return OsqpSolver(formulation, self.options_for(formulation, settings), time_limit_s)


class CasadiConicSolver:
    def __init__(self, plugin: str, qp, profile_options: dict):
        import casadi as ca
        import scipy.sparse as sp

        n = len(qp.q)
        A = np.vstack([m for m in (qp.G, qp.A) if m is not None]) if (qp.G is not None or qp.A is not None) else np.zeros((0, n))
        self.lba = np.concatenate([np.full(len(qp.h), -np.inf) if qp.G is not None else [], qp.b if qp.A is not None else []])
        self.uba = np.concatenate([qp.h if qp.G is not None else [], qp.b if qp.A is not None else []])
        options = {"qpoases": {"printLevel": "none"}, "qrqp": {"print_iter": False, "print_header": False, "print_info": False}}[plugin]
        options = {**options, "error_on_fail": False, **profile_options}
        # the structural nonzeros only: a dense pattern makes qrqp factorise a block-diagonal
        # schedule QP (n = 369) as a full matrix, 65 times slower
        self.h, self.a = ca.DM(sp.csc_matrix(qp.P)), ca.DM(sp.csc_matrix(A))
        self.solver = ca.conic("ocsuite_qp", plugin, {"h": self.h.sparsity(), "a": self.a.sparsity()}, options)
        self.qp = qp

    def solve(self, data) -> SolveResult:
        qp = self.qp
        n = len(qp.q)
        sol = self.solver(h=self.h, g=qp.q, a=self.a, lba=self.lba, uba=self.uba,
                          lbx=qp.lb if qp.lb is not None else -np.inf * np.ones(n),
                          ubx=qp.ub if qp.ub is not None else np.inf * np.ones(n))
        stats = self.solver.stats()
        ok = bool(stats.get("success"))
        return SolveResult(x=np.asarray(sol["x"], dtype=float).reshape(-1), status="optimal" if ok else "error",
                           backend_status=str(stats.get("return_status", "")),
                           iterations=stats.get("iter_count"), backend_time_s=stats.get("t_wall_total"))


class CasadiConicBackend(Backend):
    kinds, packages = ("qp",), ("casadi",)
    profiles = PROFILES

    def __init__(self, plugin: str):
        self.plugin = plugin
        self.name = self.options_key = f"casadi-{plugin}"
        self.warm_start = plugin == "qpoases"  # qpOASES hot-starts from the previous call's working set

    def available(self) -> bool:
        if not super().available():
            return False
        import casadi as ca

        return bool(ca.has_conic(self.plugin))

    def build(self, formulation, settings: str, time_limit_s: float | None = None) -> CasadiConicSolver:
        return CasadiConicSolver(self.plugin, formulation, self.options_for(formulation, settings))


class LsqSolver:
    STATUS = {1: "optimal", 2: "optimal", 3: "optimal", 0: "max_iter", -1: "error"}

    def __init__(self, qp, options: dict):
        if qp.least_squares is None:
            raise ValueError("scipy-lsq needs the least-squares form of the QP")
        self.M, self.y = qp.least_squares
        n = self.M.shape[1]
        self.bounds = (qp.lb if qp.lb is not None else -np.inf * np.ones(n),
                       qp.ub if qp.ub is not None else np.inf * np.ones(n))
        self.tol = options["tol"]

    def solve(self, data) -> SolveResult:
        from scipy.optimize import lsq_linear

        result = lsq_linear(self.M, self.y, bounds=self.bounds, method="bvls", tol=self.tol)
        return SolveResult(x=np.asarray(result.x, dtype=float), status=self.STATUS.get(int(result.status), "error"),
                           backend_status=f"{result.status}: {result.message}", iterations=int(result.nit))


class LsqBackend(Backend):
    name, kinds, packages = "scipy-lsq", ("least-squares",), ("scipy",)
    profiles, options_key = SCIPY_PROFILES, "scipy-lsq"

    def build(self, formulation, settings: str, time_limit_s: float | None = None) -> LsqSolver:
        return LsqSolver(formulation, self.options_for(formulation, settings))


class HighsLPSolver:
    """Every LP of a batch with scipy's HiGHS (``linprog(method="highs")``). With a time limit
    the batch shares it: each LP gets what is left of it, and none starts once it is spent."""

    def __init__(self, batch, options: dict, time_limit_s: float | None = None):
        self.batch = batch
        self.options = options
        self.time_limit_s = time_limit_s

    def solve(self, data) -> SolveResult:
        from scipy.optimize import linprog

        xs, statuses = [], []
        timed_out = False
        started = time.perf_counter()
        for lp in self.batch.problems:
            options = self.options
            if self.time_limit_s is not None:
                left = self.time_limit_s - (time.perf_counter() - started)
                timed_out = timed_out or left <= 0
                options = {**options, **time_limit_options("highs-lp", max(left, 0.0))}
            if timed_out:
                statuses.append(1)
                xs.append(np.full(len(lp["c"]), np.nan))
                continue
            result = linprog(method="highs", options=options, **lp)
            timed_out = timed_out or (int(result.status) == 1 and "time limit" in str(result.message).lower())
            statuses.append(int(result.status))
            xs.append(result.x if result.x is not None else np.full(len(lp["c"]), np.nan))
        failed = sum(s != 0 for s in statuses)
        if timed_out:
            status = "time_limit"
        else:
            status = "optimal" if not failed else ("infeasible" if all(s == 2 for s in statuses if s) else "error")
        return SolveResult(x=np.concatenate(xs), status=status,
                           backend_status=f"{len(statuses) - failed}/{len(statuses)} LPs solved",
                           iterations=None)


class HighsLPBackend(Backend):
    name, kinds, packages = "scipy-highs", ("lp-batch",), ("scipy",)
    profiles, options_key = SCIPY_PROFILES, "highs-lp"

    def build(self, formulation, settings: str, time_limit_s: float | None = None) -> HighsLPSolver:
        return HighsLPSolver(formulation, self.options_for(formulation, settings), time_limit_s)


BACKENDS = ([QpsolversBackend(s) for s in QPSOLVERS]
            + [OsqpBackend(), CasadiConicBackend("qpoases"), CasadiConicBackend("qrqp"), LsqBackend(), HighsLPBackend()])

# each backend's colour in every figure of every report: an entry of ocsuite.plotting.PALETTE
# that no other backend has, kept for good (a new backend takes an unused one)
COLOURS = {
    "casadi-qpoases": "#d62728",
    "casadi-qrqp": "#9467bd",
    "osqp": "#843c39",
    "qpsolvers-clarabel": "#6b6ecf",
    "qpsolvers-cvxopt": "#b5cf6b",
    "qpsolvers-daqp": "#e7ba52",
    "qpsolvers-ecos": "#d6616b",
    "qpsolvers-highs": "#ce6dbd",
    "qpsolvers-osqp": "#aec7e8",
    "qpsolvers-piqp": "#ffbb78",
    "qpsolvers-proxqp": "#98df8a",
    "qpsolvers-qpalm": "#ff9896",
    "qpsolvers-quadprog": "#c5b0d5",
    "qpsolvers-scs": "#c49c94",
    "scipy-highs": "#f7b6d2",
    "scipy-lsq": "#c7c7c7",
}
for _backend in BACKENDS:
    _backend.colour = COLOURS.get(_backend.name, "")
