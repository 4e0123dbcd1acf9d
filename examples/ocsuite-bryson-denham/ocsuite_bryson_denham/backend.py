"""A backend family of the example: CasADi's Ipopt behind ocsuite's backend interface.

A family is a module with a ``BACKENDS`` list, registered under the entry-point group
``ocsuite.backends`` (``pyproject.toml``). Each backend names the formulation kinds it
accepts, never a problem: ``example-ipopt`` solves any ``nlp``, ``nlp-sequence`` (through
:class:`~ocsuite.backend.NLPBackend`) or ``ocp`` formulation of any registered problem.
``PROFILES`` maps each settings profile to the solver's options and to the factor on the
instance file's verification tolerances that the profile is judged at.
"""

from __future__ import annotations

import numpy as np

from ocsuite.backend import NLPBackend, Profile, SolveResult

PROFILES = {
    "default": Profile(tolerance_scale=1.0, options={"ipopt": {"ipopt.tol": 1e-8, "ipopt.constr_viol_tol": 1e-8,
                                                               "ipopt.max_iter": 500}}),
    "high_accuracy": Profile(tolerance_scale=1e-3, options={"ipopt": {"ipopt.tol": 1e-11, "ipopt.constr_viol_tol": 1e-11,
                                                                      "ipopt.max_iter": 2000}}),
}
#: Ipopt's return status -> the suite's status (anything else is an error)
STATUS = {
    "Solve_Succeeded": "optimal",
    "Solved_To_Acceptable_Level": "feasible",
    "Infeasible_Problem_Detected": "infeasible",
    "Maximum_Iterations_Exceeded": "max_iter",
    "Maximum_CpuTime_Exceeded": "time_limit",
    "Maximum_WallTime_Exceeded": "time_limit",
}


class IpoptSolver:
    """One nlpsol built per formulation; ``solve`` takes an instance's parameters and start."""

    def __init__(self, nlp, options: dict):
        import casadi as ca

        self.nlp = nlp
        quiet = {"print_time": False, "record_time": True, "error_on_fail": False, "ipopt.print_level": 0, "ipopt.sb": "yes"}
        self.solver = ca.nlpsol("example_ipopt", "ipopt", {"x": nlp.x, "p": nlp.p, "f": nlp.f, "g": nlp.g}, {**quiet, **options})

    def solve(self, data) -> SolveResult:
        nlp = self.nlp
        solution = self.solver(x0=data.x0, p=data.p, lbx=nlp.lbx if data.lbx is None else data.lbx,
                               ubx=nlp.ubx if data.ubx is None else data.ubx, lbg=nlp.lbg, ubg=nlp.ubg)
        stats = self.solver.stats()
        text = str(stats.get("return_status", ""))
        status = STATUS.get(text, "error")
        return SolveResult(x=np.asarray(solution["x"], dtype=float).reshape(-1), status=status, backend_status=text,
                           iterations=stats.get("iter_count"), backend_time_s=stats.get("t_wall_total"),
                           message="" if status in ("optimal", "feasible") else f"ipopt: {text}")


class ExampleIpopt(NLPBackend):
    name = "example-ipopt"
    kinds = ("nlp", "nlp-sequence", "ocp")
    packages = ("casadi",)  # available() is False where these cannot be imported
    profiles = PROFILES
    options_key = "ipopt"

    def build_nlp(self, nlp, settings: str) -> IpoptSolver:
        return IpoptSolver(nlp, self.options(settings))


BACKENDS = [ExampleIpopt()]
