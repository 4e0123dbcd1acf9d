"""Construction time of CasADi's fatrop nlpsol grows quadratically with the horizon N.

A generic stage-structured OCP: six double integrators on a line (12 states, 6 controls),
five nonlinear path constraints per stage (squared distance of neighbours), variables
ordered (x_0, u_0, x_1, u_1, ..., x_N) and constraints stage by stage (the gap
x_{k+1} - F(x_k, u_k) first, then the stage's path constraints), SX throughout.

For each N it times casadi.nlpsol with

- ``ipopt`` (the same NLP: the oracle's Jacobian and Hessian; the linear reference),
- ``fatrop`` with ``structure_detection`` "auto" (``equality`` flags given),
- ``fatrop`` with ``structure_detection`` "manual" (N, nx, nu, ng given),

and, on their own, two ways of building the block sparsity patterns that
FatropInterface::init builds (AB, CD, I over the constraint Jacobian and RSQ over the
Hessian, casadi/interfaces/fatrop/fatrop_interface.cpp):

- ``blocksparsity``: as FatropInterface::blocksparsity does it, one sub-assignment
  ``r(range(...), range(...)) = DM::zeros(...)`` (or ``DM::eye``) into a DM per block.
  Each assignment rebuilds the whole pattern (Sparsity::triplet over every nonzero so
  far), so the N blocks cost O(N nnz) = O(N^2).
- ``triplet``: one Sparsity.triplet over the same entries, O(nnz).

Usage: python fatrop_build_scaling.py [--sizes 200 400 800 1600] [--repeats 1] [--solve]

Only casadi and numpy are needed. Pin the BLAS threads for stable timings
(OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import time

import casadi as ca
import numpy as np

M = 6  # double integrators
NX, NU, NG = 2 * M, M, M - 1
DT = 0.05
START = np.concatenate([np.linspace(-1.5, 0.0, M), np.zeros(M)])


def ocp(N: int) -> tuple[dict, np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[bool]]:
    """The NLP dict, bounds and equality flags of the chain over N intervals."""
    xs = [ca.SX.sym(f"x{k}", NX) for k in range(N + 1)]
    us = [ca.SX.sym(f"u{k}", NU) for k in range(N)]
    target = np.linspace(0.0, 1.0, M)
    w, lbx, ubx, g, lbg, ubg = [], [], [], [], [], []
    f = 0
    for k in range(N + 1):
        x = xs[k]
        p, v = x[:M], x[M:]
        w.append(x)
        if k == 0:  # the start is fixed: neighbours 0.3 apart at rest
            lbx += list(START)
            ubx += list(START)
        else:
            lbx += [-2.0] * M + [-1.0] * M
            ubx += [2.0] * M + [1.0] * M
        f += ca.sumsqr(p - target) + 0.1 * ca.sumsqr(v)
        if k < N:
            u = us[k]
            w.append(u)
            lbx += [-5.0] * NU
            ubx += [5.0] * NU
            f += 0.01 * ca.sumsqr(u)
            # gap-closing: x_{k+1} - F(x_k, u_k)
            g.append(xs[k + 1] - ca.vertcat(p + DT * v, v + DT * u))
            lbg += [0.0] * NX
            ubg += [0.0] * NX
        # path constraints: neighbours between 0.1 and 1 apart (squared)
        g.append((p[1:] - p[:-1]) ** 2)
        lbg += [0.01] * NG
        ubg += [1.0] * NG
    nlp = {"x": ca.vertcat(*w), "f": f, "g": ca.vertcat(*g)}
    lbg, ubg = np.array(lbg), np.array(ubg)
    return nlp, np.array(lbx), np.array(ubx), lbg, ubg, [bool(e) for e in lbg == ubg]


def x0(N: int) -> np.ndarray:
    stage_x = START
    return np.concatenate([np.concatenate([stage_x, np.zeros(NU)])] * N + [stage_x])


def blocks(N: int) -> dict[str, tuple[int, int, list[tuple[int, int, int, int]], bool]]:
    """The (rows, cols, blocks (offset_r, offset_c, rows, cols), eye) that
    FatropInterface::init passes to blocksparsity for this structure."""
    ab, cd, eye, rsq = [], [], [], []
    r = c = 0
    for _ in range(N):
        ab.append((r, c, NX, NX + NU))
        cd.append((r + NX, c, NG, NX + NU))
        rsq.append((c, c, NX + NU, NX + NU))
        c += NX + NU
        eye.append((r, c, NX, NX))
        r += NX + NG
    cd.append((r, c, NG, NX))
    rsq.append((c, c, NX, NX))
    na, nv = r + NG, c + NX
    return {"AB": (na, nv, ab, False), "CD": (na, nv, cd, False), "I": (na, nv, eye, True),
            "RSQ": (nv, nv, rsq, False)}


def blocksparsity(rows: int, cols: int, bl, eye: bool) -> ca.Sparsity:
    """FatropInterface::blocksparsity, line by line."""
    r = ca.DM(rows, cols)
    for (o_r, o_c, nr, nc) in bl:
        r[list(range(o_r, o_r + nr)), list(range(o_c, o_c + nc))] = ca.DM.eye(nr) if eye else ca.DM.zeros(nr, nc)
    return r.sparsity()


def triplet(rows: int, cols: int, bl, eye: bool) -> ca.Sparsity:
    """The same pattern from one triplet list."""
    ri, ci = [], []
    for (o_r, o_c, nr, nc) in bl:
        if eye:
            ri += range(o_r, o_r + nr)
            ci += range(o_c, o_c + nr)
        else:
            ri += [o_r + i for _ in range(nc) for i in range(nr)]
            ci += [o_c + j for j in range(nc) for _ in range(nr)]
    return ca.Sparsity.triplet(rows, cols, ri, ci)


def timed(fn, repeats: int) -> tuple[float, float, object]:
    """(median, min) process time over the repeats, and the last result."""
    times, out = [], None
    for _ in range(repeats):
        t = time.process_time()
        out = fn()
        times.append(time.process_time() - t)
    return statistics.median(times), min(times), out


def options(kind: str, N: int, equality: list[bool]) -> dict:
    base = {"print_time": False, "error_on_fail": False}
    if kind == "ipopt":
        return {**base, "ipopt.print_level": 0, "ipopt.sb": "yes"}
    fatrop = {**base, "fatrop.print_level": 0}
    if kind == "fatrop-auto":
        return {**fatrop, "structure_detection": "auto", "equality": equality}
    return {**fatrop, "structure_detection": "manual", "N": N, "nx": [NX] * (N + 1),
            "nu": [NU] * N + [0], "ng": [NG] * (N + 1)}


def slope(sizes, values) -> list[str]:
    out = ["-"]
    for (a, ta), (b, tb) in zip(list(zip(sizes, values))[:-1], list(zip(sizes, values))[1:]):
        out.append(f"{math.log(tb / ta) / math.log(b / a):.2f}" if ta > 0 and tb > 0 else "-")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[200, 400, 800, 1600])
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--solve", action="store_true", help="also solve at the smallest N with each solver")
    args = parser.parse_args()
    print(f"casadi {ca.__version__}, numpy {np.__version__}, python {platform.python_version()}, "
          f"{platform.machine()}, load {os.getloadavg()[0]:.2f}; process time in s (median, min of {args.repeats})")
    kinds = ("ipopt", "fatrop-auto", "fatrop-manual")
    rows = []
    for N in args.sizes:
        nlp, lbx, ubx, lbg, ubg, equality = ocp(N)
        row = {"N": N, "nx": nlp["x"].numel(), "ng": nlp["g"].numel()}
        for kind in kinds:
            plugin = "ipopt" if kind == "ipopt" else "fatrop"
            row[kind] = timed(lambda: ca.nlpsol("solver", plugin, nlp, options(kind, N, equality)), args.repeats)
            if args.solve and N == min(args.sizes):
                solver = row[kind][2]
                sol = solver(x0=x0(N), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
                st = solver.stats()
                extra = f", structure N={st['N']} nx={sorted(set(st['nx']))} nu={sorted(set(st['nu']))} ng={sorted(set(st['ng']))}" if plugin == "fatrop" else ""
                print(f"  N={N} {kind}: {st['return_status']} after {st['iter_count']} iterations, f={float(sol['f']):.10g}{extra}")
        spec = blocks(N)
        for name, fn in (("blocksparsity", blocksparsity), ("triplet", triplet)):
            total = [0.0, 0.0]
            patterns = {}
            for key, (r, c, bl, eye) in spec.items():
                med, low, sp = timed(lambda: fn(r, c, bl, eye), args.repeats)
                total[0] += med
                total[1] += low
                patterns[key] = sp
            row[name] = (total[0], total[1], patterns)
        assert all(row["blocksparsity"][2][k] == row["triplet"][2][k] for k in spec), "patterns differ"
        rows.append(row)
        cells = "  ".join(f"{k} {row[k][0]:.3f} ({row[k][1]:.3f})" for k in (*kinds, "blocksparsity", "triplet"))
        print(f"N={N} (x: {row['nx']}, g: {row['ng']}): {cells}", flush=True)
    sizes = [r["N"] for r in rows]
    columns = (*kinds, "blocksparsity", "triplet")
    print("\n| N | " + " | ".join(f"{k} (s)" for k in columns) + " |")
    print("|---|" + "---|" * len(columns))
    for r in rows:
        print(f"| {r['N']} | " + " | ".join(f"{r[k][0]:.3f}" for k in columns) + " |")
    print("\nlog-log slope between consecutive sizes (median times):")
    for k in columns:
        print(f"  {k}: " + " ".join(slope(sizes, [r[k][0] for r in rows])))


if __name__ == "__main__":
    main()
