"""One case, from its description to its row: build (timed), warm up (untimed),
solve (timed), verify with the problem's model, smooth (timed) and score the motion.

Runs inside a worker process. Cases come in solver groups (:func:`group_key`): a
worker runs a whole group in plan order and builds its solvers once, at the group's
first case; a new group starts from fresh solvers. So the solves a built solver sees,
and the rows, are the same whatever the executor, the worker count or the shard.
Built formulations (pure, stateless) are kept for the life of the worker.

A warm-started backend (``Backend.warm_start``) solves each case once, untimed, before
the timed solve, so that every repeat of a case starts from the state the case's own
solve leaves; a cold backend's solves are independent and need no such solve.
"""

from __future__ import annotations

import math
import time
import traceback
from typing import Any

import numpy as np

import solvers
from problems import get_problem
from problems.instances import Instance

CORE_COLUMNS = (
    "run_id", "suite", "problem", "instance", "formulation", "backend", "settings",
    "smoother", "repeat", "seed", "status", "verified", "success", "objective",
    "primal_residual", "iterations", "build_time_s", "solve_time_s", "smooth_time_s",
    "wall_time_s", "backend_status", "message",
)
EXTRA_COLUMNS = ("case_id", "objective_sense", "backend_solve_time_s", "timeout_s", "executor", "workers",
                 "warm_start", "tolerance_scale", "formulation_version")
SUCCESS_STATUSES = ("optimal", "feasible")
ARTIFACTS_KEY = "_artifacts"  # arrays travel with the row to the store, never into the table
MAX_STORED_SAMPLES = 1000  # of a smoothed trajectory kept for the figures (scores use every sample)


def base_row(case: dict) -> dict:
    """A row with the case's identity filled in and every result column empty."""
    row = {c: None for c in CORE_COLUMNS + EXTRA_COLUMNS}
    for key in ("run_id", "suite", "problem", "formulation", "backend", "settings",
                "smoother", "repeat", "seed", "case_id", "timeout_s", "executor", "workers", "formulation_version"):
        row[key] = case.get(key)
    row["instance"] = case["instance"]["name"]
    row.update(verified=False, success=False, build_time_s=0.0, solve_time_s=math.nan,
               smooth_time_s=0.0, wall_time_s=math.nan, backend_status="", message="")
    return row


def _first_line(err: BaseException) -> str:
    text = f"{type(err).__name__}: {err}".strip()
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if len(lines) > 1 and "Error in Function::call" in lines[0]:
        # CasADi nests the cause under one "Error in Function::call for ..." line per
        # call level; the last line is the solver's own text ("Uncaught error in Bonmin")
        return f"{type(err).__name__}: {lines[-1].strip()}"[:300]
    return lines[0][:300] if lines else type(err).__name__


def group_key(case: dict) -> tuple:
    """The solver group of a case: cases with equal keys share built solvers, run on one
    worker in plan order and are never split between workers or shards."""
    return (case["problem"], case["instance"]["source"], case["formulation"],
            case["backend"], case["settings"])


class Cache:
    """Formulations kept across the cases of one worker; built solvers of its current group."""

    def __init__(self) -> None:
        self.formulations: dict[tuple, Any] = {}
        self.solvers: dict[tuple, Any] = {}
        self.group: tuple | None = None

    def enter(self, case: dict) -> None:
        """Drop the built solvers of the previous group when a new group starts."""
        key = group_key(case)
        if key != self.group:
            self.solvers.clear()
            self.group = key


def scaled_tolerances(instance: Instance, scale: float) -> Instance:
    """The instance with every number of its ``tolerances`` table multiplied by ``scale``
    (the settings profile's verification tolerance)."""
    tolerances = instance.data.get("tolerances")
    if scale == 1.0 or not isinstance(tolerances, dict):
        return instance
    data = {**instance.data, "tolerances": {k: v * scale if isinstance(v, (int, float)) else v
                                            for k, v in tolerances.items()}}
    return Instance(instance.problem, instance.name, data, instance.source)


def failure_message(row: dict) -> str:
    """Why a row is not a success, where the backend gave no message of its own."""
    if row["status"] in SUCCESS_STATUSES:
        residual = row.get("primal_residual")
        detail = f" (primal residual {residual:.3g})" if isinstance(residual, float) and math.isfinite(residual) else ""
        return f"reported {row['status']} but the problem's verification rejected the answer{detail}"
    if row.get("backend_status"):
        return f"{row['backend']} returned status {row['backend_status']!r} ({row['status']})"
    return f"{row['backend']}: {row['status']} without a message"


def run_case(case: dict, cache: Cache) -> dict:
    started = time.perf_counter()
    row = base_row(case)
    try:
        _run(case, cache, row)
    except Exception as err:  # a failing backend or model costs this row only
        row["status"] = "error"
        row["message"] = _first_line(err)
        row["traceback"] = traceback.format_exc(limit=5)
    row["success"] = bool(row["status"] in SUCCESS_STATUSES and row["verified"])
    if not row["success"] and not row["message"]:
        row["message"] = failure_message(row)
    row["wall_time_s"] = time.perf_counter() - started
    row.pop("traceback", None)
    return row


def _run(case: dict, cache: Cache, row: dict) -> None:
    backend = solvers.backends().get(case["backend"])
    smoother = solvers.smoother_registry().get(case["smoother"])
    if backend is None or not backend.available():
        row.update(status="unavailable", message=f"backend {case['backend']!r} is not installed here")
        return
    if smoother is None or not smoother.available():
        row.update(status="unavailable", message=f"smoother {case['smoother']!r} is not installed here")
        return
    problem = get_problem(case["problem"])
    instance = Instance(**case["instance"])
    cache.enter(case)
    row["objective_sense"] = problem.objective_sense(instance)
    row["warm_start"] = backend.warm_start
    scale = row["tolerance_scale"] = backend.tolerance_scale(case["settings"])
    formulation_name = case["formulation"]

    form_key = problem.formulation_key(instance, formulation_name)
    shapes_reference = getattr(problem, "SMOOTHS", "answer") == "reference"
    data = problem.data(instance, formulation_name)
    if shapes_reference and smoother.name != "none":
        # the smoother shapes the reference the controller follows, before the loop runs
        reference_motion = problem.reference_motion(instance)
        if reference_motion is None:
            row.update(status="skipped", message="smoother: this instance has no reference to shape")
            return
        t = time.perf_counter()
        reference = smoother.smooth(reference_motion)
        row["smooth_time_s"] = time.perf_counter() - t
        data = problem.data(instance, formulation_name, reference)
    solver = cache.solvers.get(form_key)
    if solver is None:
        t = time.perf_counter()
        formulation = cache.formulations.get(form_key)
        if formulation is None:
            formulation = cache.formulations[form_key] = problem.build(instance, formulation_name)
        solver = backend.build(formulation, case["settings"])
        row["build_time_s"] = time.perf_counter() - t
        cache.solvers[form_key] = solver
        solver.solve(data)  # untimed warm-up
    elif backend.warm_start:
        solver.solve(data)  # untimed: the timed solve starts from the state this case leaves
    reset = getattr(solver, "reset", None)  # optional: see solvers.base.BuiltSolver
    if reset is not None:
        reset()

    t = time.perf_counter()
    result = solver.solve(data)
    row["solve_time_s"] = time.perf_counter() - t
    row.update(status=result.status, backend_status=result.backend_status,
               iterations=result.iterations, backend_solve_time_s=result.backend_time_s,
               message=result.message)
    if result.x is None or not np.all(np.isfinite(result.x)):
        row["message"] = row["message"] or "backend returned no finite solution"
        return

    judged = scaled_tolerances(instance, scale)
    check = (problem.verify(judged, formulation_name, result.x, data) if shapes_reference
             else problem.verify(judged, formulation_name, result.x))
    row.update(verified=check.verified, objective=check.objective,
               primal_residual=check.primal_residual)
    row.update({f"metric_{k}": v for k, v in check.metrics.items()})
    # arrays are the same for every repeat of a case: the first repeat keeps them
    artifacts = dict(check.artifacts) if not case.get("repeat") else {}
    if artifacts:
        row[ARTIFACTS_KEY] = artifacts  # completed in place by the smoother below

    if smoother.name != "none" and not shapes_reference:
        motion = problem.motion(instance, formulation_name, result.x)
        if motion is None:
            row.update(status="skipped", message="smoother: this instance has no motion to smooth")
            return
        t = time.perf_counter()
        try:
            trajectory = smoother.smooth(motion)
        except Exception as err:
            row["smooth_time_s"] = time.perf_counter() - t
            row.update(status="error", message=f"smoother: {_first_line(err)}")
            return
        row["smooth_time_s"] = time.perf_counter() - t
        scores = problem.score_motion(instance, formulation_name, result.x, trajectory)
        row.update({f"metric_{k}": v for k, v in scores.items()})
        if artifacts:  # for the figures: at most MAX_STORED_SAMPLES samples, the last one kept
            keep = np.unique(np.linspace(0, len(trajectory.t) - 1, min(len(trajectory.t), MAX_STORED_SAMPLES)).round().astype(int))
            artifacts.update(smoothed_t=trajectory.t[keep], smoothed_position=trajectory.position[keep])
