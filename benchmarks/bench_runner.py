"""Benchmark: what the harness adds to a solve, to a row and to a command.

    python -m ocsuite.benchmarks.bench_runner [--rounds 3] [--repeats 30] [--cases 5000] [--skip a,b,c,d]

a. Suite over direct, per instance: the median solve time the suite records
   (``solve_time_s`` of a small run on one local worker, ``--repeats`` repeats) over the
   median of the same solver called in a tight loop on the same built formulation in this
   process (the suite's order and policy: one build and untimed warm-up per formulation,
   an untimed solve per case if warm-started, then ``--repeats`` timed solves), and the
   same ratio of the minima; the median over instances. Which of the two goes first
   alternates from round to round. ``casadi-sqpmethod`` on the 5 x 5 stiffness grid
   (eq. 10) and ``qpsolvers-daqp`` on the n = 6 nearest-accommodation QPs; iterations
   are compared too.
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
the range over rounds. BLAS/OpenMP threads are pinned to 1 before numpy loads.
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import dataclasses  # noqa: E402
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
SOLVE_CASES = {  # name: (instance file, instance pattern, backend)
    "casadi-sqpmethod, stiffness grid": ("stiffness_shaping.toml", "grid-max-stiffness/*", "casadi-sqpmethod"),
    "qpsolvers-daqp, n = 6 QP": ("inverse_accommodation.toml", "random-n6/*", "qpsolvers-daqp"),
}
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
    sel = Selection(instances=[pattern], backends=[backend], settings=["default"], smoothers=["none"], repeats=repeats)
    plan = plan_problem_files([str(bundled_file(file))], sel)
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
    parser.add_argument("--repeats", type=int, default=30, help="timed solves per instance in (a)")
    parser.add_argument("--cases", type=int, default=5000, help="cases of the run in (b)")
    parser.add_argument("--skip", default="", help="parts to leave out (comma list of a, b, c, d)")
    parser.add_argument("--smoke-run", type=Path, help="a finished smoke run for (d) (default: run one)")
    parser.add_argument("--baseline", type=Path, default=REPO / "results" / "baseline", help="the run of (d)'s second report")
    args = parser.parse_args()
    skip = {s.strip() for s in args.skip.split(",") if s.strip()}
    lines: list[tuple[str, str, list]] = []  # (measure, unit, one value per round)
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        if "a" not in skip:
            results = {label: [] for label in SOLVE_CASES}
            for k in range(args.rounds):
                for label, spec in SOLVE_CASES.items():
                    results[label].append(suite_over_direct(*spec, args.repeats, tmp, direct_first=bool(k % 2)))
            for label, rounds in results.items():
                same = all(r["same_iterations"] for r in rounds)
                lines.append((f"a. {label} ({rounds[0]['instances']} inst.): suite / direct", "ratio",
                              [r["ratio"] for r in rounds]))
                lines.append(("   the same, of the minima", "ratio", [r["min_ratio"] for r in rounds]))
                lines.append((f"   suite solve_time_s (iterations {'equal' if same else 'DIFFER'})", "ms",
                              [r["suite_s"] * 1e3 for r in rounds]))
                lines.append(("   direct tight loop", "ms", [r["direct_s"] * 1e3 for r in rounds]))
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
    print(f"{args.rounds} rounds; threads pinned to 1; (a) {args.repeats} timed solves per instance; (b) {args.cases} cases, 1 worker")
    width = max([len(m) for m, _, _ in lines] + [7])
    print(f"{'measure':{width}s} {'unit':5s} {'median':>9s} {'min':>9s}   min-max")
    for measure, unit, values in lines:
        print(f"{measure:{width}s} {unit:5s} {summary(values)}")


if __name__ == "__main__":
    main()
