"""Single-point stiffness shaping of the elastic mobile cable robot (Zhou et al., Section III).

Problem (eq. 7): choose the sliders ``l`` so that the end-effector rests at a given
point ``x_e`` (equilibrium, eq. 1), sliders stay in range and every spring is
stretched, 0 < delta_i <= delta_max (strictness: delta_i >= ``extension_margin_mm``),
while a criterion of the stiffness K (eq. 6) is optimised:

- ``isotropic``: min lambda_max / lambda_min (eq. 8). Formulations ``eq8`` (the ratio,
  non-smooth where the eigenvalues meet, i.e. at the optimum) and ``smooth``
  (1 - 4 det K / tr(K)^2 = ((lambda_max - lambda_min)/(lambda_max + lambda_min))^2,
  monotone in the ratio, so it has the same minimisers).
- ``directional``: min |v^T u| (eq. 9), v the major-axis eigenvector, u a given unit
  vector: the major axis turns perpendicular to u. Formulations ``eq9`` and
  ``squared`` ((v^T u)^2, smooth away from isotropy). ``directions_deg`` expands one
  entry into a family over u (with ``grid_mm``, a reachability map of points x u).
- ``max_stiffness``: max lambda1^2 lambda2^2 / (lambda1^2 + lambda2^2)
  = det^2 / (tr^2 - 2 det) (eq. 10). Formulation ``eq10``.

Redundancy ``full`` frees all six sliders (Fig. 5); ``tension-only`` keeps every
l_i2 at the initial configuration and moves only l_i1 (Fig. 4).

The NLP is parametric in p = (x_e, y_e, w_x, w_y, u_x, u_y, l_12, l_22, l_32), so one
built solver serves every point of a grid.
"""

from __future__ import annotations


import math

import numpy as np

from ocsuite.problems.cable_robot.model import CableRobot, cable_state, stiffness_entries
from ocsuite.errors import InputError
from ocsuite.formulation import NLP, NLPData, PointToPoint, SampledTrajectory, Verification
from ocsuite.problems.instances import Instance, check_count, file_schema, key_path, merged_instances

NAME = "stiffness_shaping"
# bump when the model, a formulation or the verification changes: rows carry it in formulation_version
FORMULATION_VERSION = 3
MOTION_KIND = "point-to-point"
OBJECTIVES = {
    # objective -> (formulations, sense of the paper's criterion)
    "isotropic": (("smooth", "eq8"), "min"),
    "directional": (("squared", "eq9"), "min"),
    "max_stiffness": (("eq10",), "max"),
}
REDUNDANCY = ("full", "tension-only")
# below this lambda_max / lambda_min the major axis is ill-defined (it is undefined at
# isotropy), so a directional answer there is not verified: |v^T u| would mean nothing
MIN_DIRECTIONAL_KAPPA = 1.01

_number = {"type": "number"}
_positive = {"type": "number", "exclusiveMinimum": 0}
_pair = {"type": "array", "items": _number, "minItems": 2, "maxItems": 2}
_grid_axis = {"type": "array", "items": _number, "minItems": 3, "maxItems": 3}
ROBOT_SCHEMA = {
    "type": "object",
    "additionalProperties": False,
    "required": ["side_distance_mm", "slider_range_mm", "rest_length_mm",
                 "spring_rate_N_per_mm", "max_extension_mm"],
    "properties": {
        "side_distance_mm": _positive,
        "slider_range_mm": _pair,
        "rest_length_mm": {"type": "array", "items": _positive, "minItems": 3, "maxItems": 3},
        "spring_rate_N_per_mm": {"type": "array", "items": _positive, "minItems": 3, "maxItems": 3},
        "max_extension_mm": _positive,
    },
}
MOTION_SCHEMA = {
    "type": "object",
    "additionalProperties": False,
    "required": ["max_velocity_mm_s", "max_acceleration_mm_s2", "max_jerk_mm_s3", "sample_rate_hz"],
    "properties": {
        "max_velocity_mm_s": _positive,
        "max_acceleration_mm_s2": _positive,
        "max_jerk_mm_s3": _positive,
        "sample_rate_hz": _positive,
    },
}
TOLERANCE_SCHEMA = {
    "type": "object",
    "additionalProperties": False,
    "required": ["equilibrium_N", "bounds_mm"],
    "properties": {"equilibrium_N": _positive, "bounds_mm": _positive},
}
INSTANCE_PROPERTIES = {
    "name": {"type": "string", "minLength": 1},
    "description": {"type": "string"},
    "objective": {"enum": list(OBJECTIVES)},
    "redundancy": {"enum": list(REDUNDANCY)},
    "formulations": {"type": "array", "minItems": 1,
                     "items": {"enum": sorted({f for fs, _ in OBJECTIVES.values() for f in fs})}},
    "point_mm": _pair,
    "grid_mm": {"type": "object", "additionalProperties": False, "required": ["x", "y"],
                "properties": {"x": _grid_axis, "y": _grid_axis}},
    "direction_deg": _number,
    "directions_deg": _grid_axis,
    "initial_sliders_mm": {"type": "array", "items": _pair, "minItems": 3, "maxItems": 3},
    "external_force_N": _pair,
    "extension_margin_mm": {"type": "number", "minimum": 0},
    "tolerances": TOLERANCE_SCHEMA,
    "motion": MOTION_SCHEMA,
}
SCHEMA = file_schema(NAME, INSTANCE_PROPERTIES, robot=ROBOT_SCHEMA)
REQUIRED_AFTER_DEFAULTS = ("objective", "redundancy", "initial_sliders_mm", "tolerances", "motion")


# -- objective kernels on K = [[kxx, kxy], [kxy, kyy]] (symbolic or numeric) -----------
def eigen_split(kxx, kxy, kyy, sqrt):
    """(tr/2, r) with eigenvalues tr/2 +/- r, r = sqrt(((kxx - kyy)/2)^2 + kxy^2)."""
    half_diff = 0.5 * (kxx - kyy)
    return 0.5 * (kxx + kyy), sqrt(half_diff * half_diff + kxy * kxy)


def condition_number(kxx, kxy, kyy, sqrt):
    """lambda_max / lambda_min (eq. 8)."""
    mean, radius = eigen_split(kxx, kxy, kyy, sqrt)
    return (mean + radius) / (mean - radius)


def anisotropy(kxx, kxy, kyy):
    """1 - 4 det K / tr(K)^2: zero exactly when K is isotropic; smooth stand-in for eq. 8."""
    trace = kxx + kyy
    return 1.0 - 4.0 * (kxx * kyy - kxy * kxy) / (trace * trace)


def alignment_squared(kxx, kxy, kyy, u_x, u_y, sqrt):
    """(v^T u)^2 = 1/2 + (u^T K u - tr/2) / (lambda_max - lambda_min), v the major axis (eq. 9 squared)."""
    mean, radius = eigen_split(kxx, kxy, kyy, sqrt)
    quad = kxx * u_x * u_x + 2.0 * kxy * u_x * u_y + kyy * u_y * u_y
    return 0.5 + (quad - mean) / (2.0 * radius)


def safe_sqrt(value):
    """sqrt(max(value, 0)) with the same values, and NaN-free derivatives where value <= 0.

    |v^T u| = sqrt((v^T u)^2) has a kink where v^T u = 0, i.e. at every minimiser of eq. 9,
    where the closed form of (v^T u)^2 rounds to 0 or to about -1e-15. There
    sqrt(fmax(a, 0)) gives the derivative inf * 0 = NaN (and -inf / NaN second derivatives).
    Evaluating the sqrt on a placeholder (1) where value <= 0 and selecting 0 makes the
    derivative there 0, an element of the subdifferential of |v^T u|; the values, and the
    derivatives wherever value > 0, are unchanged (the formulation stays the literal eq. 9).
    """
    import casadi as ca

    positive = value > 0
    return ca.if_else(positive, ca.sqrt(ca.if_else(positive, value, 1.0)), 0.0)


def max_stiffness_index(kxx, kxy, kyy):
    """lambda1^2 lambda2^2 / (lambda1^2 + lambda2^2) = det^2 / (tr^2 - 2 det) (eq. 10)."""
    det = kxx * kyy - kxy * kxy
    trace = kxx + kyy
    return det * det / (trace * trace - 2.0 * det)


# -- instances ------------------------------------------------------------------------------
def _fail(source: str, where: list, expected: str) -> InputError:
    return InputError(f"{source}: {key_path(where)}: {expected}")


def _axis_count(spec: list, source: str, where: list) -> int:
    """The count of a ``[start, stop, count]`` axis, its range checked (nothing allocated)."""
    start, stop, count = spec
    if count != int(count) or count < 1:
        raise _fail(source, where, f"expected [start, stop, count] with a whole count >= 1, got count {count}")
    if stop < start or (count > 1 and stop == start):
        raise _fail(source, where, f"expected start < stop, got [{start}, {stop}] (reversed range)")
    return int(count)


def _axis(spec: list) -> np.ndarray:
    """``[start, stop, count]`` -> ``count`` evenly spaced values from start to stop."""
    return np.linspace(spec[0], spec[1], int(spec[2]))


def check_robot(doc: dict, source: str) -> tuple[float, float]:
    """The ``[robot]`` table's slider range, refused when reversed."""
    lo, hi = doc["robot"]["slider_range_mm"]
    if not lo < hi:
        raise _fail(source, ["robot", "slider_range_mm"], f"expected [min, max] with min < max, got [{lo}, {hi}] (reversed range)")
    return lo, hi


def check_common(robot_cfg: dict, inst: dict, source: str, where: list) -> None:
    """Rules shared by the cable-robot instance files: initial sliders in range, margin
    below the extension limit."""
    lo, hi = robot_cfg["slider_range_mm"]
    for row, pair in enumerate(inst["initial_sliders_mm"]):
        for col, value in enumerate(pair):
            if not lo <= value <= hi:
                raise _fail(source, where + ["initial_sliders_mm", row, col], f"expected a slider position in [{lo}, {hi}] mm, got {value}")
    if inst.get("extension_margin_mm", 1.0) >= robot_cfg["max_extension_mm"]:
        raise _fail(source, where + ["extension_margin_mm"], "expected a margin below robot.max_extension_mm")


_SIDE_NORMALS = tuple((math.cos(math.radians(a)), math.sin(math.radians(a))) for a in (270.0, 30.0, 150.0))


def inside_triangle(robot_cfg: dict, point) -> bool:
    """Strictly inside the track triangle: closer than the inradius to every side
    (outward normals at 270, 30 and 150 degrees)."""
    x, y = point
    d = robot_cfg["side_distance_mm"]
    return all(x * c + y * s < d for c, s in _SIDE_NORMALS)


def expand(doc: dict, source: str) -> list[Instance]:
    """Merge defaults into each ``[[instance]]``, expand grids, check semantic rules."""
    robot_cfg = doc["robot"]
    check_robot(doc, source)
    out: list[Instance] = []
    for where, raw, inst in merged_instances(doc, source, REQUIRED_AFTER_DEFAULTS):
        if ("point_mm" in inst) == ("grid_mm" in inst):
            raise _fail(source, where, "expected exactly one of 'point_mm' or 'grid_mm'")
        objective = inst["objective"]
        if objective == "directional" and ("direction_deg" in inst) == ("directions_deg" in inst):
            raise _fail(source, where + ["direction_deg"], "expected exactly one of 'direction_deg' or 'directions_deg' for the directional objective (eq. 9's u)")
        if objective != "directional" and "directions_deg" in inst:
            raise _fail(source, where + ["directions_deg"], "only for the directional objective (eq. 9's u)")
        allowed, _ = OBJECTIVES[objective]
        formulations = inst.get("formulations", list(allowed))
        for f in formulations:
            if f not in allowed:
                raise _fail(source, where + ["formulations"], f"expected formulations of {objective!r} among {list(allowed)}, got {f!r}")
        check_common(robot_cfg, inst, source, where)
        base = {
            "robot": robot_cfg,
            "objective": objective,
            "redundancy": inst["redundancy"],
            "formulations": list(formulations),
            "initial_sliders_mm": inst["initial_sliders_mm"],
            "external_force_N": inst.get("external_force_N", [0.0, 0.0]),
            "extension_margin_mm": float(inst.get("extension_margin_mm", 1.0)),
            "tolerances": inst["tolerances"],
            "motion": inst["motion"],
            "description": inst.get("description", ""),
        }
        # the instances a grid and a set of directions expand to, counted before anything is allocated
        grid_points = 1
        if "grid_mm" in inst:
            for axis in ("x", "y"):
                grid_points *= _axis_count(inst["grid_mm"][axis], source, where + ["grid_mm", axis])
        turns = _axis_count(inst["directions_deg"], source, where + ["directions_deg"]) if "directions_deg" in inst else 1
        if "grid_mm" in inst or turns > 1:
            check_count(source, where + ["grid_mm" if "grid_mm" in inst else "directions_deg"], grid_points * turns,
                        "instances")
        if "point_mm" in inst:
            points = [([], tuple(inst["point_mm"]))]
        else:
            xs, ys = (_axis(inst["grid_mm"][axis]) for axis in ("x", "y"))
            points = [([f"x={x:g},y={y:g}"], (float(x), float(y))) for y in ys for x in xs]
        if "directions_deg" in inst:
            directions = [([f"u={u:g}"], float(u)) for u in _axis(inst["directions_deg"])]
        else:
            directions = [([], float(inst.get("direction_deg", 0.0)))]
        for suffix, (x, y) in points:
            if not inside_triangle(robot_cfg, (x, y)):
                raise _fail(source, where, f"point ({x:g}, {y:g}) mm is outside the track triangle")
            for u_suffix, u in directions:
                name = "/".join([raw["name"], ",".join(suffix + u_suffix)]) if suffix or u_suffix else raw["name"]
                out.append(Instance(NAME, name, {**base, "point_mm": [float(x), float(y)], "direction_deg": u}, source))
    return out


# -- formulation ----------------------------------------------------------------------------
def robot_of(instance: Instance) -> CableRobot:
    return CableRobot.from_config(instance.data["robot"])


def formulations(instance: Instance) -> list[str]:
    return list(instance.data["formulations"])


def objective_sense(instance: Instance) -> str:
    return OBJECTIVES[instance.data["objective"]][1]


def objective_scale(robot: CableRobot) -> float:
    """eq. 10 is divided by the squared mean spring rate so that the NLP objective is O(1)."""
    return float(np.mean(robot.spring_rates) ** 2)


def formulation_kinds(formulation: str) -> frozenset[str]:
    return frozenset({"nlp"})


def formulation_key(instance: Instance, formulation: str) -> str:
    """Instances with equal keys share one built NLP (they differ only in p and x0)."""
    d = instance.data
    return f"{NAME}:{formulation}:{d['redundancy']}:{d['extension_margin_mm']}:{sorted(d['robot'].items())}"


def point_terms(robot: CableRobot, l1, l2, point, w, u, formulation: str):
    """Symbolic (objective, equilibrium residual (2,), extensions (3,)) at one point.

    ``l1``, ``l2`` (3,) sliders, ``point`` the end-effector x_e, ``w`` the external force,
    ``u`` eq. 9's direction: the NLP of eq. 7 with the criterion of ``formulation``.
    """
    import casadi as ca

    vertices, directions = robot.vertices, robot.side_directions
    pulley_x = ca.DM(vertices[:, 0]) + l2 * ca.DM(directions[:, 0])
    pulley_y = ca.DM(vertices[:, 1]) + l2 * ca.DM(directions[:, 1])
    dist, ux, uy, delta, f = cable_state(
        pulley_x, pulley_y, point[0], point[1], l1, l2,
        ca.DM(robot.rest_lengths), ca.DM(robot.spring_rates), ca.sqrt,
    )
    kxx, kxy, kyy = (ca.sum1(e) for e in stiffness_entries(dist, ux, uy, f, ca.DM(robot.spring_rates)))
    if formulation == "smooth":
        objective = anisotropy(kxx, kxy, kyy)
    elif formulation == "eq8":
        objective = condition_number(kxx, kxy, kyy, ca.sqrt)
    elif formulation == "squared":
        objective = alignment_squared(kxx, kxy, kyy, u[0], u[1], ca.sqrt)
    elif formulation == "eq9":
        objective = safe_sqrt(alignment_squared(kxx, kxy, kyy, u[0], u[1], ca.sqrt))
    elif formulation == "eq10":
        objective = -max_stiffness_index(kxx, kxy, kyy) / objective_scale(robot)
    else:
        raise ValueError(f"formulation: unknown {formulation!r}")
    equilibrium = ca.vertcat(ca.sum1(f * ux) + w[0], ca.sum1(f * uy) + w[1])
    return objective, equilibrium, delta


# What the point NLPs need from particular solvers (NLP.solver_options, merged over every
# settings profile's options). The exact Lagrange Hessian of the stiffness criteria is
# indefinite away from the optimum ("Indefinite Hessian detected"): qpOASES then returns
# steps to the variable bounds and sqpmethod cycles; clipping the Hessian's negative
# eigenvalues keeps every QP subproblem convex.
POINT_SOLVER_OPTIONS = {"sqpmethod": {"convexify_strategy": "eigen-clip"}}


def point_nlp(robot: CableRobot, formulation: str, redundancy: str, margin: float, key: str) -> NLP:
    """The parametric NLP of eq. 7, p = (x_e, y_e, w_x, w_y, u_x, u_y, l_12, l_22, l_32)."""
    import casadi as ca

    full = redundancy == "full"
    x = ca.SX.sym("l", 6 if full else 3)
    p = ca.SX.sym("p", 9)
    l1 = x[0::2] if full else x
    l2 = x[1::2] if full else p[6:9]
    objective, equilibrium, delta = point_terms(robot, l1, l2, p[0:2], p[2:4], p[4:6], formulation)
    lo, hi = robot.slider_range
    n = x.numel()
    return NLP(
        key=key, x=x, p=p, f=objective, g=ca.vertcat(equilibrium, delta),
        lbx=np.full(n, lo), ubx=np.full(n, hi),
        lbg=np.array([0.0, 0.0] + [margin] * 3),
        ubg=np.array([0.0, 0.0] + [robot.max_extension] * 3),
        solver_options=POINT_SOLVER_OPTIONS,
    )


def build(instance: Instance, formulation: str) -> NLP:
    d = instance.data
    return point_nlp(robot_of(instance), formulation, d["redundancy"], d["extension_margin_mm"],
                     formulation_key(instance, formulation))


def _direction(instance: Instance) -> np.ndarray:
    a = math.radians(instance.data["direction_deg"])
    return np.array([math.cos(a), math.sin(a)])


def data(instance: Instance, formulation: str) -> NLPData:
    d = instance.data
    initial = np.asarray(d["initial_sliders_mm"], dtype=float)
    p = np.concatenate([d["point_mm"], d["external_force_N"], _direction(instance), initial[:, 1]])
    x0 = initial.reshape(-1) if d["redundancy"] == "full" else initial[:, 0].copy()
    return NLPData(p=p, x0=x0)


def sliders(instance: Instance, x: np.ndarray) -> np.ndarray:
    """Decision vector -> sliders (3, 2); tension-only keeps the initial l_i2."""
    x = np.asarray(x, dtype=float).reshape(-1)
    if instance.data["redundancy"] == "full":
        return x.reshape(3, 2)
    l = np.asarray(instance.data["initial_sliders_mm"], dtype=float).copy()
    l[:, 0] = x
    return l


# -- verification and scoring -------------------------------------------------------------
def stiffness_metrics(K: np.ndarray, u: np.ndarray) -> dict:
    """Eigen-analysis of K with numpy (independent of the formulations' closed forms)."""
    eigenvalues, vectors = np.linalg.eigh(K)
    lam_min, lam_max = float(eigenvalues[0]), float(eigenvalues[1])
    major = vectors[:, 1]
    angle = math.degrees(math.atan2(major[1], major[0])) % 180.0
    alignment = abs(float(major @ u))
    return {
        "lambda_min": lam_min,
        "lambda_max": lam_max,
        "kappa": lam_max / lam_min if lam_min > 0 else math.inf,
        "max_stiffness_index": lam_min**2 * lam_max**2 / (lam_min**2 + lam_max**2),
        "major_axis_deg": angle,
        "alignment": alignment,
        "axis_error_deg": math.degrees(math.asin(min(1.0, alignment))),
    }


def stiffness_metrics_batch(K: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
    """:func:`stiffness_metrics` of a stack K (N, 2, 2) with directions u (N, 2): each
    metric an array (N,)."""
    eigenvalues, vectors = np.linalg.eigh(K)
    lam_min, lam_max = eigenvalues[:, 0], eigenvalues[:, 1]
    major = vectors[:, :, 1]
    alignment = np.abs(major[:, 0] * u[:, 0] + major[:, 1] * u[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.where(lam_min > 0, lam_max / lam_min, np.inf)
    return {
        "lambda_min": lam_min,
        "lambda_max": lam_max,
        "kappa": kappa,
        "max_stiffness_index": lam_min**2 * lam_max**2 / (lam_min**2 + lam_max**2),
        "major_axis_deg": np.degrees(np.arctan2(major[:, 1], major[:, 0])) % 180.0,
        "alignment": alignment,
        "axis_error_deg": np.degrees(np.arcsin(np.minimum(1.0, alignment))),
    }


def criterion(instance: Instance, metrics: dict) -> float:
    """The paper's criterion: kappa (eq. 8), |v^T u| (eq. 9) or the eq. 10 index."""
    return metrics[{"isotropic": "kappa", "directional": "alignment",
                    "max_stiffness": "max_stiffness_index"}[instance.data["objective"]]]


def verify(instance: Instance, formulation: str, x: np.ndarray) -> Verification:
    """Re-check returned sliders with the model: equilibrium at x_e (eq. 1), slider bounds
    and extension limits (eq. 7), positive-definite K; then the eq. 8-10 criteria."""
    d = instance.data
    robot = robot_of(instance)
    l = sliders(instance, x)
    point = np.asarray(d["point_mm"], dtype=float)
    lo, hi = robot.slider_range
    equilibrium = float(np.linalg.norm(robot.net_force(l, point, d["external_force_N"])))
    bound_violation = float(max(0.0, np.max(lo - l), np.max(l - hi)))
    delta = robot.extensions(l, point)
    extension_violation = float(max(0.0, np.max(d["extension_margin_mm"] - delta),
                                    np.max(delta - robot.max_extension)))
    metrics = stiffness_metrics(robot.stiffness(l, point), _direction(instance))
    tol = d["tolerances"]
    verified = (
        equilibrium <= tol["equilibrium_N"]
        and bound_violation <= tol["bounds_mm"]
        and extension_violation <= tol["bounds_mm"]
        and metrics["lambda_min"] > 0
        and (d["objective"] != "directional" or metrics["kappa"] >= MIN_DIRECTIONAL_KAPPA)
    )
    metrics.update(
        equilibrium_residual_N=equilibrium,
        bound_violation_mm=bound_violation,
        extension_violation_mm=extension_violation,
        min_extension_mm=float(delta.min()),
        max_extension_mm=float(delta.max()),
        **{f"initial_{k}": v for k, v in initial_metrics(instance).items()},
    )
    return Verification(
        verified=bool(verified),
        objective=criterion(instance, metrics),
        primal_residual=max(equilibrium, bound_violation, extension_violation),
        metrics=metrics,
    )


def initial_metrics(instance: Instance) -> dict:
    """The initial sliders l^0 (the NLP's starting point) at the asked point x_e.

    ``kappa`` (eq. 8) and ``max_stiffness_index`` (eq. 10) of K (eq. 6) at (l^0, x_e), the
    end-effector held there, slack springs counting for nothing (``slack_cables``);
    ``net_force_N`` = |sum_i f_i u_i + w| (eq. 1) is the force that holding x_e takes,
    about 0 where l^0 rests at x_e (the bundled l^0 rests about 0.05 mm from the centre).
    """
    robot = robot_of(instance)
    l0 = np.asarray(instance.data["initial_sliders_mm"], dtype=float)
    point = np.asarray(instance.data["point_mm"], dtype=float)
    K = robot.held_stiffness(l0, point)
    m = stiffness_metrics(K, _direction(instance)) if np.linalg.eigvalsh(K)[0] > 0 else {}
    return {
        "kappa": m.get("kappa", math.nan),
        "max_stiffness_index": m.get("max_stiffness_index", math.nan),
        "net_force_N": float(np.linalg.norm(robot.net_force(l0, point, instance.data["external_force_N"]))),
        "slack_cables": int(np.sum(robot.extensions(l0, point) <= 0)),
    }


def sampled_configurations(robot: CableRobot, point, w=(0.0, 0.0), margin: float = 1.0,
                           step_mm: float = 10.0, tension_samples: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """Feasible configurations at x_e, sampled: (sliders (M, 3, 2), major-axis angles (M,), deg in [0, 180)).

    Every idler l_i2 on a ``step_mm`` grid of the slider range fixes the cable directions
    u_i; eq. 1 then leaves the tensions a line f = f_p + t n (n the null vector of
    [u_1 u_2 u_3]), which eq. 7's limits (margin <= delta_i = f_i / k_i <= delta_max and,
    by eqs. 3-4, l_i1 = l0_i + delta_i - l_i2 - d_i in the slider range) cut to an interval
    of t, sampled at ``tension_samples`` points. Configurations whose K (eq. 6) has kappa
    below ``MIN_DIRECTIONAL_KAPPA`` have no major axis and are left out. A model-only
    picture of the axes eq. 9 can reach, independent of any solver and starting point.
    """
    lo, hi = robot.slider_range
    grid = np.arange(lo, hi + 1e-9, step_mm)
    l2 = np.stack(np.meshgrid(grid, grid, grid, indexing="ij"), -1).reshape(-1, 3)
    offset = robot.vertices[None] + l2[:, :, None] * robot.side_directions[None] - np.asarray(point, float)
    d = np.linalg.norm(offset, axis=2)
    u = offset / d[..., None]

    def cross(a, b):
        return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]

    n = np.stack([cross(u[:, 1], u[:, 2]), cross(u[:, 2], u[:, 0]), cross(u[:, 0], u[:, 1])], 1)
    f_p = np.einsum("mij,j->mi", np.linalg.pinv(np.transpose(u, (0, 2, 1))), -np.asarray(w, float))
    k = robot.spring_rates
    low = np.maximum(margin, lo - robot.rest_lengths + l2 + d) * k
    high = np.minimum(robot.max_extension, hi - robot.rest_lengths + l2 + d) * k
    with np.errstate(divide="ignore", invalid="ignore"):
        a, b = (low - f_p) / n, (high - f_p) / n
    t_min = np.max(np.where(n > 0, a, np.where(n < 0, b, -np.inf)), axis=1)
    t_max = np.min(np.where(n > 0, b, np.where(n < 0, a, np.inf)), axis=1)
    ok = (np.all((n != 0) | ((f_p >= low) & (f_p <= high)), axis=1)
          & np.isfinite(t_min) & np.isfinite(t_max) & (t_min <= t_max))
    l2, d, u, n, f_p, t_min, t_max = l2[ok], d[ok], u[ok], n[ok], f_p[ok], t_min[ok], t_max[ok]
    sliders, angles = [], []
    for s in np.linspace(0.0, 1.0, tension_samples):
        f = f_p + (t_min + s * (t_max - t_min))[:, None] * n
        kxx, kxy, kyy = (e.sum(1) for e in stiffness_entries(d, u[..., 0], u[..., 1], f, k))
        mean, radius = eigen_split(kxx, kxy, kyy, np.sqrt)
        keep = (mean - radius > 0) & (mean + radius >= MIN_DIRECTIONAL_KAPPA * (mean - radius))
        l1 = robot.rest_lengths + f / k - l2 - d
        sliders.append(np.stack([l1, l2], axis=2)[keep])
        angles.append((0.5 * np.degrees(np.arctan2(2.0 * kxy, kxx - kyy)) % 180.0)[keep])
    return np.concatenate(sliders), np.concatenate(angles)


def sampled_axis_error(angles: np.ndarray, direction_deg: float) -> float:
    """The smallest eq. 9 axis error (deg) among sampled major axes: the distance from
    u + 90 deg to the nearest of ``angles`` (180 deg periodic); 90 where there are none."""
    if not len(angles):
        return 90.0
    gap = np.abs((np.asarray(angles) - (direction_deg + 90.0)) % 180.0)
    return float(np.min(np.minimum(gap, 180.0 - gap)))


# -- transition motion --------------------------------------------------------------------
def motion(instance: Instance, formulation: str, x: np.ndarray) -> PointToPoint:
    """Rest-to-rest motion of all six sliders from the initial configuration to the optimum."""
    m = instance.data["motion"]
    start = np.asarray(instance.data["initial_sliders_mm"], dtype=float).reshape(-1)
    goal = sliders(instance, x).reshape(-1)
    return PointToPoint(
        start=start, goal=goal,
        max_velocity=np.full(6, m["max_velocity_mm_s"]),
        max_acceleration=np.full(6, m["max_acceleration_mm_s2"]),
        max_jerk=np.full(6, m["max_jerk_mm_s3"]),
        sample_rate_hz=float(m["sample_rate_hz"]),
    )


def score_motion(instance: Instance, formulation: str, x: np.ndarray, trajectory: SampledTrajectory) -> dict:
    """Duration and end-effector drift along the smoothed transition.

    At every sample the end-effector position is found by forward kinetostatics (eq. 1,
    :meth:`CableRobot.forward_path`: the first sample from the asked point, the others
    batched, as continuation from sample to sample would find them); the drift is its
    largest distance from the straight segment between the start and goal equilibria.
    """
    robot = robot_of(instance)
    positions, converged = robot.forward_path(trajectory.position, instance.data["point_mm"],
                                              instance.data["external_force_N"])
    if not converged.all():
        return {"motion_duration_s": trajectory.duration, "motion_drift_mm": math.nan,
                "motion_forward_failures": 1}
    a, b = positions[0], positions[-1]
    seg = b - a
    length2 = float(seg @ seg)
    s = np.clip(((positions - a) @ seg) / length2, 0.0, 1.0) if length2 > 0 else np.zeros(len(positions))
    drift = np.linalg.norm(positions - (a + s[:, None] * seg), axis=1)
    return {"motion_duration_s": trajectory.duration, "motion_drift_mm": float(drift.max()),
            "motion_forward_failures": 0}
