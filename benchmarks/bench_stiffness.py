"""Benchmark: stiffness shaping solve times over the workspace grid, and runner overhead.

    python -m ocsuite.benchmarks.bench_stiffness [--repeats 20] [--overhead-cases 200]

1. Per backend: one parametric solver built once for the maximum-stiffness
   formulation (eq. 10), one untimed warm-up per grid point, then ``--repeats`` timed
   solves per point of the 5 x 5 grid; median and min per solve, and the ratio of each
   backend's median to the fastest one (measured in this one run).
2. Runner overhead per case: the local executor runs ``--overhead-cases`` cases of
   the fastest backend on one worker; overhead = time from dispatch to the stored row,
   minus the worker's own time for the case (build, solve, verification).

BLAS/OpenMP threads are pinned to 1 before numpy loads.
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import statistics  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from ocsuite import solvers  # noqa: E402
from ocsuite.benchmarks.runner import c_output_to, run_local  # noqa: E402
from ocsuite.benchmarks.records import Case  # noqa: E402
from ocsuite.solvers.base import SUCCESS_STATUSES  # noqa: E402
from ocsuite.benchmarks.store import Instances, RunStore  # noqa: E402
from ocsuite.benchmarks.suite import case_id  # noqa: E402
from ocsuite.problems.cable_robot import stiffness_shaping as ss  # noqa: E402
from ocsuite.problems.instances import bundled_file, load_instance_file  # noqa: E402

FORMULATION = "eq10"


def grid_instances():
    return [i for i in load_instance_file(bundled_file("stiffness_shaping.toml"))
            if i.name.startswith("grid-max-stiffness/")]


def time_backend(name: str, grid, repeats: int) -> dict:
    backend = solvers.get_backend(name)
    t = time.perf_counter()
    solver = backend.build(ss.build(grid[0], FORMULATION), "default")
    build = time.perf_counter() - t
    data = [ss.data(inst, FORMULATION) for inst in grid]
    times, verified = [], 0
    for inst, d in zip(grid, data):
        solver.solve(d)  # warm-up, untimed
        for _ in range(repeats):
            t = time.perf_counter()
            result = solver.solve(d)
            times.append(time.perf_counter() - t)
        verified += ss.verify(inst, FORMULATION, result.x).verified and result.status in SUCCESS_STATUSES
    return {"backend": name, "build_s": build, "median_s": statistics.median(times),
            "min_s": min(times), "success": f"{verified}/{len(grid)}"}


def runner_overhead(backend: str, grid, cases: int) -> list[float]:
    plan = []
    for k in range(cases):
        inst = grid[k % len(grid)]
        repeat = k // len(grid)
        plan.append(Case(case_id=case_id(inst.problem, inst.name, FORMULATION, backend, "default", "none", repeat),
                         suite="bench", problem=inst.problem, instance=inst.name, source=inst.source,
                         formulation=FORMULATION, backend=backend, settings="default", smoother="none",
                         repeat=repeat, seed=0, timeout_s=60.0, formulation_version="bench", run_id="bench",
                         executor="local", workers=1))
    with tempfile.TemporaryDirectory() as tmp:
        store = RunStore.create(Path(tmp) / "run", plan, {}, {"run_id": "bench"})
        stats = run_local(plan, store, Instances.given(grid), jobs=1)
        store.close()
    return stats.overhead_s[len(grid):]  # the first pass includes forkserver and worker start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--overhead-cases", type=int, default=200)
    parser.add_argument("--backend", action="append", help="backends to time (default: every available NLP backend)")
    args = parser.parse_args()
    grid = grid_instances()
    names = args.backend or sorted(n for n, b in solvers.backends().items() if "nlp" in b.kinds and b.available())
    print(f"maximum stiffness (eq. 10), {len(grid)} grid points, {args.repeats} timed solves per point, threads pinned to 1")
    with c_output_to(os.devnull):
        rows = [time_backend(name, grid, args.repeats) for name in names]
    best = min(r["median_s"] for r in rows)
    print(f"{'backend':20s} {'median ms':>10s} {'min ms':>9s} {'x best':>7s} {'build ms':>9s} {'verified':>9s}")
    for r in sorted(rows, key=lambda r: r["median_s"]):
        print(f"{r['backend']:20s} {r['median_s'] * 1e3:10.3f} {r['min_s'] * 1e3:9.3f} "
              f"{r['median_s'] / best:7.1f} {r['build_s'] * 1e3:9.1f} {r['success']:>9s}")
    fastest = min(rows, key=lambda r: r["median_s"])["backend"]
    overhead = runner_overhead(fastest, grid, args.overhead_cases)
    print(f"runner overhead per case ({fastest}, 1 worker, {len(overhead)} cases after the first pass): "
          f"median {statistics.median(overhead) * 1e3:.3f} ms, min {min(overhead) * 1e3:.3f} ms")


if __name__ == "__main__":
    main()
