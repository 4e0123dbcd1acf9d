"""Benchmark: the LuGre simulator against scipy's Radau, and the Monte Carlo on 2 workers.

    python -m ocsuite.problems.friction.bench_impulse [--repeats 20] [--draws 1000] [--jobs 2]

1. A 0.3 s closed-loop run (the PID + impulse controller on the paper's 0.001 rad step):
   its input sequence is re-simulated by the numba RK4 plant (median and min of
   ``--repeats``, after an untimed warm-up that also compiles) and by Radau at
   rtol 1e-10 (restarted at every 0.5 ms sample, one run); prints the speed ratio and the
   largest position difference (matched accuracy).
2. The ``monte-carlo`` instance (``--draws`` seeded friction draws, 0.3 s runs) with the
   fast controllers (pid-impulse, limit-cycle-offset, optimal-schedule-dp) through the
   local executor with ``--jobs`` workers: wall time of the whole matrix and per case.

BLAS/OpenMP threads are pinned to 1 before numpy loads.
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import statistics  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from ocsuite import registry  # noqa: E402
from ocsuite.benchmarks.running.runner import run_local  # noqa: E402
from ocsuite.benchmarks.running.records import Case  # noqa: E402
from ocsuite.benchmarks.running.store import Instances, RunStore  # noqa: E402
from ocsuite.benchmarks.running.suite import case_id  # noqa: E402
from ocsuite.problems.friction import lugre as friction  # noqa: E402
from ocsuite.problems.friction import impulse_scheduling as im  # noqa: E402
from ocsuite.problems.instances import bundled_file, load_instance_file  # noqa: E402

CONTROLLERS = ("pid-impulse", "limit-cycle-offset", "optimal-schedule-dp")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--draws", type=int, default=1000)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    instances = load_instance_file(bundled_file("impulse_scheduling.toml"))
    paper = next(i for i in instances if i.name == "paper-step")
    short = dataclasses.replace(paper, data={**paper.data, "horizon_s": 0.3})
    built = registry.get_backend("pid-impulse").build(im.build(short, "closed-loop"), "default")
    data = im.data(short, "closed-loop")
    _, inputs = im.replay(short, built.solve(data).x.reshape(-1, 3), data.reference)

    friction.simulate_inputs(inputs)  # warm-up (and numba compilation)
    times = []
    for _ in range(args.repeats):
        t = time.perf_counter()
        fast = friction.simulate_inputs(inputs)
        times.append(time.perf_counter() - t)
    t = time.perf_counter()
    radau = friction.simulate_inputs_radau(inputs)
    radau_time = time.perf_counter() - t
    diff = float(np.max(np.abs(fast[:, 0] - radau[:, 0])))
    print(f"0.3 s closed-loop input sequence ({len(inputs)} samples): RK4 20 us (numba) median "
          f"{statistics.median(times) * 1e3:.2f} ms, min {min(times) * 1e3:.2f} ms; Radau rtol 1e-10 {radau_time:.2f} s; "
          f"speed-up x{radau_time / statistics.median(times):.0f}; largest position difference {diff:.2e} "
          f"({diff / abs(paper.data['step']):.1e} of the step)")

    mc = [i for i in instances if i.name.startswith("monte-carlo/")][: args.draws]
    mc = [dataclasses.replace(i, data={**i.data, "horizon_s": 0.3}) for i in mc]
    plan = []
    for inst in mc:
        for backend in CONTROLLERS:
            cid = case_id(inst.problem, inst.name, "closed-loop", backend, "default", "none", 0)
            plan.append(Case(case_id=cid, suite="bench", problem=inst.problem, instance=inst.name, source=inst.source,
                             formulation="closed-loop", backend=backend, settings="default", smoother="none",
                             repeat=0, seed=0, timeout_s=60.0, formulation_version="bench", run_id="bench",
                             executor="local", workers=args.jobs))
    with tempfile.TemporaryDirectory() as tmp:
        store = RunStore.create(Path(tmp) / "run", plan, {}, {"run_id": "bench"})
        t = time.perf_counter()
        stats = run_local(plan, store, Instances.given(mc), jobs=args.jobs)
        wall = time.perf_counter() - t
        store.close()
        rows = store._rows
    success = {b: np.mean([r.get("metric_in_dead_zone", False) for r in rows if r["backend"] == b]) for b in CONTROLLERS}
    print(f"Monte Carlo: {len(mc)} draws x {len(CONTROLLERS)} controllers of 0.3 s runs on {args.jobs} worker{'' if args.jobs == 1 else 's'}: "
          f"{wall:.1f} s wall ({wall / len(plan) * 1e3:.1f} ms per case); statuses {stats.statuses}; "
          + ", ".join(f"{b} in the dead zone {100 * s:.0f}%" for b, s in success.items()))


if __name__ == "__main__":
    main()
