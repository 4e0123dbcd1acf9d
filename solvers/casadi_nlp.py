"""CasADi ``nlpsol`` plugins: ipopt and bonmin (sparse, kinds ``nlp``, ``nlp-sequence``,
``ocp``), sqpmethod with qpOASES and qrsqp (dense QPs: ``nlp``, ``nlp-sequence``), and the
stage-structured fatrop and sqpmethod with hpipm (``ocp`` only).

blocksqp is left out: the pip wheel lacks the HSL library (ma27) it needs.

One nlpsol Function is built per formulation; instances only change ``p`` and ``x0``.
The backend's own timer is CasADi's ``t_wall_total`` statistic. The options are the
profile's (``PROFILES``) with the formulation's own ``solver_options`` merged over them;
a time limit maps onto each plugin's own (``TIME_LIMIT_OPTIONS``).

The dense SQP methods (sqpmethod with qpOASES, qrsqp) decline NLPs of more than
``DENSE_MAX_VARIABLES`` variables (``Backend.skip``): their QP subproblems are solved with
dense n x n matrices, at a cost per SQP iteration that grows as n^3.

Convergence histories (``CasadiSolver.record``) come from CasADi's ``iteration_callback``,
which ipopt, sqpmethod (with qpOASES or hpipm) and qrsqp call once per iteration with the
iterate and its multipliers; fatrop and bonmin never call it, and their ``stats()`` hold no
per-iteration lists (ipopt's ``stats()["iterations"]`` has obj, inf_pr, inf_du, mu, ...;
sqpmethod's and qrsqp's none), so they give no history. The callback is set on a second
nlpsol built for the recording only: the timed solver never pays for it.
"""

from __future__ import annotations

import functools
import time

import numpy as np

from ocsuite.backend import SUCCESS_STATUSES, Convergence, NLPBackend, Profile, SolveResult

_QUIET_QPOASES = {"printLevel": "none", "error_on_fail": False}
# min_step_size 0: sqpmethod's default stops on an absolute step below 1e-10 even where the
# multipliers of that last QP leave the dual infeasibility above tol_du (a hot-started
# qpOASES returns such a step near active bounds); the next QP step corrects them. A
# problem whose Lagrange Hessian is indefinite declares a convexify_strategy itself
# (NLP.solver_options): qpOASES and hpipm need convex QPs
_SQP_COMMON = {"qpsol": "qpoases", "qpsol_options": _QUIET_QPOASES,
               "min_step_size": 0.0, "print_header": False,
               "print_iteration": False, "print_status": False, "error_on_fail": False}
_QRSQP_COMMON = {"qpsol_options": {"print_iter": False, "print_header": False, "print_info": False,
                                   "error_on_fail": False},
                 "print_header": False, "print_iteration": False, "error_on_fail": False}
_BONMIN_COMMON = {"bonmin.print_level": 0, "bonmin.bb_log_level": 0, "bonmin.nlp_log_level": 0,
                  "bonmin.sb": "yes"}
# fatrop and hpipm read the stage structure (N, nx, nu, ng) off the sparsity of the
# constraint Jacobian (structure_detection "auto"; hpipm when N, nx, nu, ng are not given):
# the formulation orders variables (x_k, u_k) and constraints (gap-closing x_{k+1} -
# F(x_k, u_k), then stage k's path constraints) stage by stage, and the ``equality`` flags
# tell fatrop which rows may close a gap
_FATROP_COMMON = {"structure_detection": "auto", "fatrop.print_level": 0}
# max_iter 500: an SQP on a convexified (inexact) Hessian converges linearly, so its budget
# is above sqpmethod's 200
_HPIPM_COMMON = {"qpsol": "hpipm", "qpsol_options": {"error_on_fail": False},
                 "max_iter": 500, "print_header": False,
                 "print_iteration": False, "print_status": False, "error_on_fail": False}
# settings profile -> nlpsol options per plugin, and the verification tolerance the
# profile is judged at (a factor on the instance file's): the one place options are mapped
PROFILES = {
    "default": Profile(tolerance_scale=1.0, options={
        "ipopt": {"ipopt.tol": 1e-8, "ipopt.constr_viol_tol": 1e-7, "ipopt.max_iter": 500},
        "sqpmethod": {**_SQP_COMMON, "tol_pr": 1e-8, "tol_du": 1e-8, "max_iter": 200},
        "qrsqp": {**_QRSQP_COMMON, "tol_pr": 1e-8, "tol_du": 1e-8, "max_iter": 200},
        "fatrop": {**_FATROP_COMMON, "fatrop.tol": 1e-6},
        "sqpmethod-hpipm": {**_HPIPM_COMMON, "tol_pr": 1e-8, "tol_du": 1e-8},
        "bonmin": {**_BONMIN_COMMON, "bonmin.tol": 1e-8, "bonmin.constr_viol_tol": 1e-7},
    }),
    "high_accuracy": Profile(tolerance_scale=1e-3, options={
        "ipopt": {"ipopt.tol": 1e-11, "ipopt.constr_viol_tol": 1e-10, "ipopt.max_iter": 2000},
        "sqpmethod": {**_SQP_COMMON, "tol_pr": 1e-11, "tol_du": 1e-11, "max_iter": 500},
        "qrsqp": {**_QRSQP_COMMON, "tol_pr": 1e-11, "tol_du": 1e-11, "max_iter": 500},
        # fatrop.tol bounds its unscaled KKT error (Ipopt's tol the scaled one), so it is looser
        # than ipopt.tol: at 1e-9 fatrop stalls at mu_min with the dual infeasibility near 1e-8
        # and stops (return_flag 2, StopAtTinyStep), as on the slider-planning transcription
        "fatrop": {**_FATROP_COMMON, "fatrop.tol": 1e-8},
        # with a convexified Hessian the SQP converges linearly and the absolute dual
        # infeasibility stalls near 1e-9 (line search at the rounding floor of f)
        "sqpmethod-hpipm": {**_HPIPM_COMMON, "tol_pr": 1e-11, "tol_du": 1e-9},
        "bonmin": {**_BONMIN_COMMON, "bonmin.tol": 1e-11, "bonmin.constr_viol_tol": 1e-10},
    }),
}
_BASE = {
    "ipopt": {"ipopt.print_level": 0, "ipopt.sb": "yes", "error_on_fail": False},
    "sqpmethod": {},
    "qrsqp": {},
    "fatrop": {"error_on_fail": False},
    "sqpmethod-hpipm": {},
    "bonmin": {"error_on_fail": False},
}
# options key -> the options that make the plugin stop itself at a time limit (seconds):
# the one place a time limit is mapped. Ipopt checks its wall clock once per iteration
# ("Maximum_WallTime_Exceeded"). Bonmin's time_limit bounds its branch and bound, which a
# continuous NLP never enters, so the Ipopt it drives gets max_wall_time too (Bonmin then
# reports MINLP_ERROR, read as time_limit once the limit has passed). fatrop has no time
# option (its convergence check tests only tol, the acceptable tolerance and max_iter;
# "fatrop.max_wall_time" is refused as not supported). sqpmethod and qrsqp have none either
# (qpOASES's CPUtime bounds one QP, not the SQP), and a deadline in CasADi's
# iteration_callback costs 0.35 ms a solve from Python, more than half of a 0.5 ms SQP
# solve of a point of eq. 10: the worker's hard timeout stops them
TIME_LIMIT_OPTIONS: dict[str, tuple[str, ...]] = {
    "ipopt": ("ipopt.max_wall_time",),
    "bonmin": ("bonmin.time_limit", "bonmin.max_wall_time"),
    "fatrop": (),
    "sqpmethod": (),
    "qrsqp": (),
    "sqpmethod-hpipm": (),
}
# variables above which the dense SQP methods decline an NLP (Backend.skip): one SQP
# iteration of sqpmethod with qpOASES took 0.02, 0.11 and 0.84 s at 102, 210 and 426
# variables of the slider-planning transcription (about n^3: some 10 s at 1000) and 8 s at
# 500 variables of a chain NLP, qrsqp 3.4 s at 426 of the transcription: above it a case
# cannot take the few dozen iterations an SQP needs within a timeout of minutes
DENSE_MAX_VARIABLES = 1000


def status_of(stats: dict) -> str:
    text = str(stats.get("return_status", ""))
    if stats.get("success"):
        return "feasible" if "Acceptable" in text else "optimal"
    lowered = text.lower()
    if "maximum_iterations" in lowered or "max_iter" in lowered or "maxiter" in lowered:
        return "max_iter"
    if "cputime" in lowered or "walltime" in lowered or "wall_time" in lowered:
        return "time_limit"  # Ipopt's Maximum_WallTime_Exceeded, Maximum_CpuTime_Exceeded
    if "infeasib" in lowered:
        return "infeasible"
    return "error"


# fatrop's IpSolverReturnFlag (fatrop/ip_algorithm/ip_algorithm.hpp), stats["fatrop"]["return_flag"]
_FATROP_FLAGS = ("Success", "MaxIterExceeded", "StopAtTinyStep", "StopAtAcceptablePoint",
                 "LocalInfeasibility", "FeasiblePointFound", "DivergingIterates",
                 "ErrorInStepComputation", "InvalidOption", "InternalError", "Unknown")


def failure_text(plugin: str, stats: dict) -> str:
    """The solver's own words for a failed solve: its return status and iterations."""
    text = f"{plugin}: {stats.get('return_status', '')} after {stats.get('iter_count')} iterations"
    flag = (stats.get("fatrop") or {}).get("return_flag")
    if isinstance(flag, int):
        name = _FATROP_FLAGS[flag] if 0 <= flag < len(_FATROP_FLAGS) else "?"
        text += f" (fatrop return_flag {flag}: {name})"
    return text


# the plugins that call nlpsol's iteration_callback once per iteration (CasADi 3.8)
LOGGING_PLUGINS = frozenset({"ipopt", "sqpmethod", "qrsqp"})


@functools.cache
def _iteration_log_class():
    """A ``casadi.Callback`` that keeps, per call, the time stamp and copies of the
    iterate (x, f, g, lam_x, lam_g), and how long it took itself (defined on first use:
    casadi is imported only where it is installed)."""
    import casadi as ca

    class IterationLog(ca.Callback):
        def __init__(self, name: str, nx: int, ng: int, np_: int):
            ca.Callback.__init__(self)
            self.sizes = {"x": nx, "f": 1, "g": ng, "lam_x": nx, "lam_g": ng, "lam_p": np_}
            self.clear()
            self.construct(name, {})

        def clear(self) -> None:
            self.stamps: list[float] = []
            self.entries: list[tuple] = []
            self.own_time = 0.0  # the callback's own time so far, left out of later stamps

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "ret"

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense(self.sizes[ca.nlpsol_out(i)], 1)

        def eval(self, arg):
            entered = time.perf_counter()
            self.stamps.append(entered - self.own_time)
            self.entries.append(tuple(np.array(a, dtype=float).reshape(-1) for a in arg[:5]))
            self.own_time += time.perf_counter() - entered
            return [0]

    return IterationLog


class _Recorder:
    """A second nlpsol of the same formulation and options, with the iteration log as its
    ``iteration_callback``, and the gradient of the Lagrangian for the dual infeasibility."""

    def __init__(self, plugin: str, nlp: dict, opts: dict, formulation):
        import casadi as ca

        nx, ng, np_ = (int(formulation.x.numel()), int(formulation.g.numel()), int(formulation.p.numel()))
        self.log = _iteration_log_class()(f"ocsuite_{plugin}_log", nx, ng, np_)
        self.solver = ca.nlpsol(f"ocsuite_{plugin}_logged", plugin, nlp, {**opts, "iteration_callback": self.log})
        symbol = type(formulation.x)
        lam_g, lam_x = symbol.sym("lam_g", ng), symbol.sym("lam_x", nx)
        lagrangian = formulation.f + ca.dot(lam_g, formulation.g) if ng else formulation.f
        self.lagrangian_gradient = ca.Function("ocsuite_lagrangian_gradient", [formulation.x, formulation.p, lam_g, lam_x],
                                               [ca.gradient(lagrangian, formulation.x) + lam_x])


def time_limit_options(options_key: str, time_limit_s: float | None) -> dict:
    """The options that stop a plugin at ``time_limit_s`` seconds (none without a limit, or
    for a plugin without one)."""
    if time_limit_s is None:
        return {}
    return {name: float(time_limit_s) for name in TIME_LIMIT_OPTIONS.get(options_key, ())}


class CasadiSolver:
    def __init__(self, plugin: str, options_key: str, formulation, options: dict, time_limit_s: float | None = None):
        import casadi as ca

        self.plugin = plugin
        self.f = formulation
        limit = time_limit_options(options_key, time_limit_s)
        # only a plugin that stops itself can have run into its limit
        self.time_limit_s = time_limit_s if limit else None
        opts = {"print_time": False, "record_time": True, **_BASE[options_key], **options, **limit}
        if plugin == "fatrop":
            opts["equality"] = [bool(e) for e in formulation.lbg == formulation.ubg]
        nlp = {"x": formulation.x, "p": formulation.p, "f": formulation.f, "g": formulation.g}
        self._nlp, self._opts = nlp, opts
        self._recorder: _Recorder | None = None
        self.solver = ca.nlpsol(f"ocsuite_{plugin}", plugin, nlp, opts)

    def _arguments(self, data) -> dict:
        f = self.f
        lbx = f.lbx if data.lbx is None else data.lbx
        ubx = f.ubx if data.ubx is None else data.ubx
        return {"x0": data.x0, "p": data.p, "lbx": lbx, "ubx": ubx, "lbg": f.lbg, "ubg": f.ubg}

    def record(self, data) -> Convergence | None:
        """The case's convergence history, from a second solver built with the iteration
        log (None for a plugin that never calls it). It solves the case once unlogged, then
        logs a second solve: that one starts from the state the timed repeats start from
        (a hot-started qpOASES: the case's own working set) with warm caches."""
        if self.plugin not in LOGGING_PLUGINS:
            return None
        if self._recorder is None:
            self._recorder = _Recorder(self.plugin, self._nlp, self._opts, self.f)
        recorder, arguments = self._recorder, self._arguments(data)
        recorder.solver(**arguments)
        recorder.log.clear()
        started = time.perf_counter()
        recorder.solver(**arguments)
        log = recorder.log
        if not log.entries:
            return None
        lbx, ubx = (np.broadcast_to(np.asarray(arguments[k], dtype=float).reshape(-1), (self.f.x.numel(),))
                    for k in ("lbx", "ubx"))
        lbg, ubg = (np.asarray(self.f.lbg, dtype=float).reshape(-1), np.asarray(self.f.ubg, dtype=float).reshape(-1))
        primal, dual = [], []
        for x, _, g, lam_x, lam_g in log.entries:
            violation = np.concatenate([lbx - x, x - ubx, lbg - g, g - ubg])
            primal.append(max(0.0, float(np.max(violation))) if violation.size else 0.0)
            gradient = np.asarray(recorder.lagrangian_gradient(x, data.p, lam_g, lam_x), dtype=float).reshape(-1)
            dual.append(float(np.max(np.abs(gradient))) if gradient.size else 0.0)
        iterations = recorder.solver.stats().get("iter_count")
        return Convergence(
            iterates=np.vstack([entry[0] for entry in log.entries]),
            solver_objective=np.array([float(entry[1][0]) for entry in log.entries]),
            primal_infeasibility=np.array(primal), dual_infeasibility=np.array(dual),
            time_s=np.array(log.stamps) - started,
            iterations=int(iterations) if iterations is not None else None)

    def call(self, data) -> dict:
        """The nlpsol call alone (what the worker times; see :class:`ocsuite.backend.BuiltSolver`)."""
        return self.solver(**self._arguments(data))

    def solve(self, data) -> SolveResult:
        return self.result(self.call(data))

    def result(self, sol: dict) -> SolveResult:
        """The last call's answer and statistics mapped onto a :class:`SolveResult`."""
        try:
            stats = self.solver.stats()
        except RuntimeError as err:  # sqpmethod after some failed QPs: "basic_string: construction from null"
            return SolveResult(x=None, status="error", backend_status="", message=f"{self.plugin}: stats() failed: {err}")
        iterations = stats.get("iter_count")
        status = status_of(stats)
        elapsed = stats.get("t_wall_total")
        if (status not in SUCCESS_STATUSES and self.time_limit_s is not None and elapsed is not None
                and elapsed >= self.time_limit_s):
            status = "time_limit"  # Bonmin's MINLP_ERROR after its Ipopt stopped at the limit
        return SolveResult(
            x=np.asarray(sol["x"], dtype=float).reshape(-1),
            status=status,
            backend_status=str(stats.get("return_status", "")),
            iterations=int(iterations) if iterations is not None else None,
            backend_time_s=stats.get("t_wall_total"),
            message="" if status in SUCCESS_STATUSES else failure_text(self.plugin, stats),
        )


class CasadiNLPBackend(NLPBackend):
    packages = ("casadi",)
    profiles = PROFILES

    def __init__(self, plugin: str, name: str | None = None, kinds: tuple[str, ...] = ("nlp", "nlp-sequence"),
                 warm_start: bool = False, max_variables: int | None = None):
        self.plugin = plugin
        self.options_key = name or plugin
        self.name = f"casadi-{name or plugin}"
        self.kinds = kinds
        self.warm_start = warm_start
        self.max_variables = max_variables

    def available(self) -> bool:
        if not super().available():
            return False
        import casadi as ca

        return bool(ca.has_nlpsol(self.plugin))

    def build_nlp(self, nlp, settings: str, time_limit_s: float | None = None) -> CasadiSolver:
        return CasadiSolver(self.plugin, self.options_key, nlp, self.options_for(nlp, settings), time_limit_s)


SPARSE = ("nlp", "nlp-sequence", "ocp")
BACKENDS = [
    CasadiNLPBackend("ipopt", kinds=SPARSE),
    # dense QP subproblems (qpOASES, QRQP): NLPs of at most DENSE_MAX_VARIABLES variables.
    # qpOASES hot-starts every QP from the working set of the previous one, across calls of
    # the solver too
    CasadiNLPBackend("sqpmethod", warm_start=True, max_variables=DENSE_MAX_VARIABLES),
    CasadiNLPBackend("qrsqp", max_variables=DENSE_MAX_VARIABLES),
    CasadiNLPBackend("bonmin", kinds=SPARSE),
    # stage-structured solvers: only formulations of kind "ocp"
    CasadiNLPBackend("fatrop", kinds=("ocp",)),
    CasadiNLPBackend("sqpmethod", name="sqpmethod-hpipm", kinds=("ocp",)),
]

# each backend's colour in every figure of every report: an entry of ocsuite.plotting.PALETTE
# that no other backend has, kept for good (a new backend takes an unused one)
COLOURS = {
    "casadi-bonmin": "#1f77b4",
    "casadi-fatrop": "#ff7f0e",
    "casadi-ipopt": "#2ca02c",
    "casadi-qrsqp": "#8c564b",
    "casadi-sqpmethod": "#e377c2",
    "casadi-sqpmethod-hpipm": "#7f7f7f",
}
for _backend in BACKENDS:
    _backend.colour = COLOURS.get(_backend.name, "")
