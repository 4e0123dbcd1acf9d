"""Benchmark: stiffness shaping solve times over the workspace grid, and runner overhead.

    python -m ocsuite.problems.cable_robot.bench_stiffness [--repeats 20] [--overhead-cases 200]
    python -m ocsuite.problems.cable_robot.bench_stiffness --verification [--rounds 3] [--repeats 20]

1. Per backend: one parametric solver built once for the maximum-stiffness
   formulation (eq. 10), one untimed warm-up per grid point, then ``--repeats`` timed
   solves per point of the 5 x 5 grid; median and min per solve, and the ratio of each
   backend's median to the fastest one (measured in this one run).
2. Runner overhead per case: the local executor runs ``--overhead-cases`` cases of
   the fastest backend on one worker; overhead = time from dispatch to the stored row,
   minus the worker's own time for the case (build, solve, verification).

With ``--verification``, instead: the time a worker spends after the solve of each
``smoke`` stiffness case with Ruckig (``verify`` plus ``score_motion`` of the smoothed
transition; each answer solved and smoothed once, beforehand), with the batched forward
kinetostatics and with the sample-by-sample reference (``CableRobot.forward_continued``),
``--repeats`` times per case and path in each of ``--rounds`` rounds; per path the median
and min per case, given as min-max over the rounds.

BLAS/OpenMP threads are pinned to 1 before numpy loads.
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import contextlib  # noqa: E402
import statistics  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from unittest import mock  # noqa: E402

from ocsuite import registry  # noqa: E402
from ocsuite.benchmarks.running.runner import c_output_to, run_local  # noqa: E402
from ocsuite.benchmarks.running.records import Case  # noqa: E402
from ocsuite.backend import SUCCESS_STATUSES  # noqa: E402
from ocsuite.benchmarks.running.store import Instances, RunStore  # noqa: E402
from ocsuite.benchmarks.running.suite import case_id  # noqa: E402
from ocsuite.problems.cable_robot import stiffness_shaping as ss  # noqa: E402
from ocsuite.problems.cable_robot.model import CableRobot  # noqa: E402
from ocsuite.problems.instances import bundled_file, load_instance_file  # noqa: E402

FORMULATION = "eq10"


def grid_instances():
    return [i for i in load_instance_file(bundled_file("stiffness_shaping.toml"))
            if i.name.startswith("grid-max-stiffness/")]


def time_backend(name: str, grid, repeats: int) -> dict:
    backend = registry.get_backend(name)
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


def smoothed_cases() -> list[tuple]:
    """(instance, formulation, answer, Ruckig trajectory) of the smoke suite's stiffness
    cases with a motion (``centre-*``, ``directional-*``), solved by Ipopt."""
    backend, ruckig = registry.get_backend("casadi-ipopt"), registry.smoother_registry()["ruckig"]
    cases = []
    for inst in load_instance_file(bundled_file("stiffness_shaping.toml")):
        if inst.name.startswith(("centre-", "directional-")):
            formulation = ss.formulations(inst)[0]
            x = backend.build(ss.build(inst, formulation), "default").solve(ss.data(inst, formulation)).x
            cases.append((inst, formulation, x, ruckig.smooth(ss.motion(inst, formulation, x))))
    return cases


def time_verification(cases: list[tuple], repeats: int, reference: bool) -> tuple[float, float]:
    """verify + score_motion, ``repeats`` times per case: the mean over the cases of each
    case's median and of its min."""
    patch = mock.patch.object(CableRobot, "forward_path", CableRobot.forward_continued) if reference else contextlib.nullcontext()
    out = []
    with patch:
        for inst, formulation, x, trajectory in cases:
            times = []
            for _ in range(repeats):
                t = time.perf_counter()
                ss.verify(inst, formulation, x)
                ss.score_motion(inst, formulation, x, trajectory)
                times.append(time.perf_counter() - t)
            out.append((statistics.median(times), min(times)))
    return statistics.fmean(m for m, _ in out), statistics.fmean(m for _, m in out)


def verification_benchmark(rounds: int, repeats: int) -> None:
    with c_output_to(os.devnull):
        cases = smoothed_cases()
    samples = sum(len(c[3].t) for c in cases)
    print(f"stiffness verification + Ruckig scoring: {len(cases)} smoke cases ({samples // len(cases)} samples on average), "
          f"{repeats} repeats per case, {rounds} rounds, threads pinned to 1")
    results = {"sample by sample": [], "batched": []}
    for k in range(rounds):  # the order alternates, so that neither path always runs first
        for reference in ((True, False) if k % 2 == 0 else (False, True)):
            results["sample by sample" if reference else "batched"].append(time_verification(cases, repeats, reference))
    print(f"{'forward kinetostatics':22s} {'median ms per case':>20s} {'min ms per case':>18s}   (min-max over the rounds)")
    for name, values in results.items():
        medians, mins = [v[0] * 1e3 for v in values], [v[1] * 1e3 for v in values]
        print(f"{name:22s} {min(medians):9.2f}-{max(medians):<9.2f} {min(mins):8.2f}-{max(mins):<8.2f}")
    (before, _), (after, _) = (min(v) for v in results.values())
    print(f"speed-up (best round's median): {before / after:.1f}x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--overhead-cases", type=int, default=200)
    parser.add_argument("--backend", action="append", help="backends to time (default: every available NLP backend)")
    parser.add_argument("--verification", action="store_true", help="time verification and Ruckig scoring instead")
    parser.add_argument("--rounds", type=int, default=3, help="rounds of --verification")
    args = parser.parse_args()
    if args.verification:
        verification_benchmark(args.rounds, args.repeats)
        return
    grid = grid_instances()
    names = args.backend or sorted(n for n, b in registry.backends().items() if "nlp" in b.kinds and b.available())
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
