"""The Bryson-Denham problem (Bryson, Denham and Dreyfus 1963; Bryson and Ho 1975,
Section 3.11), a double integrator with a state constraint:

    minimise    J = 1/2 int_0^1 u(t)^2 dt
    subject to  x' = v,  v' = u,
                x(0) = x(1) = 0,  v(0) = 1,  v(1) = -1,
                x(t) <= l.

For l <= 1/6 the constraint is active on [3l, 1 - 3l]; on the first arc the optimal control
is u*(t) = -2/(3l) (1 - t/(3l)), zero on the constrained arc, symmetric on the last one,
and the optimum is J* = 4/(9l).

Transcription: N steps of h = 1/N with u piecewise constant, u = u_k on [t_k, t_{k+1}],
and the exact double-integrator step

    x_{k+1} = x_k + h v_k + h^2/2 u_k,    v_{k+1} = v_k + h u_k,

so that J_N = h/2 sum_k u_k^2 is exact for the discrete control. Two formulations:

- ``transcription`` (kind ``ocp``): the decision vector is stage ordered,
  w = (x_0, v_0, u_0, x_1, v_1, u_1, ..., x_N, v_N); stage k's rows are its gaps
  s_{k+1} - F(s_k, u_k) (s = (x, v)), then its path constraint x_k - l <= 0 (k >= 1); the
  boundary conditions are bounds. l is the parameter p, so every instance with the same N
  shares one built solver.
- ``shooting`` (kind ``nlp``): the decision vector is u alone; the states are the
  step's explicit functions of u, with x_N = 0, v_N = -1 and x_k <= l as constraints.

The discretisation tolerance. A piecewise-constant control cannot follow the linear part
of u*: on each arc of length 3l its slope is 2/(9 l^2), and what is left of it after
taking interval means costs 1/2 (2/(9 l^2))^2 h^2/12 per unit time. Over the two arcs that
is the leading term of the discretisation error,

    J_N - J*  ~  J* (h / (6 l))^2,

which the bundled grids follow to within 5% (l = 1/9: N = 50 gives 0.96, N = 200 0.99
of it). :func:`verify` accepts |J - J*| <= 2 J* (h/(6l))^2 + objective_rtol J*: twice
the leading term, for the higher-order terms and grids on which 3l is no multiple of h,
plus the solver's share from the ``tolerances`` table.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ocsuite.formulation import NLP, NLPData, Verification
from ocsuite.problems.base import Problem
from ocsuite.problems.instances import Instance, check_count, file_schema, merged_instances

NAME = "bryson_denham"
FORMULATION_KINDS = {"transcription": frozenset({"ocp"}), "shooting": frozenset({"nlp"})}
START = (0.0, 1.0)  # x(0), v(0)
END = (0.0, -1.0)  # x(1), v(1)
_positive = {"type": "number", "exclusiveMinimum": 0}
SCHEMA = file_schema(NAME, {
    "name": {"type": "string", "minLength": 1},
    "description": {"type": "string"},
    # the closed form J* = 4/(9l) holds for l <= 1/6
    "l": {"type": "number", "exclusiveMinimum": 0, "maximum": 1.0 / 6.0},
    "steps": {"type": "integer", "minimum": 2},
    "tolerances": {"type": "object", "additionalProperties": False,
                   "required": ["gap", "boundary", "path", "objective_rtol"],
                   "properties": {"gap": _positive, "boundary": _positive, "path": _positive, "objective_rtol": _positive}},
})


def optimal_cost(l: float) -> float:
    """J* = 4/(9l), the optimum of the continuous problem for l <= 1/6."""
    return 4.0 / (9.0 * l)


def discretisation_bound(l: float, steps: int) -> float:
    """The accepted relative distance of J_N from J*: twice the leading term (h/(6l))^2."""
    return 2.0 * (1.0 / (steps * 6.0 * l)) ** 2


def step(x, v, u, h: float):
    """The exact double-integrator step over h with the control held at u."""
    return x + h * v + 0.5 * h * h * u, v + h * u


def simulate(u: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The node states (x_k, v_k), k = 0..N, reached from the start under the controls u_k."""
    x, v = [START[0]], [START[1]]
    for control in u:
        nx, nv = step(x[-1], v[-1], control, h)
        x.append(nx)
        v.append(nv)
    return np.array(x), np.array(v)


def split_transcription(w: np.ndarray, steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, v, u) of a stage-ordered decision vector (x_0, v_0, u_0, ..., x_N, v_N)."""
    stages = np.append(w, np.nan).reshape(steps + 1, 3)  # the last stage has no control
    return stages[:, 0], stages[:, 1], stages[:-1, 2]


def variable_count(formulation: str, steps: int) -> int:
    return 3 * steps + 2 if formulation == "transcription" else steps


def build_transcription(steps: int, key: str) -> NLP:
    import casadi as ca

    h = 1.0 / steps
    w, p = ca.SX.sym("w", variable_count("transcription", steps)), ca.SX.sym("l", 1)
    rows, lbg, ubg = [], [], []
    for k in range(steps):
        x, v, u = w[3 * k], w[3 * k + 1], w[3 * k + 2]
        nx, nv = step(x, v, u, h)
        rows += [w[3 * k + 3] - nx, w[3 * k + 4] - nv]  # the gaps: +1 on x_{k+1}, v_{k+1}
        lbg += [0.0, 0.0]
        ubg += [0.0, 0.0]
        if k >= 1:  # x_0 = 0 is a bound
            rows.append(x - p[0])
            lbg.append(-np.inf)
            ubg.append(0.0)
    lbx, ubx = np.full(w.numel(), -np.inf), np.full(w.numel(), np.inf)
    first, last = [0, 1], [3 * steps, 3 * steps + 1]
    lbx[first] = ubx[first] = START
    lbx[last] = ubx[last] = END
    f = 0.5 * h * ca.sumsqr(w[2:3 * steps:3])
    return NLP(key=key, x=w, p=p, f=f, g=ca.vertcat(*rows), lbx=lbx, ubx=ubx, lbg=np.array(lbg), ubg=np.array(ubg),
               kind="ocp")


def build_shooting(steps: int, key: str) -> NLP:
    import casadi as ca

    h = 1.0 / steps
    u, p = ca.SX.sym("u", steps), ca.SX.sym("l", 1)
    x, v = ca.SX(START[0]), ca.SX(START[1])
    path = []
    for k in range(steps):
        if k >= 1:
            path.append(x - p[0])
        x, v = step(x, v, u[k], h)
    g = ca.vertcat(x, v, *path)
    lbg = np.array([*END, *np.full(len(path), -np.inf)])
    ubg = np.array([*END, *np.zeros(len(path))])
    return NLP(key=key, x=u, p=p, f=0.5 * h * ca.sumsqr(u), g=g, lbx=np.full(steps, -np.inf), ubx=np.full(steps, np.inf),
               lbg=lbg, ubg=ubg, kind="nlp")


def unconstrained_guess(formulation: str, steps: int) -> np.ndarray:
    """The optimum without the state constraint, u = -2, x = t - t^2, v = 1 - 2t: a start point
    that meets the dynamics and the boundary conditions."""
    u = np.full(steps, -2.0)
    if formulation == "shooting":
        return u
    x, v = simulate(u, 1.0 / steps)
    return np.column_stack([x, v, np.append(u, np.nan)]).reshape(-1)[:-1]


def _refused() -> Verification:
    """An answer of the wrong size, or not finite: nothing to recompute."""
    return Verification(verified=False, objective=float("nan"), primal_residual=float("inf"), metrics={})


def verify(instance: Instance, formulation: str, w, data=None) -> Verification:
    """The answer checked by the model: the states recomputed from it, the gaps, the
    boundary conditions, the path constraint, and J compared with 4/(9l)."""
    d = instance.data
    l, steps, tol = float(d["l"]), int(d["steps"]), d["tolerances"]
    h = 1.0 / steps
    w = np.asarray(w, dtype=float).reshape(-1)
    if w.size != variable_count(formulation, steps) or not np.all(np.isfinite(w)):
        return _refused()
    if formulation == "transcription":
        x, v, u = split_transcription(w, steps)
        nx, nv = step(x[:-1], v[:-1], u, h)
        gap = float(np.max(np.abs(np.concatenate([x[1:] - nx, v[1:] - nv]))))
    else:
        u = w
        x, v = simulate(u, h)
        gap = 0.0
    boundary = float(np.max(np.abs([x[0] - START[0], v[0] - START[1], x[-1] - END[0], v[-1] - END[1]])))
    path = max(0.0, float(np.max(x - l)))
    objective = 0.5 * h * float(np.sum(u ** 2))
    best = optimal_cost(l)
    error = (objective - best) / best
    bound = discretisation_bound(l, steps)
    verified = (gap <= tol["gap"] and boundary <= tol["boundary"] and path <= tol["path"]
                and abs(error) <= bound + tol["objective_rtol"])
    t = np.linspace(0.0, 1.0, steps + 1)
    return Verification(verified=bool(verified), objective=objective, primal_residual=max(gap, boundary, path),
                        metrics={"objective_error": error, "discretisation_bound": bound, "max_gap": gap,
                                 "boundary_error": boundary, "path_violation": path},
                        artifacts={"t": t, "x": x, "v": v, "u": u})


class BrysonDenham(Problem):
    """The Problem interface, member by member (README.md)."""

    name = NAME
    formulation_version = 1
    motion_kind = "none"  # nothing for a smoother: the answer is no robot motion
    schema = SCHEMA
    instance_files = ("bryson_denham.toml",)
    package_dir = Path(__file__).resolve().parent
    paper = "Bryson, Denham and Dreyfus 1963; Bryson and Ho 1975"
    smoke_instance = "ninth-N50"

    def expand(self, doc: dict, source: str) -> list[Instance]:
        instances = []
        for where, raw, merged in merged_instances(doc, source, ("l", "steps", "tolerances")):
            check_count(source, where + ["steps"], merged["steps"], "points")
            instances.append(Instance(self.name, raw["name"], {k: v for k, v in merged.items() if k != "name"}, source))
        return instances

    def formulations(self, instance: Instance) -> tuple[str, ...]:
        return tuple(FORMULATION_KINDS)

    def formulation_kinds(self, formulation: str) -> frozenset[str]:
        return FORMULATION_KINDS[formulation]

    def formulation_key(self, instance: Instance, formulation: str) -> str:
        return f"{self.name}:{formulation}:N={instance.data['steps']}"  # l is a parameter

    def objective_sense(self, instance: Instance) -> str:
        return "min"

    def build(self, instance: Instance, formulation: str) -> NLP:
        builder = build_transcription if formulation == "transcription" else build_shooting
        return builder(int(instance.data["steps"]), self.formulation_key(instance, formulation))

    def data(self, instance: Instance, formulation: str, reference=None) -> NLPData:
        return NLPData(p=np.array([float(instance.data["l"])]), x0=unconstrained_guess(formulation, int(instance.data["steps"])))

    def verify(self, instance: Instance, formulation: str, x, data=None) -> Verification:
        return verify(instance, formulation, x, data)


PROBLEM = BrysonDenham()
