"""One case, from its description to its row: build (timed), warm up (untimed),
solve (timed), verify with the problem's model, smooth (timed) and score the motion.

Runs inside a worker process. Built formulations and solvers are cached for the life
of the worker, so instances that share a formulation reuse one built solver.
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
EXTRA_COLUMNS = ("case_id", "objective_sense", "backend_solve_time_s", "timeout_s", "executor", "workers")
SUCCESS_STATUSES = ("optimal", "feasible")
ARTIFACTS_KEY = "_artifacts"  # arrays travel with the row to the store, never into the table
MAX_STORED_SAMPLES = 1000  # of a smoothed trajectory kept for the figures (scores use every sample)


def base_row(case: dict) -> dict:
    """A row with the case's identity filled in and every result column empty."""
    row = {c: None for c in CORE_COLUMNS + EXTRA_COLUMNS}
    for key in ("run_id", "suite", "problem", "formulation", "backend", "settings",
                "smoother", "repeat", "seed", "case_id", "timeout_s", "executor", "workers"):
        row[key] = case.get(key)
    row["instance"] = case["instance"]["name"]
    row.update(verified=False, success=False, build_time_s=0.0, solve_time_s=math.nan,
               smooth_time_s=0.0, wall_time_s=math.nan, backend_status="", message="")
    return row


def _first_line(err: BaseException) -> str:
    text = f"{type(err).__name__}: {err}".strip()
    lines = [ln for ln in text.splitlines() if ln.strip()]
    return lines[0][:300] if lines else type(err).__name__


class Cache:
    """Formulations and built solvers kept across the cases of one worker."""

    def __init__(self) -> None:
        self.formulations: dict[tuple, Any] = {}
        self.solvers: dict[tuple, Any] = {}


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
    row["objective_sense"] = problem.objective_sense(instance)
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
    solver_key = (form_key, case["backend"], case["settings"])
    solver = cache.solvers.get(solver_key)
    if solver is None:
        t = time.perf_counter()
        formulation = cache.formulations.get(form_key)
        if formulation is None:
            formulation = cache.formulations[form_key] = problem.build(instance, formulation_name)
        solver = backend.build(formulation, case["settings"])
        row["build_time_s"] = time.perf_counter() - t
        solver.solve(data)  # untimed warm-up
        cache.solvers[solver_key] = solver

    t = time.perf_counter()
    result = solver.solve(data)
    row["solve_time_s"] = time.perf_counter() - t
    row.update(status=result.status, backend_status=result.backend_status,
               iterations=result.iterations, backend_solve_time_s=result.backend_time_s,
               message=result.message)
    if result.x is None or not np.all(np.isfinite(result.x)):
        row["message"] = row["message"] or "backend returned no finite solution"
        return

    check = (problem.verify(instance, formulation_name, result.x, data) if shapes_reference
             else problem.verify(instance, formulation_name, result.x))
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
