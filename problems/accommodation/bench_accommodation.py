"""Benchmark: nearest-implementable QPs (n = 3 and n = 6), the region map, the n = 6 cone fraction.

    python -m ocsuite.problems.accommodation.bench_accommodation [--repeats 200]

1. Per QP backend: median and min solve time over ``--repeats`` solves of one instance
   with n = 3 (9 coefficients) and one with n = 6 (36), built once and warmed up
   untimed; each median also as a ratio to the fastest backend; whether the suite's
   KKT check accepts the answer.
2. The centre-of-accommodation region on a 201 x 201 grid with the closed form of the
   eq. 19 family (median of 5), and, for scale, the time of one HiGHS LP per point.
3. The n = 6 dominant fraction of the PSD slice by importance sampling, sized by a pilot
   run so that the 95% interval is within +/-1% of the estimate (seeded), against the
   exact value.

BLAS/OpenMP threads are pinned to 1 before numpy loads.
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402

from ocsuite import registry  # noqa: E402
from ocsuite.benchmarks.running.runner import c_output_to  # noqa: E402
from ocsuite.problems.accommodation import model  # noqa: E402
from ocsuite.problems.accommodation import region as region  # noqa: E402
from ocsuite.problems.accommodation import inverse_problem as ia  # noqa: E402
from ocsuite.problems.instances import bundled_file, load_instance_file  # noqa: E402

INSTANCES = {3: "random-n3/seed=200", 6: "random-n6/seed=300"}


def time_qp(instance, repeats: int) -> list[tuple]:
    qp = ia.build(instance, "nearest")
    rows = []
    for name, backend in sorted(registry.backends().items()):
        if not set(backend.kinds) & {"qp", "least-squares"} or not backend.available():
            continue
        try:
            with c_output_to(os.devnull), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                built = backend.build(qp, "default")
                built.solve(None)
                times = []
                for _ in range(repeats):
                    t = time.perf_counter()
                    result = built.solve(None)
                    times.append(time.perf_counter() - t)
        except Exception as err:  # noqa: BLE001 - a refusing backend is reported, not fatal
            rows.append((name, None, None, f"error: {str(err).splitlines()[0][:50]}"))
            continue
        check = ia.verify(instance, "nearest", result.x)
        verdict = "accepted" if result.status == "optimal" and check.verified else f"{result.status}, KKT check {'ok' if check.verified else 'failed'}"
        rows.append((name, statistics.median(times), min(times), verdict))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--seed", type=int, default=6)
    args = parser.parse_args()
    targets = {i.name: i for i in load_instance_file(bundled_file("inverse_accommodation.toml"))}
    for n, name in INSTANCES.items():
        rows = time_qp(targets[name], args.repeats)
        timed = [r for r in rows if r[1] is not None]
        best = min(r[1] for r in timed)
        print(f"n = {n} ({name}, {n * n} coefficients), {args.repeats} timed solves after one warm-up, threads pinned to 1")
        print(f"  {'backend':22s} {'median ms':>10s} {'min ms':>9s} {'x best':>7s}  verdict")
        for r in sorted(rows, key=lambda r: (r[1] is None, r[1] or 0)):
            if r[1] is None:
                print(f"  {r[0]:22s} {'-':>10s} {'-':>9s} {'-':>7s}  {r[3]}")
            else:
                print(f"  {r[0]:22s} {r[1] * 1e3:10.4f} {r[2] * 1e3:9.4f} {r[1] / best:7.1f}  {r[3]}")

    xs, ys = np.meshgrid(np.linspace(-2.0, 2.0, 201), np.linspace(-2.5, 1.5, 201))
    times = []
    for _ in range(6):
        t = time.perf_counter()
        mask = region.family_region(xs, ys)
        times.append(time.perf_counter() - t)
    times = times[1:]
    lp = region.point_lp(0.1, 0.6)
    from scipy.optimize import linprog

    lp_times = []
    for _ in range(20):
        t = time.perf_counter()
        linprog(method="highs", **lp)
        lp_times.append(time.perf_counter() - t)
    print(f"region map 201 x 201, closed form (eq. 19 family): median {statistics.median(times):.4f} s, "
          f"min {min(times):.4f} s, {mask.mean() * 100:.1f}% of the grid in the region; "
          f"one HiGHS LP per point: median {statistics.median(lp_times) * 1e3:.2f} ms "
          f"(x 40401 = {statistics.median(lp_times) * 40401:.0f} s)")

    t = time.perf_counter()
    # a pilot run sizes the final one: the half-width shrinks as 1/sqrt(samples)
    pilot = 1_000_000
    estimate, low, high = model.dominant_fraction_sample(6, pilot, seed=args.seed, tilt=3.5)
    samples = int(pilot * ((high - low) / 2.0 / (0.01 * estimate)) ** 2 * 1.5) + 1
    estimate, low, high = model.dominant_fraction_sample(6, samples, seed=args.seed + 1, tilt=3.5)
    elapsed = time.perf_counter() - t
    exact = model.dominant_fraction_exact(6)
    print(f"n = 6 cone fraction: {estimate:.5g} [{low:.5g}, {high:.5g}] (+/-{(high - low) / 2 / estimate * 100:.2f}%) "
          f"from {samples:,} samples after a {pilot:,}-sample pilot, {elapsed:.1f} s in all; "
          f"exact 1/Gamma_6(3.5) = {exact:.5g}, inside: {low <= exact <= high}")


if __name__ == "__main__":
    main()
