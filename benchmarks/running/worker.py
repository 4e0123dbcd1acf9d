"""One case, from its description to its rows: build (timed), warm up (untimed), the
timed repeats back to back, then each repeat's answer verified with the problem's model,
smoothed (timed) and its motion scored.

Runs inside a worker process. Cases come in solver groups (``Case.group``): a
worker runs a whole group in plan order and builds its solvers once, at the group's
first case; a new group starts from fresh solvers. So the solves a built solver sees,
and the rows, are the same whatever the executor, the worker count or the shard.
Built formulations (pure, stateless) are kept for the life of the worker.

A worker gets the repeats of a case together (``Case.batch``) and times them one after
the other, with nothing in between: verifying and scoring an answer between two solves
would leave the caches cold for the next one (sub-millisecond solves then time up to
three times slower than in a loop). Every repeat's answer is kept and verified after the
last solve, and each repeat is still its own row.

A warm-started backend (``Backend.warm_start``) solves each case once, untimed, before
its timed repeats, so that every repeat starts from the state the case's own solve
leaves; a cold backend's solves are independent and need no such solve.

A case with ``Case.convergence`` (the suite's ``convergence = true``) gets its convergence
history after its timed repeats, from the built solver's optional ``record`` (an untimed
solve by a second solver: the timed one is never touched); the first row of the case
keeps it, with the problem's own objective of every iterate.

Before anything is built, a case that the problem's known-timeouts table covers
(:mod:`ocsuite.benchmarks.running.known_timeouts`) is skipped; after the formulation is
built, a backend may decline it (``Backend.skip``: a dense method on a large NLP). Either
way every repeat of the case is a ``skipped`` row saying why, no solver is built, and the
run goes on. A solver is built with a time limit per solve (:func:`solve_time_limit`), so
that a solver with a limit of its own stops itself (``time_limit``) before the runner's
hard timeout kills the worker (``timeout``).
"""

from __future__ import annotations

import gc
import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ocsuite import registry
from ocsuite.benchmarks.running import memory
from ocsuite.benchmarks.running.known_timeouts import known_timeout
from ocsuite.benchmarks.running.records import Case, Row
from ocsuite.problems import get_problem
from ocsuite.problems.instances import Instance
from ocsuite.backend import Convergence, SolveResult, takes_time_limit
from ocsuite.errors import InputError
from ocsuite.formulation import FormulationError, check_formulation, formulation_size

MAX_STORED_SAMPLES = 1000  # of a smoothed trajectory kept for the figures (scores use every sample)
# Each solve's time limit (Backend.build's time_limit_s) is this share of what the case's
# timeout_s leaves after the setup before the solver is built (the instance's data and the
# formulation). The runner's clock for the first repeat covers the setup, the solver's
# build, the untimed warm-up and the first timed solve: two solves, so each gets under half
# of what is left (a warm-started backend's later cases and a convergence recording also
# make two solves in one step of the runner). 0.45 = 0.9 / 2 leaves a tenth for the solver's
# build, the iteration a solver is in when its limit passes (it checks its clock between
# iterations) and handing the row back, so that a solve that stops itself at its limit is a
# time_limit row and not a killed worker. A warm-up that stops at the limit ends the case
# at once (every repeat a time_limit row), so a solver build of up to about half the
# timeout is covered there too. Verification is a step of its own, with the whole
# timeout_s. In-process runs (ocsuite run --in-process) have no time limit.
SOLVE_SHARE_OF_TIMEOUT = 0.45
MIN_TIME_LIMIT_S = 0.01  # what a solver is given when the setup left less (the runner is about to stop it)


def solve_time_limit(case: Case, setup_s: float) -> float | None:
    """The wall time each solve of a case may take, given ``setup_s`` seconds spent on its
    setup so far (None: no limit, in-process)."""
    if case.executor == "in-process":
        return None
    return max(MIN_TIME_LIMIT_S, SOLVE_SHARE_OF_TIMEOUT * (case.timeout_s - setup_s))


def _first_line(err: BaseException) -> str:
    text = f"{type(err).__name__}: {err}".strip()
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if len(lines) > 1 and "Error in Function::call" in lines[0]:
        # CasADi nests the cause under one "Error in Function::call for ..." line per
        # call level; the last line is the solver's own text ("Uncaught error in Bonmin")
        return f"{type(err).__name__}: {lines[-1].strip()}"[:300]
    return lines[0][:300] if lines else type(err).__name__


def _error_text(err: BaseException) -> str:
    """A row's message for an exception: its whole text, whose first line is the one-line
    summary (:func:`_first_line`); where that summary is not the text's own first line
    (CasADi's nested calls), the summary comes first and the whole text after it. The
    store keeps a long text whole in the artifacts (``records.MESSAGE_LIMIT``)."""
    summary = _first_line(err)
    text = f"{type(err).__name__}: {err}".strip()
    return text if text.startswith(summary) else f"{summary}\n{text}"


class Cache:
    """Formulations kept across the cases of one worker; built solvers of its current group."""

    def __init__(self) -> None:
        self.formulations: dict[str, Any] = {}
        self.sizes: dict[str, dict] = {}  # formulation key -> its variable, constraint and nonzero counts
        self.solvers: dict[str, Any] = {}
        self.group: tuple | None = None

    def enter(self, case: Case) -> None:
        """Drop the built solvers of the previous group when a new group starts."""
        if case.group != self.group:
            self.solvers.clear()
            self.group = case.group


def scaled_tolerances(instance: Instance, scale: float, key: str | None = "tolerances") -> Instance:
    """The instance with every number of its tolerances table (``Problem.tolerances_key``)
    multiplied by ``scale`` (the settings profile's verification tolerance). A problem
    whose key is None has no such table (its check does not depend on the profile); one
    whose instance lacks the table it names is refused, never judged at tolerances it did
    not choose."""
    if key is None:
        return instance
    tolerances = instance.data.get(key)
    if not isinstance(tolerances, dict):
        raise InputError(f"instance {instance.name}: no {key!r} table of verification tolerances (the problem's "
                         f"tolerances_key; set it to the table's key, or to None where the check has no tolerance)")
    if scale == 1.0:
        return instance
    data = {**instance.data, key: {k: v * scale if isinstance(v, (int, float)) else v for k, v in tolerances.items()}}
    return Instance(instance.problem, instance.name, data, instance.source)


def _ignore(_value: Any) -> None:
    pass


@dataclass
class _Setup:
    """What the repeats of a case share: the built solver and the solve's data."""

    problem: Any
    smoother: Any
    solver: Any
    data: Any
    judged: Instance  # the instance at the settings profile's tolerances
    shapes_reference: bool


def run_case(case: Case, instance: Instance, cache: Cache) -> Row:
    """One case of one repeat."""
    return run_repeats([case], instance, cache)[0]


def run_repeats(cases: list[Case], instance: Instance, cache: Cache,
                mark: Callable[[int], None] = _ignore, deliver: Callable[[Row], None] = _ignore,
                raise_errors: bool = False) -> list[Row]:
    """The repeats of one case (equal ``Case.batch``, in order): set up once, the timed
    solves back to back, then each answer verified and scored; ``deliver`` gets each row
    as soon as it is finished. ``mark(k)`` says that the k-th repeat's step begins (its
    solve, with the setup for the first; later its verification), so that a runner can
    time each step out and charge a crash to the repeat it happened in. An exception of a
    backend, smoother or model makes its rows ``error`` rows, or, with ``raise_errors``
    (``ocsuite run --in-process``), propagates with its traceback.

    A row's ``wall_time_s`` is its share of the worker's time: its own solve and
    verification, and for the first repeat the setup (build, warm-up). Every row's
    ``peak_rss_mb`` is the process's peak resident memory over the setup and the timed
    solves (:mod:`~ocsuite.benchmarks.running.memory`), reset before and read after them,
    outside the timed solves."""
    rows = [Row.for_case(case) for case in cases]
    peak_reset = memory.reset_peak()
    spent = [0.0] * len(rows)
    last = time.perf_counter()
    mark(0)
    setup: _Setup | None = None
    try:
        setup = _prepare(cases[0], instance, cache, rows)
    except Exception as err:  # a failing backend or model costs the case's rows only
        if raise_errors:
            raise
        for row in rows:
            row.status, row.message = "error", _error_text(err)
    results: list[SolveResult | None] = [None] * len(rows)
    if setup is not None:
        solver, data = setup.solver, setup.data
        reset = getattr(solver, "reset", None)  # optional: see ocsuite.backend.BuiltSolver
        split = callable(getattr(solver, "call", None)) and callable(getattr(solver, "result", None))
        # the worker's own objects (modules, cached formulations and solvers) out of the
        # collector's reach while it times: a collection during a solve then scans what the
        # solve allocated, as in a lean script, not everything the worker holds (freeze and
        # unfreeze move whole generations: no cost per object)
        gc.freeze()
        try:
            for k, row in enumerate(rows):
                if k:
                    mark(k)
                try:
                    if reset is not None:
                        reset()
                    if split:
                        t = time.perf_counter()
                        raw = solver.call(data)
                        done = time.perf_counter()
                        results[k] = solver.result(raw)
                    else:
                        t = time.perf_counter()
                        results[k] = solver.solve(data)
                        done = time.perf_counter()
                    row.solve_time_s = done - t
                except Exception as err:
                    if raise_errors:
                        raise
                    done = time.perf_counter()
                    row.status, row.message = "error", _error_text(err)
                spent[k] += done - last
                last = done
        finally:
            gc.unfreeze()
    peak = memory.peak_rss_mib(peak_reset)
    for row in rows:
        row.peak_rss_mb = peak
    history = None
    if setup is not None and cases[0].convergence and getattr(setup.solver, "record", None) is not None:
        mark(0)
        history = _record(setup)
        done = time.perf_counter()
        spent[0] += done - last
        last = done
    for k, (case, row, result) in enumerate(zip(cases, rows, results)):
        mark(k)
        if setup is not None and result is not None:
            try:
                _judge(setup, case, instance, row, result, raise_errors)
            except Exception as err:
                if raise_errors:
                    raise
                row.status, row.message = "error", _error_text(err)
        if k == 0 and history is not None:
            row.convergence = _history_arrays(setup, case, history)
        row.finish(spent[k] + time.perf_counter() - last)
        deliver(row)
        last = time.perf_counter()  # sending the row is the runner's time, not the row's
    return rows


def _record(setup: _Setup) -> Convergence | None:
    """The case's convergence history; None where the solver logs none, or its recording
    solve failed (the timed rows stand either way)."""
    try:
        return setup.solver.record(setup.data)
    except Exception:
        return None


def _history_arrays(setup: _Setup, case: Case, history: Convergence) -> dict[str, np.ndarray]:
    """The arrays stored as the case's history: per iteration, the problem's objective of the
    iterate (as verification computes it; NaN where the model cannot evaluate it), the
    solver's objective, both infeasibilities and the time."""
    objective = []
    for x in history.iterates:
        try:
            value = setup.problem.verify(setup.judged, case.formulation, x, setup.data).objective
        except Exception:
            value = None
        objective.append(np.nan if value is None else float(value))
    return {"iteration": np.arange(len(history.time_s)), "time_s": history.time_s,
            "objective": np.array(objective), "solver_objective": history.solver_objective,
            "primal_infeasibility": history.primal_infeasibility, "dual_infeasibility": history.dual_infeasibility,
            "iterations": np.array(-1 if history.iterations is None else history.iterations)}


def _prepare(case: Case, instance: Instance, cache: Cache, rows: list[Row]) -> _Setup | None:
    """The solver (built and warmed up at the group's first case that needs it) and the
    data of a case; None when the rows are already final (unavailable, skipped: a known
    timeout of the problem's table, or a formulation the backend declines)."""
    started = time.perf_counter()
    backend = registry.backends().get(case.backend)
    smoother = registry.smoother_registry().get(case.smoother)

    def every(**fields) -> None:
        for row in rows:
            for name, value in fields.items():
                setattr(row, name, value)

    if backend is None or not backend.available():
        every(status="unavailable", message=f"backend {case.backend!r} is not installed here")
        return None
    if smoother is None or not smoother.available():
        every(status="unavailable", message=f"smoother {case.smoother!r} is not installed here")
        return None
    problem = get_problem(case.problem)
    cache.enter(case)
    scale = backend.tolerance_scale(case.settings)
    every(objective_sense=problem.objective_sense(instance), warm_start=backend.warm_start, tolerance_scale=scale)
    formulation_name = case.formulation
    reason = known_timeout(problem, case.instance, formulation_name, case.backend, case.settings)
    if reason is not None:
        every(status="skipped", message=f"known timeout: {reason}")
        return None

    form_key = problem.formulation_key(instance, formulation_name)
    shapes_reference = problem.smooths == "reference"
    data = problem.data(instance, formulation_name)
    if shapes_reference and smoother.name != "none":
        # the smoother shapes the reference the controller follows, before the loop runs;
        # the repeats share it, and each row records the one smoothing
        reference_motion = problem.reference_motion(instance)
        if reference_motion is None:
            every(status="skipped", message="smoother: this instance has no reference to shape")
            return None
        t = time.perf_counter()
        reference = smoother.smooth(reference_motion)
        every(smooth_time_s=time.perf_counter() - t)
        data = problem.data(instance, formulation_name, reference)
    solver = cache.solvers.get(form_key)
    if solver is None:
        t = time.perf_counter()
        formulation = cache.formulations.get(form_key)
        if formulation is None:
            formulation = problem.build(instance, formulation_name)
            checked = time.perf_counter()
            try:  # the contract of its kind, untimed: a broken formulation is the problem's error, not the backend's
                check_formulation(formulation, problem.formulation_kinds(formulation_name))
            except FormulationError as err:
                raise FormulationError(f"problem {problem.name}: formulation {formulation_name!r} refused: {err}") from None
            cache.sizes[form_key] = formulation_size(formulation)
            t += time.perf_counter() - checked
            cache.formulations[form_key] = formulation
        every(size=problem.size(instance), **cache.sizes.get(form_key, {}))
        declined = backend.skip(formulation)
        if declined is not None:  # no solver is built; every repeat of the case says why
            every(status="skipped", message=declined)
            return None
        limit = solve_time_limit(case, time.perf_counter() - started)
        solver = _build(backend, formulation, case.settings, limit)
        rows[0].build_time_s = time.perf_counter() - t
        cache.solvers[form_key] = solver
        warm_up = solver.solve(data)  # untimed warm-up
    elif backend.warm_start:
        warm_up = solver.solve(data)  # untimed: the timed repeats start from the state this case leaves
    else:
        warm_up = None
    if getattr(warm_up, "status", None) == "time_limit":
        # each timed repeat would stop at the limit too: charged, not run (the runner's clock
        # of the first repeat then holds the setup and one solve, never two at the limit)
        text = warm_up.message or warm_up.backend_status
        every(status="time_limit", backend_status=warm_up.backend_status, iterations=warm_up.iterations,
              message=f"the untimed warm-up solve stopped at the solver's time limit"
                      f"{f' ({text})' if text else ''}; the timed repeats were not run, each would stop there too")
        return None
    every(size=problem.size(instance), **cache.sizes.get(form_key, {}))
    return _Setup(problem, smoother, solver, data, scaled_tolerances(instance, scale, problem.tolerances_key), shapes_reference)


def _build(backend: Any, formulation: Any, settings: str, time_limit_s: float | None) -> Any:
    """``backend.build`` with the solve time limit, where its ``build`` takes one."""
    if time_limit_s is None or not takes_time_limit(backend.build):
        return backend.build(formulation, settings)
    return backend.build(formulation, settings, time_limit_s=time_limit_s)


def _judge(setup: _Setup, case: Case, instance: Instance, row: Row, result: SolveResult, raise_errors: bool = False) -> None:
    """Verify one repeat's answer with the problem's model; smooth and score its motion."""
    problem, smoother, formulation_name = setup.problem, setup.smoother, case.formulation
    row.status, row.backend_status, row.message = result.status, result.backend_status, result.message
    row.iterations, row.backend_solve_time_s = result.iterations, result.backend_time_s
    if result.x is None or not np.all(np.isfinite(result.x)):
        row.message = row.message or "backend returned no finite solution"
        return

    check = problem.verify(setup.judged, formulation_name, result.x, setup.data)
    row.verified, row.objective, row.primal_residual = check.verified, check.objective, check.primal_residual
    row.metrics.update(check.metrics)
    # arrays are the same for every repeat of a case: the first repeat keeps them
    if not case.repeat:
        row.artifacts.update(check.artifacts)

    if smoother.name != "none" and not setup.shapes_reference:
        motion = problem.motion(instance, formulation_name, result.x)
        if motion is None:
            row.status, row.message = "skipped", "smoother: this instance has no motion to smooth"
            return
        t = time.perf_counter()
        try:
            trajectory = smoother.smooth(motion)
        except Exception as err:
            if raise_errors:
                raise
            row.smooth_time_s = time.perf_counter() - t
            row.status, row.message = "error", f"smoother: {_error_text(err)}"
            return
        row.smooth_time_s = time.perf_counter() - t
        row.metrics.update(problem.score_motion(instance, formulation_name, result.x, trajectory))
        if row.artifacts:  # for the figures: at most MAX_STORED_SAMPLES samples, the last one kept
            keep = np.unique(np.linspace(0, len(trajectory.t) - 1, min(len(trajectory.t), MAX_STORED_SAMPLES)).round().astype(int))
            row.artifacts.update(smoothed_t=trajectory.t[keep], smoothed_position=trajectory.position[keep])
