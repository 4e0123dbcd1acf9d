"""Benchmark: what the harness adds to a solve, to a row and to a command.

    python -m ocsuite.benchmarks.bench_runner [--rounds 3] [--repeats 30] [--cases 5000] [--skip a,a-cli,b,c,d]
        [--parts a,a-cli,b,c,d] [--cases-a stiffness,qp]

a. Suite over direct, per instance: the median solve time the suite records
   (``solve_time_s`` of a small run on one local worker, ``--repeats`` repeats) over the
   median of the same solver called in a tight loop on the same built formulation in this
   process (the suite's order and policy: one build and untimed warm-up per formulation,
   an untimed solve per case if warm-started, then ``--repeats`` timed solves), and the
   same ratio of the minima; the median over instances. Which of the two goes first
   alternates from round to round. ``casadi-sqpmethod`` on the 5 x 5 stiffness grid
   (eq. 10) and ``qpsolvers-daqp`` on the n = 6 nearest-accommodation QPs; iterations
   are compared too.
a-cli. The same cases through the command, against a direct call in a process of its own.
   Per round and case: (1) ``ocsuite run --problem-file F --instance P --backend B
   --settings default --smoother none --repeats N`` as a subprocess, in the environment
   this script was started in (no thread pinning of its own), its rows' ``solve_time_s``
   read from the run directory's ``results.parquet``; (2) a fresh Python subprocess that
   builds each formulation and its data through the problem (``get_problem(...).build`` and
   ``.data``) and calls the library itself (``casadi.nlpsol``, ``qpsolvers.solve_problem``)
   with the options the backend hands its solver (the profile's merged with the
   formulation's ``solver_options``, ``Backend.options_for``; the family's fixed options
   and its time-limit option as the worker's ``timeout_s`` gives it), in the worker's
   order and policy (one build and untimed warm-up per formulation, an untimed solve per
   case if warm-started), timing ``--repeats`` calls per instance with
   ``time.perf_counter`` (reading the solver's statistics for the iterations outside the
   timed call). The ratio per instance of the medians (and of the minima), its median
   over instances; the iterations compared where the backend reports them. Which of (1)
   and (2) goes first alternates from round to round; the 1-minute load average is read
   before and after each round, and each round is printed.
b. Runner overhead per row: a ``--cases`` run of a cheap case (``qpsolvers-daqp`` on an
   n = 3 QP, one repeat, one worker); the runner's time per row that the worker did not
   spend (time since the row before, minus the row's ``wall_time_s``), its mean in the
   first and the last tenth of the run (the mean counts work done every so many rows; the
   median, also given as a ratio, is steadier on a busy machine); then the one write of
   the tables at the end.
c. Fixed cost of the command line: a 1-case ``ocsuite run``, isolated and ``--in-process``,
   and ``ocsuite list`` (subprocess wall time).
d. ``ocsuite report`` of a ``smoke`` run (run once, with ``--jobs 2``, or ``--smoke-run
   DIR``) and of the committed baseline (``results/baseline`` of a checkout, or ``--baseline``):
   with an empty cache (``OCSUITE_CACHE_DIR``, see ``problems/cache.py``), and with the cache
   an earlier report of the same run left (what a report after a run or a re-report sees).

The commands of (c) and (d) run as subprocesses, bytecode caches on, after one untimed run.

Every measurement is repeated ``--rounds`` times; the table gives the median, the min and
the range over rounds. BLAS/OpenMP threads are pinned to 1 before numpy loads (in this
process and the direct subprocesses of (a-cli); the command's workers pin their own).
``--parts`` names the parts to run (default all), ``--skip`` those to leave out;
``--cases-a`` the cases of (a) and (a-cli).
"""

from __future__ import annotations

import os

USER_ENV = dict(os.environ)  # the environment this script was started in, before the pinning below
for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

from ocsuite import registry  # noqa: E402
from ocsuite.benchmarks.running.records import Case  # noqa: E402
from ocsuite.benchmarks.running.runner import c_output_to, run_local  # noqa: E402
from ocsuite.benchmarks.running.store import Instances, RunStore  # noqa: E402
from ocsuite.benchmarks.running.suite import Selection, case_id, plan_problem_files  # noqa: E402
from ocsuite.problems import get_problem  # noqa: E402
from ocsuite.problems.instances import bundled_file, load_instance_file  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
SOLVE_CASES = {  # --cases-a name: (label, instance file, instance pattern, backend)
    "stiffness": ("casadi-sqpmethod, stiffness grid", "stiffness_shaping.toml", "grid-max-stiffness/*", "casadi-sqpmethod"),
    "qp": ("qpsolvers-daqp, n = 6 QP", "inverse_accommodation.toml", "random-n6/*", "qpsolvers-daqp"),
}
PARTS = ("a", "a-cli", "b", "c", "d")
CHEAP = ("inverse_accommodation.toml", "random-n3/seed=200", "nearest", "qpsolvers-daqp")


Times = dict[tuple, list[float]]  # (instance, formulation) -> solve times
Iterations = dict[tuple, set]


def suite_times(plan, tmp: Path) -> tuple[Times, Iterations]:
    """The solve times a suite run records (one local worker)."""
    store = RunStore.create(tmp / f"run-{time.monotonic_ns()}", plan.cases, plan.sources, {"run_id": "bench"})
    run_local(plan.cases, store, store.instances(), jobs=1)
    store.close()
    store.release()
    times: Times = {}
    iterations: Iterations = {}
    for row in store._rows:
        key = (row["instance"], row["formulation"])
        times.setdefault(key, []).append(row["solve_time_s"])
        iterations.setdefault(key, set()).add(row["iterations"])
    return times, iterations


def direct_times(plan, backend_name: str, repeats: int) -> tuple[Times, Iterations]:
    """The same solver called in a tight loop, in the suite's order and with its policy: one
    build and warm-up per formulation, an untimed solve per case if warm-started."""
    backend = registry.get_backend(backend_name)
    instances = Instances(plan.sources)
    built: dict[str, object] = {}
    times: Times = {}
    iterations: Iterations = {}
    for case in plan.cases:
        key = (case.instance, case.formulation)
        if key in times:
            continue
        instance = instances.of(case)
        problem = get_problem(case.problem)
        data = problem.data(instance, case.formulation)
        form_key = problem.formulation_key(instance, case.formulation)
        with c_output_to(os.devnull), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            solver = built.get(form_key)
            if solver is None:
                solver = built[form_key] = backend.build(problem.build(instance, case.formulation), "default")
                solver.solve(data)
            elif backend.warm_start:
                solver.solve(data)
            reset = getattr(solver, "reset", None)
            samples, counts = [], set()
            for _ in range(repeats):
                if reset is not None:
                    reset()
                t = time.perf_counter()
                result = solver.solve(data)
                samples.append(time.perf_counter() - t)
                counts.add(result.iterations)
        times[key], iterations[key] = samples, counts
    return times, iterations


def suite_over_direct(file: str, pattern: str, backend: str, repeats: int, tmp: Path, direct_first: bool) -> dict:
    """Per instance: the suite's median (and min) solve time over the tight loop's; the median over instances."""
    plan = plan_problem_files([str(bundled_file(file))], _selection(pattern, backend, repeats))
    if direct_first:  # the order alternates between rounds: a drift in the machine's load cancels
        direct, direct_iterations = direct_times(plan, backend, repeats)
        suite, suite_iterations = suite_times(plan, tmp)
    else:
        suite, suite_iterations = suite_times(plan, tmp)
        direct, direct_iterations = direct_times(plan, backend, repeats)
    keys = list(direct)
    median = statistics.median
    return {"ratio": median(median(suite[k]) / median(direct[k]) for k in keys),
            "min_ratio": median(min(suite[k]) / min(direct[k]) for k in keys),
            "suite_s": median(median(suite[k]) for k in keys),
            "direct_s": median(median(direct[k]) for k in keys),
            "same_iterations": all(suite_iterations[k] == direct_iterations[k] for k in keys),
            "instances": len(keys)}


def _selection(pattern: str, backend: str, repeats: int) -> Selection:
    return Selection(instances=[pattern], backends=[backend], settings=["default"], smoothers=["none"], repeats=repeats)


def cli_times(file: str, pattern: str, backend: str, repeats: int, out: Path) -> tuple[Times, Iterations]:
    """The solve times of ``ocsuite run`` on the cases, from its ``results.parquet``."""
    args = ("run", "--problem-file", file, "--instance", pattern, "--backend", backend, "--settings", "default",
            "--smoother", "none", "--repeats", str(repeats), "--out", str(out))
    env = {k: v for k, v in USER_ENV.items() if k != "PYTHONDONTWRITEBYTECODE"}
    proc = subprocess.run(command(*args), capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        raise RuntimeError("ocsuite run exit {}: {}".format(proc.returncode, (proc.stderr.strip().splitlines() or [""])[-1]))
    import pandas  # after the command has finished

    rows = pandas.read_parquet(out / "results.parquet", columns=["instance", "formulation", "status", "solve_time_s", "iterations"])
    failed = rows[~rows["status"].isin(["optimal", "feasible"])]
    if len(failed):
        raise RuntimeError(f"ocsuite run: {len(failed)} rows not solved ({failed['status'].iloc[0]})")
    times: Times = {}
    iterations: Iterations = {}
    for instance, formulation, solve_time, count in rows[["instance", "formulation", "solve_time_s", "iterations"]].itertuples(index=False):
        key = (instance, formulation)
        times.setdefault(key, []).append(float(solve_time))
        iterations.setdefault(key, set()).add(None if count is None or math.isnan(count) else int(count))
    return times, iterations


def direct_child(spec_path: str) -> None:
    """In a fresh process: the cases of the spec solved by the library itself, with the
    options the backend hands its solver; the times and iterations written as JSON."""
    spec = json.loads(Path(spec_path).read_text())
    backend = registry.get_backend(spec["backend"])  # its options, options key and policy only: nothing is built by it
    key = backend.options_key
    by_name = {i.name: i for i in load_instance_file(bundled_file(spec["file"]))}
    limit = 0.45 * spec["timeout_s"]  # the worker's SOLVE_SHARE_OF_TIMEOUT of the case's timeout, less a setup of ~0
    built: dict[str, tuple] = {}
    times: dict[str, list[float]] = {}
    iterations: dict[str, list] = {}
    saved = os.dup(1), os.dup(2)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    os.dup2(null, 2)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for name, formulation_name in spec["cases"]:
                instance = by_name[name]
                problem = get_problem(instance.problem)
                data = problem.data(instance, formulation_name)
                form_key = problem.formulation_key(instance, formulation_name)
                if form_key not in built:
                    formulation = problem.build(instance, formulation_name)
                    options = backend.options_for(formulation, "default")
                    built[form_key] = _direct_solver(spec["backend"], key, formulation, options, limit)
                    fresh = True
                else:
                    fresh = False
                make_call, count_of = built[form_key]
                call = make_call(data)
                if fresh or backend.warm_start:
                    call()  # untimed: the warm-up of a new solver, or the case's own solve of a warm-started one
                samples, counts = [], []
                for _ in range(spec["repeats"]):
                    t = time.perf_counter()
                    call()
                    samples.append(time.perf_counter() - t)
                    counts.append(count_of())
                times[name], iterations[name] = samples, counts
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)
    Path(spec["out"]).write_text(json.dumps({"times": times, "iterations": iterations}))


def _direct_solver(backend_name: str, key: str, formulation, options: dict, limit: float):
    """(data -> the timed call, the last call's iterations) for one formulation, made with
    the library's own API and the options the backend's solver would pass it."""
    if backend_name.startswith("casadi-"):
        import casadi as ca
        from ocsuite.solvers import casadi_nlp

        plugin = backend_name.removeprefix("casadi-")
        opts = {"print_time": False, "record_time": True, **casadi_nlp._BASE[key], **options,
                **casadi_nlp.time_limit_options(key, limit)}
        f = formulation
        solver = ca.nlpsol(f"ocsuite_{plugin}", plugin, {"x": f.x, "p": f.p, "f": f.f, "g": f.g}, opts)

        def casadi_call(data):
            arguments = {"x0": data.x0, "p": data.p, "lbx": f.lbx if data.lbx is None else data.lbx,
                         "ubx": f.ubx if data.ubx is None else data.ubx, "lbg": f.lbg, "ubg": f.ubg}
            return lambda: solver(**arguments)["x"]

        return casadi_call, lambda: int(solver.stats()["iter_count"])
    if backend_name.startswith("qpsolvers-"):
        import numpy as np
        import qpsolvers
        import scipy.sparse as sp
        from ocsuite.solvers import qp as qp_family

        name = backend_name.removeprefix("qpsolvers-")
        opts = {**options, **qp_family.time_limit_options(key, limit)}
        q = formulation
        P, G, A = q.P, q.G, q.A
        if name not in qpsolvers.dense_solvers:
            P, G, A = (None if m is None else sp.csc_matrix(m) for m in (P, G, A))
        bounds = [None if v is None or not np.any(np.isfinite(v)) else v for v in (q.lb, q.ub)]
        problem = qpsolvers.Problem(P, q.q, G, q.h, A, q.b, *bounds)

        def qp_call(_data):
            def solve():
                solution = qpsolvers.solve_problem(problem, solver=name, **opts)
                if not solution.found:
                    raise RuntimeError(f"{name}: no solution")
            return solve

        return qp_call, lambda: None
    raise ValueError(f"no direct call for {backend_name} here (casadi-* NLP and qpsolvers-* backends only)")


def direct_subprocess_times(plan, file: str, backend: str, repeats: int, tmp: Path) -> tuple[Times, Iterations]:
    """:func:`direct_child` in a fresh Python process, on the plan's cases in its order."""
    cases, seen = [], set()
    for case in plan.cases:
        if (case.instance, case.formulation) not in seen:
            seen.add((case.instance, case.formulation))
            cases.append((case.instance, case.formulation))
    stamp = time.monotonic_ns()
    spec_path, out = tmp / f"direct-{stamp}.json", tmp / f"direct-{stamp}-out.json"
    spec_path.write_text(json.dumps({"file": file, "backend": backend, "repeats": repeats, "cases": cases,
                                     "timeout_s": plan.cases[0].timeout_s, "out": str(out)}))
    code = "import sys; from ocsuite.benchmarks.bench_runner import direct_child; direct_child(sys.argv[1])"
    proc = subprocess.run([sys.executable, "-c", code, str(spec_path)], capture_output=True, text=True, env=COMMAND_ENV)
    if proc.returncode != 0:
        raise RuntimeError("direct subprocess exit {}: {}".format(proc.returncode, (proc.stderr.strip().splitlines() or [""])[-1]))
    result = json.loads(out.read_text())
    formulation_of = dict(cases)
    times = {(name, formulation_of[name]): samples for name, samples in result["times"].items()}
    iterations = {(name, formulation_of[name]): set(counts) for name, counts in result["iterations"].items()}
    return times, iterations


def cli_over_direct(file: str, pattern: str, backend: str, repeats: int, tmp: Path, direct_first: bool) -> dict:
    """Per instance: the command's median (and min) solve time over the direct subprocess's;
    the median over instances."""
    plan = plan_problem_files([str(bundled_file(file))], _selection(pattern, backend, repeats))
    out = tmp / f"cli-{time.monotonic_ns()}"
    if direct_first:
        direct, direct_iterations = direct_subprocess_times(plan, file, backend, repeats, tmp)
        suite, suite_iterations = cli_times(file, pattern, backend, repeats, out)
    else:
        suite, suite_iterations = cli_times(file, pattern, backend, repeats, out)
        direct, direct_iterations = direct_subprocess_times(plan, file, backend, repeats, tmp)
    if set(suite) != set(direct) or any(len(suite[k]) != repeats for k in suite):
        raise RuntimeError(f"ocsuite run ran other cases than planned ({len(suite)} instances, {len(direct)} planned)")
    keys = list(direct)
    median = statistics.median
    ratios = [median(suite[k]) / median(direct[k]) for k in keys]
    compared = [k for k in keys if None not in suite_iterations[k] | direct_iterations[k]]
    return {"ratio": median(ratios), "min_ratio": median(min(suite[k]) / min(direct[k]) for k in keys),
            "first_ratio": ratios[0], "rest_ratio": median(ratios[1:]) if len(ratios) > 1 else ratios[0],
            "suite_s": median(median(suite[k]) for k in keys), "direct_s": median(median(direct[k]) for k in keys),
            "same_iterations": all(suite_iterations[k] == direct_iterations[k] for k in compared) if compared else None,
            "instances": len(keys)}


def runner_overhead(cases: int, tmp: Path) -> dict:
    """Runner time per row not spent in the worker, first and last tenth of a ``cases`` run."""
    file, name, formulation, backend = CHEAP
    base = next(i for i in load_instance_file(bundled_file(file)) if i.name == name)
    insts = [dataclasses.replace(base, name=f"bench-{k}") for k in range(cases)]
    plan = [Case(case_id=case_id(i.problem, i.name, formulation, backend, "default", "none", 0), suite="bench",
                 problem=i.problem, instance=i.name, source=i.source, formulation=formulation, backend=backend,
                 settings="default", smoother="none", repeat=0, seed=0, timeout_s=60.0, formulation_version="bench",
                 run_id="bench", executor="local", workers=1) for i in insts]
    stamps: list[float] = []
    walls: list[float] = []

    def progress(row) -> None:
        stamps.append(time.perf_counter())
        walls.append(row.wall_time_s)

    store = RunStore.create(tmp / f"run-{time.monotonic_ns()}", plan, {}, {"run_id": "bench"})
    run_local(plan, store, Instances.given(insts), jobs=1, progress=progress)
    t = time.perf_counter()
    store.close()
    tables = time.perf_counter() - t
    store.release()
    tenth = max(1, cases // 10)

    # each row's overhead: the time since the row before, minus the worker's time for it
    gaps = [stamps[k] - stamps[k - 1] - walls[k] for k in range(1, cases)]
    first, last = gaps[:tenth], gaps[-tenth:]
    return {"first": statistics.fmean(first), "last": statistics.fmean(last),
            "first_median": statistics.median(first), "last_median": statistics.median(last), "tables": tables}


def command(*args: str) -> list[str]:
    script = Path(sys.executable).with_name("ocsuite")
    return [str(script), *args] if script.is_file() else [sys.executable, "-m", "ocsuite", *args]


# as a user's shell runs the command: bytecode caches written and read (a machine that sets
# PYTHONDONTWRITEBYTECODE recompiles ocsuite's sources at every start, 0.1 s)
COMMAND_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def timed_command(*args: str, cache_dir: Path | None = None) -> float | str:
    """Wall time of the command in a subprocess; ``cache_dir``: its ``OCSUITE_CACHE_DIR``."""
    env = COMMAND_ENV if cache_dir is None else {**COMMAND_ENV, "OCSUITE_CACHE_DIR": str(cache_dir)}
    t = time.perf_counter()
    proc = subprocess.run(command(*args), capture_output=True, text=True, env=env)
    elapsed = time.perf_counter() - t
    if proc.returncode != 0:
        return "exit {}: {}".format(proc.returncode, (proc.stderr.strip().splitlines() or [""])[-1][:120])
    return elapsed


def summary(values: list) -> str:
    numbers = [v for v in values if isinstance(v, float)]
    if not numbers:
        return f"failed ({values[0]})"
    text = f"{statistics.median(numbers):9.3f} {min(numbers):9.3f}   {min(numbers):.3f}-{max(numbers):.3f}"
    return text + (f"  ({len(values) - len(numbers)} failed)" if len(numbers) < len(values) else "")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=30, help="timed solves per instance in (a) and (a-cli)")
    parser.add_argument("--cases", type=int, default=5000, help="cases of the run in (b)")
    parser.add_argument("--parts", default=",".join(PARTS), help=f"parts to run (comma list of {', '.join(PARTS)}; default all)")
    parser.add_argument("--skip", default="", help="parts to leave out (comma list, as --parts)")
    parser.add_argument("--cases-a", default=",".join(SOLVE_CASES), help=f"cases of (a) and (a-cli) (comma list of {', '.join(SOLVE_CASES)})")
    parser.add_argument("--smoke-run", type=Path, help="a finished smoke run for (d) (default: run one)")
    parser.add_argument("--baseline", type=Path, default=REPO / "results" / "baseline", help="the run of (d)'s second report")
    args = parser.parse_args()

    def names(text: str, known, what: str) -> list[str]:
        chosen = [s.strip() for s in text.split(",") if s.strip()]
        unknown = [s for s in chosen if s not in known]
        if unknown:
            parser.error(f"unknown {what}: {', '.join(unknown)} (known: {', '.join(known)})")
        return chosen

    skip = set(names(args.skip, PARTS, "part")) | (set(PARTS) - set(names(args.parts, PARTS, "part")))
    solve_cases = {name: SOLVE_CASES[name] for name in names(args.cases_a, SOLVE_CASES, "case of (a)")}
    lines: list[tuple[str, str, list]] = []  # (measure, unit, one value per round)
    per_round: list[str] = []  # (a-cli), round by round
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        if "a" not in skip:
            results = {label: [] for label, *_ in solve_cases.values()}
            for k in range(args.rounds):
                for label, *spec in solve_cases.values():
                    results[label].append(suite_over_direct(*spec, args.repeats, tmp, direct_first=bool(k % 2)))
            for label, rounds in results.items():
                same = all(r["same_iterations"] for r in rounds)
                lines.append((f"a. {label} ({rounds[0]['instances']} inst.): suite / direct", "ratio",
                              [r["ratio"] for r in rounds]))
                lines.append(("   the same, of the minima", "ratio", [r["min_ratio"] for r in rounds]))
                lines.append((f"   suite solve_time_s (iterations {'equal' if same else 'DIFFER'})", "ms",
                              [r["suite_s"] * 1e3 for r in rounds]))
                lines.append(("   direct tight loop", "ms", [r["direct_s"] * 1e3 for r in rounds]))
        if "a-cli" not in skip:
            for _, file, pattern, backend in solve_cases.values():  # untimed: bytecode caches, the file cache
                cli_over_direct(file, pattern, backend, 1, tmp, direct_first=False)
            results = {label: [] for label, *_ in solve_cases.values()}
            loads: list[tuple[float, float]] = []
            header = f"{'round':5s} {'first':7s}" + "".join(f" {label[:24]:>24s}" for label in results) + f" {'load before':>11s} {'after':>6s}"
            per_round.append("a-cli. per round: ocsuite run / direct subprocess, median over instances of the per-instance ratio of medians")
            per_round.append(header)
            for k in range(args.rounds):
                direct_first = bool(k % 2)
                before = os.getloadavg()[0]
                for label, *spec in solve_cases.values():
                    results[label].append(cli_over_direct(*spec, args.repeats, tmp, direct_first=direct_first))
                after = os.getloadavg()[0]
                loads.append((before, after))
                per_round.append(f"{k + 1:5d} {'direct' if direct_first else 'suite':7s}"
                                 + "".join(f" {results[label][-1]['ratio']:24.3f}" for label in results)
                                 + f" {before:11.2f} {after:6.2f}")
            for label, rounds in results.items():
                same = {r["same_iterations"] for r in rounds}
                word = "not reported" if same == {None} else ("equal" if same == {True} else "DIFFER")
                lines.append((f"a-cli. {label} ({rounds[0]['instances']} inst.): ocsuite run / direct subprocess", "ratio",
                              [r["ratio"] for r in rounds]))
                lines.append(("   the same, of the minima", "ratio", [r["min_ratio"] for r in rounds]))
                lines.append(("   the same, the worker's first instance alone", "ratio", [r["first_ratio"] for r in rounds]))
                lines.append(("   the same, median over the other instances", "ratio", [r["rest_ratio"] for r in rounds]))
                lines.append((f"   ocsuite run solve_time_s (iterations {word})", "ms", [r["suite_s"] * 1e3 for r in rounds]))
                lines.append(("   direct subprocess, library call", "ms", [r["direct_s"] * 1e3 for r in rounds]))
            lines.append(("a-cli. load average (1 min), before a round", "", [b for b, _ in loads]))
            lines.append(("   after the round", "", [a for _, a in loads]))
        if "b" not in skip:
            rounds = [runner_overhead(args.cases, tmp) for _ in range(args.rounds)]
            lines.append((f"b. runner overhead per row (mean), first tenth of {args.cases}", "ms", [r["first"] * 1e3 for r in rounds]))
            lines.append((f"   runner overhead per row (mean), last tenth of {args.cases}", "ms", [r["last"] * 1e3 for r in rounds]))
            lines.append(("   last tenth / first tenth", "ratio", [r["last"] / r["first"] for r in rounds]))
            lines.append(("   the same, of the medians over the rows", "ratio", [r["last_median"] / r["first_median"] for r in rounds]))
            lines.append(("   tables written at the end (once)", "ms", [r["tables"] * 1e3 for r in rounds]))
        if "c" not in skip:
            timed_command("list")  # untimed: writes the bytecode caches, warms the file cache
            one = ("run", "--problem", "inverse_accommodation", "--instance", "paper-eq20", "--backend", "qpsolvers-daqp",
                   "--smoother", "none")
            timed_command(*one, "--out", str(tmp / "one-warm-up"))
            lines.append(("c. ocsuite run, 1 case (subprocess)", "s",
                          [timed_command(*one, "--out", str(tmp / f"one-{k}")) for k in range(args.rounds)]))
            lines.append(("   the same, --in-process", "s",
                          [timed_command(*one, "--in-process", "--out", str(tmp / f"in-process-{k}")) for k in range(args.rounds)]))
            lines.append(("   ocsuite list (subprocess)", "s", [timed_command("list") for _ in range(args.rounds)]))
        if "d" not in skip:
            smoke = args.smoke_run
            if smoke is None:
                smoke = tmp / "smoke"
                subprocess.run(command("run", "--suite", "smoke", "--jobs", "2", "--out", str(smoke)), capture_output=True)
            for label, run in (("a smoke run", smoke), (args.baseline.name, args.baseline)):
                cold = [timed_command("report", str(run), "--out", str(tmp / f"cold-{run.name}-{k}"),
                                      cache_dir=tmp / f"cache-{run.name}-{k}") for k in range(args.rounds)]
                lines.append((f"d. ocsuite report of {label}, empty cache", "s", cold))
                warm = tmp / f"cache-{run.name}-0"  # filled by the first cold round
                lines.append((f"   ocsuite report of {label}, cache of an earlier report", "s",
                              [timed_command("report", str(run), "--out", str(tmp / f"warm-{run.name}-{k}"), cache_dir=warm)
                               for k in range(args.rounds)]))
    print(f"{args.rounds} rounds; threads pinned to 1; (a) {args.repeats} timed solves per instance; (b) {args.cases} cases, 1 worker;"
          f" {os.cpu_count()} CPUs, load average {' '.join(f'{v:.2f}' for v in os.getloadavg())} (1, 5, 15 min) at the end")
    for line in per_round:
        print(line)
    if per_round:
        print()
    width = max([len(m) for m, _, _ in lines] + [7])
    print(f"{'measure':{width}s} {'unit':5s} {'median':>9s} {'min':>9s}   min-max")
    for measure, unit, values in lines:
        print(f"{measure:{width}s} {unit:5s} {summary(values)}")


if __name__ == "__main__":
    main()
