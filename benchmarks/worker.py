"""One case, from its description to its row: build (timed), warm up (untimed),
solve (timed), verify with the problem's model, smooth (timed) and score the motion.

Runs inside a worker process. Cases come in solver groups (``Case.group``): a
worker runs a whole group in plan order and builds its solvers once, at the group's
first case; a new group starts from fresh solvers. So the solves a built solver sees,
and the rows, are the same whatever the executor, the worker count or the shard.
Built formulations (pure, stateless) are kept for the life of the worker.

A warm-started backend (``Backend.warm_start``) solves each case once, untimed, before
the timed solve, so that every repeat of a case starts from the state the case's own
solve leaves; a cold backend's solves are independent and need no such solve.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ocsuite import solvers
from ocsuite.benchmarks.records import Case, Row
from ocsuite.problems import get_problem
from ocsuite.problems.instances import Instance

MAX_STORED_SAMPLES = 1000  # of a smoothed trajectory kept for the figures (scores use every sample)


def _first_line(err: BaseException) -> str:
    text = f"{type(err).__name__}: {err}".strip()
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if len(lines) > 1 and "Error in Function::call" in lines[0]:
        # CasADi nests the cause under one "Error in Function::call for ..." line per
        # call level; the last line is the solver's own text ("Uncaught error in Bonmin")
        return f"{type(err).__name__}: {lines[-1].strip()}"[:300]
    return lines[0][:300] if lines else type(err).__name__


class Cache:
    """Formulations kept across the cases of one worker; built solvers of its current group."""

    def __init__(self) -> None:
        self.formulations: dict[str, Any] = {}
        self.solvers: dict[str, Any] = {}
        self.group: tuple | None = None

    def enter(self, case: Case) -> None:
        """Drop the built solvers of the previous group when a new group starts."""
        if case.group != self.group:
            self.solvers.clear()
            self.group = case.group


def scaled_tolerances(instance: Instance, scale: float) -> Instance:
    """The instance with every number of its ``tolerances`` table multiplied by ``scale``
    (the settings profile's verification tolerance)."""
    tolerances = instance.data.get("tolerances")
    if scale == 1.0 or not isinstance(tolerances, dict):
        return instance
    data = {**instance.data, "tolerances": {k: v * scale if isinstance(v, (int, float)) else v
                                            for k, v in tolerances.items()}}
    return Instance(instance.problem, instance.name, data, instance.source)


def run_case(case: Case, instance: Instance, cache: Cache) -> Row:
    started = time.perf_counter()
    row = Row.for_case(case)
    try:
        _run(case, instance, cache, row)
    except Exception as err:  # a failing backend or model costs this row only
        row.status = "error"
        row.message = _first_line(err)
    row.finish(time.perf_counter() - started)
    return row


def _run(case: Case, instance: Instance, cache: Cache, row: Row) -> None:
    backend = solvers.backends().get(case.backend)
    smoother = solvers.smoother_registry().get(case.smoother)
    if backend is None or not backend.available():
        row.status, row.message = "unavailable", f"backend {case.backend!r} is not installed here"
        return
    if smoother is None or not smoother.available():
        row.status, row.message = "unavailable", f"smoother {case.smoother!r} is not installed here"
        return
    problem = get_problem(case.problem)
    cache.enter(case)
    row.objective_sense = problem.objective_sense(instance)
    row.warm_start = backend.warm_start
    scale = row.tolerance_scale = backend.tolerance_scale(case.settings)
    formulation_name = case.formulation

    form_key = problem.formulation_key(instance, formulation_name)
    shapes_reference = problem.smooths == "reference"
    data = problem.data(instance, formulation_name)
    if shapes_reference and smoother.name != "none":
        # the smoother shapes the reference the controller follows, before the loop runs
        reference_motion = problem.reference_motion(instance)
        if reference_motion is None:
            row.status, row.message = "skipped", "smoother: this instance has no reference to shape"
            return
        t = time.perf_counter()
        reference = smoother.smooth(reference_motion)
        row.smooth_time_s = time.perf_counter() - t
        data = problem.data(instance, formulation_name, reference)
    solver = cache.solvers.get(form_key)
    if solver is None:
        t = time.perf_counter()
        formulation = cache.formulations.get(form_key)
        if formulation is None:
            formulation = cache.formulations[form_key] = problem.build(instance, formulation_name)
        solver = backend.build(formulation, case.settings)
        row.build_time_s = time.perf_counter() - t
        cache.solvers[form_key] = solver
        solver.solve(data)  # untimed warm-up
    elif backend.warm_start:
        solver.solve(data)  # untimed: the timed solve starts from the state this case leaves
    reset = getattr(solver, "reset", None)  # optional: see ocsuite.solvers.base.BuiltSolver
    if reset is not None:
        reset()

    t = time.perf_counter()
    result = solver.solve(data)
    row.solve_time_s = time.perf_counter() - t
    row.status, row.backend_status, row.message = result.status, result.backend_status, result.message
    row.iterations, row.backend_solve_time_s = result.iterations, result.backend_time_s
    if result.x is None or not np.all(np.isfinite(result.x)):
        row.message = row.message or "backend returned no finite solution"
        return

    judged = scaled_tolerances(instance, scale)
    check = problem.verify(judged, formulation_name, result.x, data)
    row.verified, row.objective, row.primal_residual = check.verified, check.objective, check.primal_residual
    row.metrics.update(check.metrics)
    # arrays are the same for every repeat of a case: the first repeat keeps them
    if not case.repeat:
        row.artifacts.update(check.artifacts)

    if smoother.name != "none" and not shapes_reference:
        motion = problem.motion(instance, formulation_name, result.x)
        if motion is None:
            row.status, row.message = "skipped", "smoother: this instance has no motion to smooth"
            return
        t = time.perf_counter()
        try:
            trajectory = smoother.smooth(motion)
        except Exception as err:
            row.smooth_time_s = time.perf_counter() - t
            row.status, row.message = "error", f"smoother: {_first_line(err)}"
            return
        row.smooth_time_s = time.perf_counter() - t
        row.metrics.update(problem.score_motion(instance, formulation_name, result.x, trajectory))
        if row.artifacts:  # for the figures: at most MAX_STORED_SAMPLES samples, the last one kept
            keep = np.unique(np.linspace(0, len(trajectory.t) - 1, min(len(trajectory.t), MAX_STORED_SAMPLES)).round().astype(int))
            row.artifacts.update(smoothed_t=trajectory.t[keep], smoothed_position=trajectory.position[keep])
