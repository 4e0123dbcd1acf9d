"""Benchmark: slider planning on the 360-point circle, per backend and formulation.

    python -m ocsuite.problems.cable_robot.bench_planning [--repeats 3] [--instance circle-360]
    python -m ocsuite.problems.cable_robot.bench_planning --transcription-scaling [--repeats 5] [--rounds 3]

For every available backend that accepts a formulation: build once, one untimed warm-up
solve of the whole path, then ``--repeats`` timed solves; prints the median and min of
the total and per path point, with each median as a ratio to the fastest backend of the
same formulation. Then the smoothers on the rate-limited path of the fastest sequential
backend (median and min over the repeats). Threads are pinned to 1 before numpy loads.

``--transcription-scaling``: the transcription on circle-36 and circle-360 with the
stage-structured backends and Ipopt; each solver is built once and warmed up untimed,
then ``--rounds`` rounds (every backend in turn, ``--repeats`` solves each); prints the
min-max over the rounds of the median and the min, the iterations, the 360-to-36 ratio
of the medians and each median as a ratio to Ipopt's of the same round.
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

from ocsuite import registry  # noqa: E402
from ocsuite.benchmarks.running.runner import c_output_to  # noqa: E402
from ocsuite.problems.cable_robot import slider_planning as sp  # noqa: E402
from ocsuite.problems.instances import bundled_file, load_instance_file  # noqa: E402


def timed(fn, repeats: int) -> tuple[list[float], object]:
    fn()  # warm-up, untimed
    times, result = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t)
    return times, result


SCALING_BACKENDS = ("casadi-fatrop", "casadi-ipopt", "casadi-sqpmethod-hpipm")


def transcription_scaling(repeats: int, rounds: int, names: list[str] | None) -> None:
    plans = {i.name: i for i in load_instance_file(bundled_file("slider_planning.toml"))}
    names = [b for b in names or SCALING_BACKENDS if registry.get_backend(b).available()]
    built, medians = {}, {}
    for inst in (plans["circle-36"], plans["circle-360"]):
        for name in names:
            with c_output_to(os.devnull):
                t = time.perf_counter()
                solver = registry.get_backend(name).build(sp.build(inst, "transcription"), "default")
                build = time.perf_counter() - t
                solver.solve(sp.data(inst, "transcription"))  # warm-up, untimed
            built[inst.name, name] = (inst, solver, build)
    print(f"transcription, {rounds} rounds of {repeats} solves after one warm-up, threads pinned to 1")
    for r in range(rounds):
        for (iname, name), (inst, solver, _) in built.items():
            wall, cpu = [], []
            with c_output_to(os.devnull):
                for _ in range(repeats):
                    t, c = time.perf_counter(), time.process_time()
                    result = solver.solve(sp.data(inst, "transcription"))
                    wall.append(time.perf_counter() - t)
                    cpu.append(time.process_time() - c)
            medians.setdefault((iname, name), []).append(
                (statistics.median(wall), min(wall), statistics.median(cpu), result))
    # CPU time too: on a shared machine the wall time also counts the waits for a core
    print(f"{'instance':11s} {'backend':24s} {'median s':>15s} {'min s':>15s} {'CPU median s':>15s} {'iter':>5s} "
          f"{'x ipopt':>11s} {'CPU x ipopt':>11s} {'build s':>7s} {'status':>8s} verified objective")

    def span(values, digits=3):
        return f"{min(values):.{digits}f}-{max(values):.{digits}f}"

    for (iname, name), rows in medians.items():
        inst, _, build = built[iname, name]
        ipopt = medians.get((iname, "casadi-ipopt"), rows)
        result = rows[-1][3]
        check = sp.verify(inst, "transcription", result.x)
        print(f"{iname:11s} {name:24s} {span([r[0] for r in rows]):>15s} {span([r[1] for r in rows]):>15s} "
              f"{span([r[2] for r in rows]):>15s} {result.iterations:5d} "
              f"{span([r[0] / i[0] for r, i in zip(rows, ipopt)], 2):>11s} "
              f"{span([r[2] / i[2] for r, i in zip(rows, ipopt)], 2):>11s} {build:7.2f} {result.status:>8s} "
              f"{check.verified!s:8s} {check.objective:.9f}")
    for name in names:
        pairs = list(zip(medians["circle-36", name], medians["circle-360", name]))
        print(f"360/36 {name:24s} median {span([b[0] / a[0] for a, b in pairs], 1)}, "
              f"CPU median {span([b[2] / a[2] for a, b in pairs], 1)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--instance", default="circle-360")
    parser.add_argument("--backend", action="append", help="only these backends")
    parser.add_argument("--transcription-scaling", action="store_true",
                        help="the transcription at 36 and 360 points, fatrop, Ipopt and SQP-hpipm in rounds")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    if args.transcription_scaling:
        transcription_scaling(args.repeats, args.rounds, args.backend)
        return
    inst = next(i for i in load_instance_file(bundled_file("slider_planning.toml")) if i.name == args.instance)
    count = inst.data["point_count"]
    print(f"{inst.name}: {count} points, {args.repeats} timed solves after one warm-up, threads pinned to 1")
    print(f"{'formulation':14s} {'backend':24s} {'median s':>9s} {'min s':>8s} {'ms/point':>9s} {'x best':>7s} {'build s':>8s} {'status':>10s} verified")
    best_sequence = None
    for formulation in sp.FORMULATIONS:
        kinds = sp.formulation_kinds(formulation)
        rows = []
        for name, backend in sorted(registry.backends().items()):
            if not kinds & set(backend.kinds) or not backend.available() or (args.backend and name not in args.backend):
                continue
            with c_output_to(os.devnull):
                t = time.perf_counter()
                built = backend.build(sp.build(inst, formulation), "default")
                build = time.perf_counter() - t
                times, result = timed(lambda: built.solve(sp.data(inst, formulation)), args.repeats)
            check = sp.verify(inst, formulation, result.x)
            rows.append((name, statistics.median(times), min(times), build, result, check))
        if not rows:
            continue
        fastest = min(r[1] for r in rows)
        for name, median, low, build, result, check in sorted(rows, key=lambda r: r[1]):
            print(f"{formulation:14s} {name:24s} {median:9.3f} {low:8.3f} {median / count * 1e3:9.3f} "
                  f"{median / fastest:7.1f} {build:8.2f} {result.status:>10s} {check.verified}")
        if formulation == "rate-limited":
            verified = [r for r in rows if r[5].verified]
            best_sequence = min(verified or rows, key=lambda r: r[1])
    if best_sequence is None:
        return
    name, _, _, _, result, _ = best_sequence
    motion = sp.motion(inst, "rate-limited", result.x)
    for smoother in ("toppra", "ruckig"):
        times, trajectory = timed(lambda: registry.get_smoother(smoother).smooth(motion), args.repeats)
        scores = sp.score_motion(inst, "rate-limited", result.x, trajectory)
        print(f"smoother {smoother:7s} on the rate-limited path of {name}: median {statistics.median(times):.3f} s, "
              f"min {min(times):.3f} s; |v|/V {scores['velocity_limit_ratio']:.4f}, |a|/A "
              f"{scores['acceleration_limit_ratio']:.4f}, path deviation max {scores['path_deviation_max_mm']:.4f} mm")


if __name__ == "__main__":
    main()
