"""Trajectory-constrained slider planning (Zhou et al., Section IV).

The end-effector follows a path (the circle of radius 60 mm about (0, 0), counter-clockwise
from (-60, 0), or a straight line) under a uniform time law; at every path point the
sliders solve the single-point problem of eq. 7 with the eq. 10 criterion (or eq. 9's
directional one, u the direction of travel, as in Fig. 6).

Formulations:

- ``raw``: per-point optima, each warm-started from the previous answer, no rate
  limits (the jerky trajectory of Fig. 7).
- ``rate-limited``: the same sequence with |l_k - l_{k-1}| <= V_max dt as bounds of
  every solve (eq. 11; with ``sequence_acceleration_limit`` also
  |l_k - 2 l_{k-1} + l_{k-2}| <= A_max dt^2 and a braking limit, below), Fig. 8. The
  first point is free: the robot is placed there before the motion starts.

  The sequence is greedy, one point at a time, so with the acceleration bound it must
  also keep the sliders able to stop before their range ends: a slider at distance D
  from a limit moves towards it by at most v = a (sqrt(1 + 2 D / a) - 1) per step
  (a = A_max dt^2), which makes v^2 / (2 a) + v <= D, so braking by a per step stops it
  in time. If the bound held at step k-1, the box of step k is not empty (the step
  v - a keeps it), so no step is left without a feasible point. Without it the
  360-point circle drives slider 6 towards 320 mm at 3.1 mm a step, and at point 163
  the acceleration window lies wholly beyond the limit.

  With ``rate_limit_from_initial`` the initial sliders hold the path's first point (the
  robot at rest there, as at the left of Fig. 6) and the first point too lies within
  V_max dt of them, so the path itself must turn the initial ellipse (sequences only).
- ``transcription``: one NLP over the whole path (kind ``ocp``): stage states (l_k, s_k),
  controls c_k, l_{k+1} = l_k + s_k, s_{k+1} = s_k + c_k, |s| <= V_max dt (eq. 11),
  |c| <= A_max dt^2, every point's equilibrium and extension limits (eq. 7) as path
  constraints; it maximises the mean criterion along the path. s_k = dt v_k and
  c_k = dt^2 a_k are the velocity and acceleration in mm a step: the same optimum as in
  mm/s, with unit coefficients in the dynamics and variables of like size at every dt.
  Variables are ordered stage by stage, (l_k, s_k, c_k), and so are the constraints: the
  gap-closing dynamics x_{k+1} - F(x_k, u_k) first, then point k's path constraints.
  Nothing couples two stages but the dynamics (the circle is not closed, the first point
  is free, ``p`` only holds data), so fatrop's and hpipm's structure detection find
  N = count - 1 stages of 12 states, 6 controls and 5 path constraints.

Smoothing must not filter joint trajectories blindly (Section IV-A): the smoothers
retime (TOPP-RA) or follow (Ruckig) the slider waypoints, and the end-effector path
that results is scored by forward kinetostatics at every sample.
"""

from __future__ import annotations


import math

import numpy as np

from ocsuite.problems.cable_robot import stiffness_shaping as single
from ocsuite.problems.cable_robot.model import CableRobot
from ocsuite.errors import InputError
from ocsuite.formulation import (NLP, NLPData, NLPSequence, PathMotion, SampledTrajectory,
                                  SequenceData, Verification)
from ocsuite.problems.instances import Instance, check_count, file_schema, key_path, merged_instances

NAME = "slider_planning"
# bump when the model, a formulation or the verification changes: rows carry it in formulation_version
FORMULATION_VERSION = 4
MOTION_KIND = "path"
FORMULATIONS = ("raw", "rate-limited", "transcription")
OBJECTIVES = {"max_stiffness": ("eq10", "max"), "directional": ("squared", "min")}
# eq. 9 along a path: the major axis counts as perpendicular to the travel within this
ALIGNED_DEG = 1.0

_positive = {"type": "number", "exclusiveMinimum": 0}
_pair = {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}
PATH_SCHEMA = {
    "oneOf": [
        {"type": "object", "additionalProperties": False,
         "required": ["shape", "centre_mm", "radius_mm", "start_deg"],
         "properties": {"shape": {"const": "circle"}, "centre_mm": _pair, "radius_mm": _positive,
                        "start_deg": {"type": "number"}}},
        {"type": "object", "additionalProperties": False, "required": ["shape", "start_mm", "end_mm"],
         "properties": {"shape": {"const": "line"}, "start_mm": _pair, "end_mm": _pair}},
    ]
}
LIMITS_SCHEMA = {
    "type": "object", "additionalProperties": False,
    "required": ["max_velocity_mm_s", "max_acceleration_mm_s2", "max_jerk_mm_s3"],
    "properties": {"max_velocity_mm_s": _positive, "max_acceleration_mm_s2": _positive,
                   "max_jerk_mm_s3": _positive},
}
TOLERANCE_SCHEMA = {
    "type": "object", "additionalProperties": False,
    "required": ["equilibrium_N", "bounds_mm"],
    "properties": {"equilibrium_N": _positive, "bounds_mm": _positive},
}
INSTANCE_PROPERTIES = {
    "name": {"type": "string", "minLength": 1},
    "description": {"type": "string"},
    "path": PATH_SCHEMA,
    "point_count": {"type": "integer", "minimum": 2},
    "duration_s": _positive,
    "objective": {"enum": list(OBJECTIVES)},
    "redundancy": {"enum": ["full", "tension-only"]},
    "formulations": {"type": "array", "minItems": 1, "items": {"enum": list(FORMULATIONS)}},
    "limits": LIMITS_SCHEMA,
    "sequence_acceleration_limit": {"type": "boolean"},
    "rate_limit_from_initial": {"type": "boolean"},
    "initial_sliders_mm": {"type": "array", "items": _pair, "minItems": 3, "maxItems": 3},
    "external_force_N": _pair,
    "extension_margin_mm": {"type": "number", "minimum": 0},
    "sample_rate_hz": _positive,
    "tolerances": TOLERANCE_SCHEMA,
}
SCHEMA = file_schema(NAME, INSTANCE_PROPERTIES, robot=single.ROBOT_SCHEMA)
REQUIRED = ("path", "point_count", "duration_s", "objective", "redundancy", "limits",
            "initial_sliders_mm", "sample_rate_hz", "tolerances")


# -- the path and its time law ---------------------------------------------------------------
def path_points(path: dict, count: int) -> tuple[np.ndarray, np.ndarray, bool]:
    """(points (N, 2), unit tangents (N, 2), closed?) of the path at N uniform steps."""
    if path["shape"] == "circle":
        angle = math.radians(path["start_deg"]) + 2.0 * math.pi * np.arange(count) / count
        c, r = np.asarray(path["centre_mm"], dtype=float), float(path["radius_mm"])
        points = c + r * np.column_stack([np.cos(angle), np.sin(angle)])
        tangents = np.column_stack([-np.sin(angle), np.cos(angle)])  # counter-clockwise
        return points, tangents, True
    a, b = np.asarray(path["start_mm"], dtype=float), np.asarray(path["end_mm"], dtype=float)
    s = np.linspace(0.0, 1.0, count)[:, None]
    direction = (b - a) / np.linalg.norm(b - a)
    return a + s * (b - a), np.tile(direction, (count, 1)), False


def time_step(instance: Instance) -> float:
    """dt of the uniform time law: the circle's period over N, or the line's duration over N - 1."""
    d = instance.data
    _, _, closed = path_points(d["path"], 2)
    return d["duration_s"] / (d["point_count"] if closed else d["point_count"] - 1)


def path_deviation(path: dict, positions: np.ndarray) -> np.ndarray:
    """Distance (mm) of end-effector positions from the geometric path."""
    if path["shape"] == "circle":
        c = np.asarray(path["centre_mm"], dtype=float)
        return np.abs(np.linalg.norm(positions - c, axis=1) - float(path["radius_mm"]))
    a, b = np.asarray(path["start_mm"], dtype=float), np.asarray(path["end_mm"], dtype=float)
    seg = b - a
    s = np.clip((positions - a) @ seg / (seg @ seg), 0.0, 1.0)
    return np.linalg.norm(positions - (a + s[:, None] * seg), axis=1)


# -- instances ----------------------------------------------------------------------------------
def _fail(source: str, where: list, expected: str) -> InputError:
    return InputError(f"{source}: {key_path(where)}: {expected}")


def expand(doc: dict, source: str) -> list[Instance]:
    robot_cfg = doc["robot"]
    single.check_robot(doc, source)
    out: list[Instance] = []
    for where, raw, inst in merged_instances(doc, source, REQUIRED):
        path = inst["path"]
        if path["shape"] == "line" and np.allclose(path["start_mm"], path["end_mm"]):
            raise _fail(source, where + ["path"], "expected a line with distinct start_mm and end_mm")
        single.check_common(robot_cfg, inst, source, where)
        if inst.get("rate_limit_from_initial") and "transcription" in inst.get("formulations", FORMULATIONS):
            raise _fail(source, where + ["rate_limit_from_initial"], "only for the sequences: expected formulations without 'transcription'")
        points, _, _ = path_points(path, check_count(source, where + ["point_count"], inst["point_count"], "points"))
        for k, point in enumerate(points):
            if not single.inside_triangle(robot_cfg, point):
                raise _fail(source, where + ["path"], f"the path leaves the workspace: point {k} at ({point[0]:.4g}, {point[1]:.4g}) mm is outside the track triangle")
        data = {
            "robot": robot_cfg,
            "path": path,
            "point_count": int(inst["point_count"]),
            "duration_s": float(inst["duration_s"]),
            "objective": inst["objective"],
            "redundancy": inst["redundancy"],
            "formulations": list(inst.get("formulations", FORMULATIONS)),
            "limits": inst["limits"],
            "sequence_acceleration_limit": bool(inst.get("sequence_acceleration_limit", False)),
            "rate_limit_from_initial": bool(inst.get("rate_limit_from_initial", False)),
            "initial_sliders_mm": inst["initial_sliders_mm"],
            "external_force_N": inst.get("external_force_N", [0.0, 0.0]),
            "extension_margin_mm": float(inst.get("extension_margin_mm", 1.0)),
            "sample_rate_hz": float(inst["sample_rate_hz"]),
            "tolerances": inst["tolerances"],
            "description": inst.get("description", ""),
        }
        out.append(Instance(NAME, raw["name"], data, source))
    return out


# -- formulations -------------------------------------------------------------------------------
def robot_of(instance: Instance) -> CableRobot:
    return CableRobot.from_config(instance.data["robot"])


def formulations(instance: Instance) -> list[str]:
    return list(instance.data["formulations"])


def formulation_kinds(formulation: str) -> frozenset[str]:
    return frozenset({"ocp" if formulation == "transcription" else "nlp-sequence"})


def objective_sense(instance: Instance) -> str:
    return OBJECTIVES[instance.data["objective"]][1]


def _dof(instance: Instance) -> int:
    return 6 if instance.data["redundancy"] == "full" else 3


def formulation_key(instance: Instance, formulation: str) -> str:
    d = instance.data
    point = (d["objective"], d["redundancy"], d["extension_margin_mm"], sorted(d["robot"].items()))
    if formulation == "transcription":
        return f"{NAME}:transcription:{point}:{d['point_count']}:{time_step(instance)}:{sorted(d['limits'].items())}"
    return f"{NAME}:point:{point}"


def build(instance: Instance, formulation: str):
    d = instance.data
    robot = robot_of(instance)
    criterion = OBJECTIVES[d["objective"]][0]
    key = formulation_key(instance, formulation)
    if formulation == "transcription":
        return _transcription(instance, robot, criterion, key)
    return NLPSequence(key=key, nlp=single.point_nlp(robot, criterion, d["redundancy"], d["extension_margin_mm"], key))


# What the transcription needs from particular solvers (NLP.solver_options, merged over
# every settings profile's options):
# - fatrop: mu_linear_decrease_factor 0.1 (default 0.2): the monotone barrier update then
#   reaches mu_min in fewer iterations (at 360 points 34 instead of 45).
# - sqpmethod with hpipm: hpipm needs a convex QP, and the Hessian of eq. 10 is indefinite:
#   the negative eigenvalues of each diagonal block are clipped (the blocks keep the stage
#   structure). eigen-reflect converged linearly (69 SQP iterations at 36 points, max_iter
#   at 360); clipped, 46 and 226.
TRANSCRIPTION_SOLVER_OPTIONS = {"fatrop": {"fatrop.mu_linear_decrease_factor": 0.1},
                                "sqpmethod-hpipm": {"convexify_strategy": "eigen-clip"}}


def _transcription(instance: Instance, robot: CableRobot, criterion: str, key: str) -> NLP:
    import casadi as ca

    d = instance.data
    n, count, dt = _dof(instance), d["point_count"], time_step(instance)
    v_max, a_max = d["limits"]["max_velocity_mm_s"], d["limits"]["max_acceleration_mm_s2"]
    lo, hi = robot.slider_range
    margin, ext_max = d["extension_margin_mm"], robot.max_extension
    p = ca.SX.sym("p", 9 * count)  # per point: x_e (2), w (2), u (2), fixed l_i2 (3)
    step_max, accel_max = v_max * dt, a_max * dt * dt  # mm a step
    x, lbx, ubx, g, lbg, ubg = [], [], [], [], [], []
    objective = 0
    states = [(ca.SX.sym(f"l{k}", n), ca.SX.sym(f"s{k}", n)) for k in range(count)]
    for k, (l, s) in enumerate(states):
        x += [l, s]
        lbx += [lo] * n + [-step_max] * n
        ubx += [hi] * n + [step_max] * n
        pk = p[9 * k: 9 * (k + 1)]
        l1 = l[0::2] if n == 6 else l
        l2 = l[1::2] if n == 6 else pk[6:9]
        term, equilibrium, delta = single.point_terms(robot, l1, l2, pk[0:2], pk[2:4], pk[4:6], criterion)
        objective += term / count
        if k < count - 1:
            c = ca.SX.sym(f"c{k}", n)
            x.append(c)
            lbx += [-accel_max] * n
            ubx += [accel_max] * n
            l_next, s_next = states[k + 1]
            g += [l_next - (l + s), s_next - (s + c)]  # gap-closing, x_{k+1} - F(x_k, u_k)
            lbg += [0.0] * (2 * n)
            ubg += [0.0] * (2 * n)
        g += [equilibrium, delta]
        lbg += [0.0, 0.0] + [margin] * 3
        ubg += [0.0, 0.0] + [ext_max] * 3
    return NLP(key=key, x=ca.vertcat(*x), p=p, f=objective, g=ca.vertcat(*g),
               lbx=np.array(lbx, float), ubx=np.array(ubx, float),
               lbg=np.array(lbg, float), ubg=np.array(ubg, float), kind="ocp",
               solver_options=TRANSCRIPTION_SOLVER_OPTIONS)


def _point_parameters(instance: Instance) -> np.ndarray:
    d = instance.data
    points, tangents, _ = path_points(d["path"], d["point_count"])
    l2 = np.asarray(d["initial_sliders_mm"], dtype=float)[:, 1]
    w = np.asarray(d["external_force_N"], dtype=float)
    return np.array([np.concatenate([pt, w, u, l2]) for pt, u in zip(points, tangents)])


def _initial_x(instance: Instance) -> np.ndarray:
    initial = np.asarray(instance.data["initial_sliders_mm"], dtype=float)
    return initial.reshape(-1) if _dof(instance) == 6 else initial[:, 0].copy()


def braking_step(room, accel_step: float):
    """The largest step towards a limit ``room`` away from which braking by ``accel_step``
    a step still stops in time: v with v^2 / (2 a) + v = room."""
    room = np.maximum(np.asarray(room, dtype=float), 0.0)
    return accel_step * (np.sqrt(1.0 + 2.0 * room / accel_step) - 1.0)


def data(instance: Instance, formulation: str):
    d = instance.data
    params = _point_parameters(instance)
    x_start = _initial_x(instance)
    if formulation == "transcription":
        n, count = _dof(instance), d["point_count"]
        stage = np.concatenate([x_start, np.zeros(n), np.zeros(n)])
        x0 = np.concatenate([np.tile(stage, count - 1), x_start, np.zeros(n)])
        return NLPData(p=params.reshape(-1), x0=x0)

    lo, hi = d["robot"]["slider_range_mm"]
    dt = time_step(instance)
    step_limit = d["limits"]["max_velocity_mm_s"] * dt
    accel_limit = d["limits"]["max_acceleration_mm_s2"] * dt * dt
    limited = formulation == "rate-limited"
    use_accel = limited and d["sequence_acceleration_limit"]

    def step(k: int, answers: list) -> NLPData:
        previous = answers[-1] if answers else x_start
        if not limited or (k == 0 and not d["rate_limit_from_initial"]):
            return NLPData(p=params[k], x0=previous)
        lower = np.maximum(lo, previous - step_limit)
        upper = np.minimum(hi, previous + step_limit)
        if use_accel:
            upper = np.minimum(upper, previous + braking_step(hi - previous, accel_limit))
            lower = np.maximum(lower, previous - braking_step(previous - lo, accel_limit))
        if use_accel and k >= 2:  # (k = 0 from the initial sliders: the step limit alone)
            predicted = 2.0 * previous - answers[-2]
            lower = np.maximum(lower, predicted - accel_limit)
            upper = np.minimum(upper, predicted + accel_limit)
        return NLPData(p=params[k], x0=np.clip(previous, lower, upper), lbx=lower, ubx=np.maximum(upper, lower))

    return SequenceData(count=d["point_count"], step=step)


# -- verification and scoring -----------------------------------------------------------------
def slider_path(instance: Instance, formulation: str, x: np.ndarray) -> np.ndarray:
    """All six sliders at every path point (N, 6), from a stacked answer."""
    d = instance.data
    n, count = _dof(instance), d["point_count"]
    x = np.asarray(x, dtype=float).reshape(-1)
    if formulation == "transcription":
        stage = 3 * n
        per_point = np.array([x[k * stage: k * stage + n] for k in range(count)])
    else:
        per_point = x.reshape(count, n)
    if n == 6:
        return per_point
    l = np.tile(np.asarray(d["initial_sliders_mm"], dtype=float).reshape(1, 3, 2), (count, 1, 1))
    l[:, :, 0] = per_point
    return l.reshape(count, 6)


def _limit_metrics(name: str, values: np.ndarray, limit: float) -> dict:
    peak = float(np.max(np.abs(values))) if values.size else 0.0
    return {f"max_{name}": peak, f"{name}_limit_ratio": peak / limit, f"{name}_violation": max(0.0, peak - limit)}


def _waypoint_derivatives(q: np.ndarray, dt: float, limits: dict) -> dict:
    """Largest |velocity|, |acceleration|, |jerk| of the waypoints under the time law
    (finite differences), and their excess over the limits."""
    vel = np.diff(q, axis=0) / dt
    acc = np.diff(vel, axis=0) / dt
    jerk = np.diff(acc, axis=0) / dt
    return {**_limit_metrics("velocity", vel, limits["max_velocity_mm_s"]),
            **_limit_metrics("acceleration", acc, limits["max_acceleration_mm_s2"]),
            **_limit_metrics("jerk", jerk, limits["max_jerk_mm_s3"])}


def verify(instance: Instance, formulation: str, x: np.ndarray) -> Verification:
    """Every path point re-checked with the model (equilibrium at the path point, slider and
    extension limits, positive-definite K); rate limits checked on the waypoint steps."""
    d = instance.data
    robot = robot_of(instance)
    l_path = slider_path(instance, formulation, x)
    points, tangents, _ = path_points(d["path"], d["point_count"])
    w = np.asarray(d["external_force_N"], dtype=float)
    lo, hi = robot.slider_range
    tol = d["tolerances"]
    # every path point at once (the single-point checks of stiffness_shaping.verify)
    l = l_path.reshape(-1, 3, 2)
    eq = np.linalg.norm(robot.net_force_batch(l, points, w), axis=1)
    bound = np.maximum(0.0, np.maximum(np.max(lo - l_path, axis=1), np.max(l_path - hi, axis=1)))
    delta = robot.extensions_batch(l, points)
    ext = np.maximum(0.0, np.maximum(np.max(d["extension_margin_mm"] - delta, axis=1),
                                     np.max(delta - robot.max_extension, axis=1)))
    K = robot.stiffness_batch(l, points)
    m = single.stiffness_metrics_batch(K, tangents)
    ok = (eq <= tol["equilibrium_N"]) & (bound <= tol["bounds_mm"]) & (ext <= tol["bounds_mm"]) & (m["lambda_min"] > 0)
    failed = int(np.sum(~ok))
    residuals = np.maximum(eq, np.maximum(bound, ext))
    index, axis_errors = m["max_stiffness_index"], m["axis_error_deg"]
    stiffness = K[:, [0, 0, 1], [0, 1, 1]]
    dt = time_step(instance)
    # from the initial sliders when the path starts there (their step is rate-limited too)
    from_initial = d["rate_limit_from_initial"] and formulation == "rate-limited"
    moves = np.vstack([_initial_sliders(instance), l_path]) if from_initial else l_path
    steps = np.abs(np.diff(moves, axis=0))
    step_limit = d["limits"]["max_velocity_mm_s"] * dt
    largest_step = float(steps.max()) if steps.size else 0.0
    step_violation = max(0.0, largest_step - step_limit)
    metrics = {
        "points": d["point_count"],
        "failed_points": failed,
        "mean_max_stiffness_index": float(index.mean()),
        "min_max_stiffness_index": float(index.min()),
        "mean_axis_error_deg": float(np.mean(axis_errors)),
        "largest_step_mm": largest_step,
        "step_limit_mm": step_limit,
        "step_violation_mm": step_violation,
        "total_variation_mm": float(steps.sum()),
        "duration_s": dt * (len(l_path) - 1),
        **_waypoint_derivatives(moves, dt, d["limits"]),
        **waypoint_path_deviation(instance, l_path),
    }
    if d["objective"] == "directional":
        metrics.update(turning_metrics(instance, axis_errors, dt))
    limited = formulation != "raw"
    verified = failed == 0 and (not limited or step_violation <= tol["bounds_mm"])
    objective = metrics["mean_max_stiffness_index"] if d["objective"] == "max_stiffness" else metrics["mean_axis_error_deg"]
    return Verification(
        verified=bool(verified), objective=objective,
        primal_residual=max(float(residuals.max()), step_violation if limited else 0.0),
        metrics=metrics,
        artifacts={"sliders": l_path, "times": dt * np.arange(len(l_path)), "stiffness": stiffness,
                   "points": points},
    )


def _initial_sliders(instance: Instance) -> np.ndarray:
    return np.asarray(instance.data["initial_sliders_mm"], dtype=float).reshape(1, 6)


def turning_metrics(instance: Instance, axis_errors: np.ndarray, dt: float) -> dict:
    """Eq. 9 along the path (u the direction of travel, Fig. 6): ``initial_axis_error_deg``,
    the axis error of K (eq. 6) with the initial sliders at the first point, and
    ``aligned_from_s``, the time from which every point's axis error is at most
    ``ALIGNED_DEG`` to the path's end (NaN if the last point is off)."""
    d = instance.data
    points, tangents, _ = path_points(d["path"], d["point_count"])
    K = robot_of(instance).held_stiffness(_initial_sliders(instance).reshape(3, 2), points[0])
    off = np.flatnonzero(axis_errors > ALIGNED_DEG)
    aligned_from = math.nan if len(off) and off[-1] == len(axis_errors) - 1 else (off[-1] + 1 if len(off) else 0) * dt
    return {"initial_axis_error_deg": single.stiffness_metrics(K, tangents[0])["axis_error_deg"],
            "aligned_from_s": float(aligned_from)}


def motion(instance: Instance, formulation: str, x: np.ndarray) -> PathMotion:
    d = instance.data
    l_path = slider_path(instance, formulation, x)
    lim = d["limits"]
    return PathMotion(
        waypoints=l_path, times=time_step(instance) * np.arange(len(l_path)),
        max_velocity=np.full(6, lim["max_velocity_mm_s"]),
        max_acceleration=np.full(6, lim["max_acceleration_mm_s2"]),
        max_jerk=np.full(6, lim["max_jerk_mm_s3"]),
        sample_rate_hz=d["sample_rate_hz"],
    )


def score_motion(instance: Instance, formulation: str, x: np.ndarray, trajectory: SampledTrajectory) -> dict:
    """The sampled motion: duration, largest |velocity| and |acceleration| (the smoother's
    samples) and |jerk| (differences of the acceleration samples) against the limits, and
    the end-effector deviation from the path by forward kinetostatics at every sample
    (:meth:`CableRobot.forward_path`: continuation from the path's first point, batched)."""
    d = instance.data
    start = path_points(d["path"], d["point_count"])[0][0]
    positions, converged = robot_of(instance).forward_path(trajectory.position, start, d["external_force_N"])
    failures, positions = int(np.sum(~converged)), positions[converged]
    deviation = path_deviation(d["path"], positions) if len(positions) else np.array([math.nan])
    jerk = np.diff(trajectory.acceleration, axis=0) / np.diff(trajectory.t)[:, None]
    lim = d["limits"]
    return {
        "duration_s": trajectory.duration,
        "path_deviation_max_mm": float(np.max(deviation)),
        "path_deviation_rms_mm": float(np.sqrt(np.mean(deviation**2))),
        "forward_failures": failures,
        **_limit_metrics("velocity", trajectory.velocity, lim["max_velocity_mm_s"]),
        **_limit_metrics("acceleration", trajectory.acceleration, lim["max_acceleration_mm_s2"]),
        **_limit_metrics("jerk", jerk, lim["max_jerk_mm_s3"]),
    }


def waypoint_path_deviation(instance: Instance, l_path: np.ndarray) -> dict:
    """Deviation from the path at the waypoints themselves (rows without a smoother)."""
    d = instance.data
    points, _, _ = path_points(d["path"], d["point_count"])
    positions, _ = robot_of(instance).forward_batch(l_path, points, d["external_force_N"])  # NaN where none
    deviation = path_deviation(d["path"], positions)
    return {"path_deviation_max_mm": float(np.nanmax(deviation)) if np.isfinite(deviation).any() else math.nan,
            "path_deviation_rms_mm": float(np.sqrt(np.nanmean(deviation**2))) if np.isfinite(deviation).any() else math.nan}


def derive(frame):
    """``metric_loss_vs_raw_pct``: the loss of mean eq. 10 against the best verified ``raw``
    row of the same instance in the run (positive = lower than raw)."""
    mine = frame["problem"] == NAME
    if "metric_mean_max_stiffness_index" not in frame or not mine.any():
        return frame
    raw = frame[mine & (frame["formulation"] == "raw") & frame["verified"]]
    reference = raw.groupby("instance")["metric_mean_max_stiffness_index"].max()
    ref = frame.loc[mine, "instance"].map(reference)
    frame.loc[mine, "metric_loss_vs_raw_pct"] = 100.0 * (1.0 - frame.loc[mine, "metric_mean_max_stiffness_index"] / ref)
    return frame
