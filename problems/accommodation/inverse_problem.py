"""The nearest mechanically implementable task-space accommodation (Goswami and Peshkin, Sections 3-5).

Given a target task-space matrix A_t* and a wrist (joint-from-task Jacobian J), find
basis coefficients alpha >= 0 (optionally alpha <= a per-damper bound: range-limited
dampers, Section 5) of the dominant joint-space matrix A_j = sum alpha_i A_i (eq. 4)
whose task-space image J^-1 A_j J^-T (eq. 15) is nearest to A_t* in the weighted
Frobenius norm: a bounded least-squares problem, i.e. a QP.

The residual is taken over the upper triangle, off-diagonal entries weighted by sqrt(2),
so that its norm is the (weighted) Frobenius norm of the difference. Verification
recomputes everything from alpha with the model and computes the QP's KKT residuals
itself (never the solver's):

- primal: the largest bound violation, over max(1, |alpha|_inf);
- dual: the natural residual |alpha - proj(alpha - (P alpha + q))|_inf, over max(1, |q|_inf);
- complementarity: the largest |g_i| times the distance of alpha_i to the bound that g_i
  pushes against (g = P alpha + q), over max(1, |q|_inf max(1, |alpha|_inf)).

With range-limited dampers the suite also measures the largest scale s of the target
that the bounded network implements exactly (:func:`scale_limit`, an LP it solves itself)
and its closed form a_max / (largest damper of eqs. 2-3 for J A_t* J^T, eq. 16;
:func:`problems.accommodation.model.range_limited_scale`).

A ``schedule`` instance moves the task point along a segment under a uniform time law
(for example a peg tip advancing during insertion); one block-diagonal QP holds every
point, and the damper values along the path are a trajectory for a smoother under the
valve limits of the instance.
"""

from __future__ import annotations

from pathlib import Path

import math

import numpy as np

from ocsuite.problems.accommodation import model
from ocsuite.problems.base import Problem
from ocsuite.errors import InputError
from ocsuite.formulation import QP, PathMotion, SampledTrajectory, Verification
from ocsuite.problems.instances import Instance, check_count, file_schema, key_path, merged_instances

NAME = "inverse_accommodation"
# bump when the model, a formulation or the verification changes: rows carry it in formulation_version
FORMULATION_VERSION = 2
MOTION_KIND = "path"
WRISTS = {"planar": 3, "stewart": 6, "parallel-2dof": 2}

_number = {"type": "number"}
_positive = {"type": "number", "exclusiveMinimum": 0}
_pair = {"type": "array", "items": _number, "minItems": 2, "maxItems": 2}
_matrix = {"type": "array", "minItems": 1, "items": {"type": "array", "minItems": 1, "items": _number}}
INSTANCE_PROPERTIES = {
    "name": {"type": "string", "minLength": 1},
    "description": {"type": "string"},
    "wrist": {"enum": list(WRISTS)},
    "point": _pair,
    "target": _matrix,
    "target_diagonal": {"type": "array", "minItems": 2, "items": _number},
    "random_target": {"type": "object", "additionalProperties": False, "required": ["seed", "count"],
                      "properties": {"seed": {"type": "integer", "minimum": 0},
                                     "count": {"type": "integer", "minimum": 1},
                                     "eigenvalue_range": _pair}},
    "weights": _matrix,
    "damper_upper_bound": _number,
    "schedule": {"type": "object", "additionalProperties": False,
                 "required": ["to", "points", "duration_s"],
                 "properties": {"to": _pair, "points": {"type": "integer", "minimum": 2},
                                "duration_s": _positive}},
    "valve_limits": {"type": "object", "additionalProperties": False,
                     "required": ["max_rate", "max_acceleration", "max_jerk", "sample_rate_hz"],
                     "properties": {"max_rate": _positive, "max_acceleration": _positive,
                                    "max_jerk": _positive, "sample_rate_hz": _positive}},
    "tolerances": {"type": "object", "additionalProperties": False, "required": ["kkt", "bounds"],
                   "properties": {"kkt": _positive, "bounds": _positive}},
}
SCHEMA = file_schema(NAME, INSTANCE_PROPERTIES)


# -- instances -----------------------------------------------------------------------------------
def _fail(source: str, where: list, expected: str) -> InputError:
    return InputError(f"{source}: {key_path(where)}: {expected}")


def jacobian(wrist: str, point) -> np.ndarray:
    """Joint-from-task Jacobian of a wrist at a task point."""
    if wrist == "planar":
        return model.planar_wrist_jacobian(*point)
    if wrist == "stewart":
        return model.stewart_wrist_jacobian()
    return np.linalg.inv(model.parallel_2dof_task_from_joint(*point))


def _random_psd(n: int, seed: int, low: float, high: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return Q @ np.diag(rng.uniform(low, high, n)) @ Q.T


def _checked_matrix(value, n: int, source: str, where: list, name: str) -> np.ndarray:
    if not all(isinstance(row, list) and len(row) == len(value) for row in value):
        raise _fail(source, where, f"expected a square matrix (every row as long as the number of rows, {n} for this wrist)")
    arr = np.asarray(value, dtype=float)
    if name == "target":
        try:
            model.as_square(arr, name)
        except ValueError as err:
            raise _fail(source, where, str(err).split(": ", 1)[1]) from None
    if arr.shape != (n, n):
        raise _fail(source, where, f"expected a {n} x {n} matrix for this wrist, got shape {arr.shape}")
    if name == "weights" and np.any(arr < 0):
        raise _fail(source, where, "expected non-negative weights")
    return arr


def expand(doc: dict, source: str) -> list[Instance]:
    out: list[Instance] = []
    for where, raw, inst in merged_instances(doc, source, ("wrist", "tolerances")):
        wrist = inst["wrist"]
        n = WRISTS[wrist]
        if wrist != "stewart" and "point" not in inst:
            raise _fail(source, where + ["point"], f"required for the {wrist} wrist")
        point = [float(v) for v in inst.get("point", [0.0, 0.0])]
        try:
            jacobian(wrist, point)
            model.as_jacobian(jacobian(wrist, point), n)
        except (ValueError, np.linalg.LinAlgError) as err:
            raise _fail(source, where + ["point"], f"expected a nonsingular wrist configuration ({err})") from None
        sources = [k for k in ("target", "target_diagonal", "random_target") if k in inst]
        if len(sources) != 1:
            raise _fail(source, where, "expected exactly one of 'target', 'target_diagonal', 'random_target'")
        if "damper_upper_bound" in inst and inst["damper_upper_bound"] <= 0:
            raise _fail(source, where + ["damper_upper_bound"], f"expected a positive accommodation bound, got {inst['damper_upper_bound']}")
        weights = _checked_matrix(inst["weights"], n, source, where + ["weights"], "weights") if "weights" in inst else np.ones((n, n))
        if "schedule" in inst and "valve_limits" not in inst:
            raise _fail(source, where + ["valve_limits"], "required with a schedule")
        if "schedule" in inst:
            check_count(source, where + ["schedule", "points"], inst["schedule"]["points"], "points")
        if "target" in inst:
            targets = [(raw["name"], _checked_matrix(inst["target"], n, source, where + ["target"], "target"))]
        elif "target_diagonal" in inst:
            diag = np.asarray(inst["target_diagonal"], dtype=float)
            if diag.shape != (n,) or np.any(diag < 0):
                raise _fail(source, where + ["target_diagonal"], f"expected {n} non-negative entries, got {inst['target_diagonal']}")
            targets = [(raw["name"], np.diag(diag))]
        else:
            spec = inst["random_target"]
            low, high = spec.get("eigenvalue_range", [0.5, 5.0])
            if not 0 <= low < high:
                raise _fail(source, where + ["random_target", "eigenvalue_range"], f"expected 0 <= low < high, got [{low}, {high}] (reversed range)")
            count = check_count(source, where + ["random_target", "count"], spec["count"], "instances")
            targets = [(f"{raw['name']}/seed={spec['seed'] + k}", _random_psd(n, spec["seed"] + k, low, high))
                       for k in range(count)]
        for name, target in targets:
            if not np.any((weights != 0) & (target != 0)):
                raise _fail(source, where + [sources[0]], "expected a non-zero (weighted) target matrix")
            if np.min(np.linalg.eigvalsh(target)) < -1e-12 * max(1.0, np.abs(target).max()):
                raise _fail(source, where + [sources[0]], "expected a positive semidefinite target (an accommodation matrix)")
            data = {
                "wrist": wrist, "n": n, "point": point, "target": target.tolist(),
                "weights": weights.tolist(),
                "damper_upper_bound": inst.get("damper_upper_bound"),
                "schedule": inst.get("schedule"), "valve_limits": inst.get("valve_limits"),
                "tolerances": inst["tolerances"], "description": inst.get("description", ""),
            }
            out.append(Instance(NAME, name, data, source))
    return out


# -- the QP ---------------------------------------------------------------------------------------
def formulations(instance: Instance) -> list[str]:
    return ["nearest"]


def formulation_kinds(formulation: str) -> frozenset[str]:
    return frozenset({"qp", "least-squares"})


def objective_sense(instance: Instance) -> str:
    return "min"


def formulation_key(instance: Instance, formulation: str) -> str:
    return f"{NAME}:{instance.source}:{instance.name}"


def points(instance: Instance) -> np.ndarray:
    """Task points: one, or the schedule's points from ``point`` to ``schedule.to``."""
    d = instance.data
    if not d["schedule"]:
        return np.array([d["point"]], dtype=float)
    s = np.linspace(0.0, 1.0, d["schedule"]["points"])[:, None]
    return np.asarray(d["point"]) + s * (np.asarray(d["schedule"]["to"]) - np.asarray(d["point"]))


def _upper_indices(n: int):
    rows, cols = np.triu_indices(n)
    scale = np.where(rows == cols, 1.0, math.sqrt(2.0))
    return rows, cols, scale


def least_squares_block(n: int, J: np.ndarray, target: np.ndarray, weights: np.ndarray):
    """(M, y) with |M alpha - y| the weighted Frobenius distance of J^-1 A_j(alpha) J^-T to the target."""
    rows, cols, scale = _upper_indices(n)
    w = weights[rows, cols] * scale
    Jinv = np.linalg.inv(J)
    images = np.einsum("ij,bjk,lk->bil", Jinv, model.dominant_basis(n), Jinv)
    M = (images[:, rows, cols] * w).T
    return M, target[rows, cols] * w


def alpha_bounds(instance: Instance) -> np.ndarray | None:
    """alpha_i <= a_max for the dampers a_i = alpha_i, alpha_(ik,+/-) <= a_max / 2 for the arms
    a_ik = 2 alpha_(ik,+/-) (:func:`problems.accommodation.network_dampers`)."""
    d = instance.data
    if d["damper_upper_bound"] is None:
        return None
    n = d["n"]
    single = np.concatenate([np.full(n, d["damper_upper_bound"]), np.full(n * n - n, d["damper_upper_bound"] / 2.0)])
    return np.tile(single, len(points(instance)))


def build(instance: Instance, formulation: str) -> QP:
    d = instance.data
    n = d["n"]
    blocks = [least_squares_block(n, jacobian(d["wrist"], pt), np.asarray(d["target"]), np.asarray(d["weights"]))
              for pt in points(instance)]
    size = n * n * len(blocks)
    M = np.zeros((sum(b[0].shape[0] for b in blocks), size))
    row = 0
    for k, (Mk, _) in enumerate(blocks):
        M[row:row + Mk.shape[0], k * n * n:(k + 1) * n * n] = Mk
        row += Mk.shape[0]
    y = np.concatenate([b[1] for b in blocks])
    return QP(key=formulation_key(instance, formulation), P=M.T @ M, q=-M.T @ y,
              lb=np.zeros(size), ub=alpha_bounds(instance), least_squares=(M, y))


def data(instance: Instance, formulation: str) -> None:
    return None  # the QP carries every number


# -- verification -----------------------------------------------------------------------------------
def kkt_residuals(qp: QP, x: np.ndarray) -> dict:
    """Primal, dual and complementarity residuals of a bound-constrained QP (module docstring)."""
    lb = qp.lb if qp.lb is not None else np.full_like(x, -np.inf)
    ub = qp.ub if qp.ub is not None else np.full_like(x, np.inf)
    g = qp.P @ x + qp.q
    scale_x = max(1.0, float(np.max(np.abs(x))))
    scale_q = max(1.0, float(np.max(np.abs(qp.q))))
    primal = float(max(0.0, np.max(lb - x), np.max(x - ub))) / scale_x
    dual = float(np.max(np.abs(x - np.clip(x - g, lb, ub)))) / scale_q
    with np.errstate(invalid="ignore"):
        comp = np.maximum(np.maximum(g, 0.0) * np.nan_to_num(x - lb, posinf=0.0),
                          np.maximum(-g, 0.0) * np.nan_to_num(ub - x, posinf=0.0))
    return {"kkt_primal": primal, "kkt_dual": dual,
            "kkt_complementarity": float(np.max(np.abs(comp))) / (scale_q * scale_x)}


def scale_limit(instance: Instance) -> float:
    """The largest s for which s A_t* is implemented exactly within the damper bounds: the LP
    max s s.t. M alpha = s y, 0 <= alpha <= bounds (M, y of :func:`least_squares_block`),
    solved by the suite (HiGHS through scipy), single-point range-limited instances only."""
    from scipy.optimize import linprog

    qp = build(instance, "nearest")
    M, y = qp.least_squares
    size = M.shape[1]
    cost = np.zeros(size + 1)
    cost[-1] = -1.0
    result = linprog(cost, A_eq=np.hstack([M, -y[:, None]]), b_eq=np.zeros(len(y)),
                     bounds=[(0.0, float(u)) for u in qp.ub] + [(0.0, None)], method="highs")
    return float(result.x[-1]) if result.status == 0 else math.nan


def split(instance: Instance, x: np.ndarray) -> np.ndarray:
    n = instance.data["n"]
    return np.asarray(x, dtype=float).reshape(-1, n * n)


def accommodation_error(instance: Instance, alpha: np.ndarray, point) -> tuple[float, float, np.ndarray]:
    """(residual, relative error, A_j) of basis coefficients at a task point, by the model."""
    d = instance.data
    n = d["n"]
    A_j = np.tensordot(alpha, model.dominant_basis(n), axes=1)
    A_t = model.forward_accommodation(A_j, jacobian(d["wrist"], point))
    target, w = np.asarray(d["target"]), np.asarray(d["weights"])
    residual = float(np.linalg.norm(w * (A_t - target)))
    return residual, residual / float(np.linalg.norm(w * target)), A_j


def verify(instance: Instance, formulation: str, x: np.ndarray) -> Verification:
    d = instance.data
    n = d["n"]
    qp = build(instance, formulation)
    kkt = kkt_residuals(qp, np.asarray(x, dtype=float))
    alphas = split(instance, x)
    residuals, relative, margins, used = [], [], [], []
    scale = max(1.0, float(np.max(np.abs(alphas))))
    for alpha, point in zip(alphas, points(instance)):
        res, rel, A_j = accommodation_error(instance, alpha, point)
        residuals.append(res)
        relative.append(rel)
        margins.append(float(np.min(model.dominance_margins(A_j))))
        used.append(int(np.sum(alpha > 1e-9 * scale)))
    qp_residual = float(np.linalg.norm(qp.least_squares[0] @ x - qp.least_squares[1]))
    a, a1, a2 = model.network_dampers(alphas[0], n)
    tol = d["tolerances"]
    metrics = {
        **kkt,
        "residual_norm": float(np.sqrt(np.sum(np.square(residuals)))),
        "relative_error": float(np.max(relative)),
        "recovered_error": abs(qp_residual - float(np.sqrt(np.sum(np.square(residuals))))),
        "dominance_margin": float(min(margins)),
        "dampers_used": int(max(used)),
        "damper_max": float(max(a.max(), a1.max(), a2.max())),
        "damper_min": float(np.min(alphas)),
        "points": len(alphas),
    }
    if d["damper_upper_bound"] is not None and not d["schedule"]:
        A_j = model.inverse_accommodation(np.asarray(d["target"]), jacobian(d["wrist"], d["point"]))
        metrics.update({"damper_upper_bound": float(d["damper_upper_bound"]), "scale_limit": scale_limit(instance),
                        "scale_limit_closed_form": model.range_limited_scale(A_j, d["damper_upper_bound"])})
    verified = (kkt["kkt_primal"] <= tol["bounds"] and kkt["kkt_dual"] <= tol["kkt"]
                and kkt["kkt_complementarity"] <= tol["kkt"] and min(margins) >= -tol["bounds"] * scale)
    return Verification(
        verified=bool(verified), objective=metrics["residual_norm"], primal_residual=kkt["kkt_primal"],
        metrics=metrics,
        artifacts={"alpha": alphas, "points": points(instance), "times": _schedule_times(instance)} if d["schedule"] else {},
    )


# -- damper schedule smoothing -----------------------------------------------------------------------
def _schedule_times(instance: Instance) -> np.ndarray:
    sched = instance.data["schedule"]
    return np.linspace(0.0, sched["duration_s"], sched["points"])


def motion(instance: Instance, formulation: str, x: np.ndarray) -> PathMotion | None:
    """The damper schedule as a path (schedule instances only; None otherwise)."""
    d = instance.data
    if not d["schedule"]:
        return None
    alphas = split(instance, x)
    lim = d["valve_limits"]
    dof = alphas.shape[1]
    return PathMotion(waypoints=alphas, times=_schedule_times(instance),
                      max_velocity=np.full(dof, lim["max_rate"]),
                      max_acceleration=np.full(dof, lim["max_acceleration"]),
                      max_jerk=np.full(dof, lim["max_jerk"]), sample_rate_hz=lim["sample_rate_hz"])


def score_motion(instance: Instance, formulation: str, x: np.ndarray, trajectory: SampledTrajectory) -> dict:
    """Accommodation error along the smoothed schedule: at every sample the task point is
    where the time law puts it (held at the end once the schedule's duration has passed),
    the dampers are the smoothed values."""
    times = _schedule_times(instance)
    pts = points(instance)
    errors = []
    for t, alpha in zip(trajectory.t, trajectory.position):
        point = [np.interp(min(t, times[-1]), times, pts[:, k]) for k in range(2)]
        errors.append(accommodation_error(instance, alpha, point)[1])
    errors = np.asarray(errors)
    lim = instance.data["valve_limits"]
    return {
        "schedule_duration_s": trajectory.duration,
        "schedule_lag_s": max(0.0, trajectory.duration - times[-1]),
        "schedule_error_max": float(errors.max()),
        "schedule_error_rms": float(np.sqrt(np.mean(errors**2))),
        "schedule_min_damper": float(trajectory.position.min()),
        "schedule_rate_ratio": float(np.max(np.abs(trajectory.velocity)) / lim["max_rate"]),
    }


class InverseAccommodation(Problem):
    name = NAME
    formulation_version = FORMULATION_VERSION
    motion_kind = MOTION_KIND
    schema = SCHEMA
    instance_files = ("inverse_accommodation.toml",)
    smoke_instance = "paper-eq20"
    package_dir = Path(__file__).resolve().parent
    paper = "Goswami and Peshkin (1999)"
    expand = staticmethod(expand)
    formulations = staticmethod(formulations)
    formulation_key = staticmethod(formulation_key)
    objective_sense = staticmethod(objective_sense)
    build = staticmethod(build)
    motion = staticmethod(motion)
    score_motion = staticmethod(score_motion)

    formulation_kinds = staticmethod(formulation_kinds)

    def data(self, instance, formulation, reference=None):
        return data(instance, formulation)

    def verify(self, instance, formulation, x, data=None):
        return verify(instance, formulation, x)

    def size(self, instance):
        return float(instance.data["n"])  # the accommodation matrix's order: n^2 unknowns

    def claims(self):
        from ocsuite.problems.accommodation.claims import INVERSE_CLAIMS

        return INVERSE_CLAIMS

    def report_blocks(self, frame):
        from ocsuite.document import Heading
        from ocsuite.problems.accommodation.report import cone_table

        return [Heading(3, "Cones (Section 2.4; n = 2 is 2/pi)"), *cone_table(frame)]

    def figures(self, frame, run_dir, out_dir):
        from ocsuite.problems.accommodation.figures import inverse_accommodation

        return inverse_accommodation(frame, run_dir, out_dir)


PROBLEM = InverseAccommodation()
