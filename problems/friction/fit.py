"""The paper-implied configuration of van Duin et al.: the unprinted choices that best
reproduce the simulation outcomes the paper prints.

    python -m ocsuite.problems.friction.fit [--jobs 2] [--out paper_implied.csv]

Sec. 3 prints outcomes of its simulation, not the inputs behind them. With every printed
value held (the Fig. 7 friction table, unit mass, 2 kHz, 100 Hz impulses, 1 ms width
increments; Sec. 2.3) and within the paper's stated constraint (|f_p| above the highest
static friction, F_s = 2), the script tries every combination of the unprinted choices
on the grid below (the pulse height, k_pwm, the PID gains, when the displacement table
is read, the d1 rule and the simulated step; the dead zone read as the band of Sec.
3.4's "+/-1e-6") and scores each against the printed outcomes (:func:`outcomes`), each
with a residual and a tolerance. The best configuration reproduces the most outcomes,
ties broken by the sum of squared residuals in units of their tolerances. It writes
every configuration as CSV (the committed table ``paper_implied.csv`` beside this file,
from which the ``paper-implied-step`` instance takes its values; a test checks they
agree) and prints the best with its residuals, the outcomes it does not reproduce, and
the pairs of outcomes that no configuration of the grid reproduces together.
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import itertools  # noqa: E402
import math  # noqa: E402
from pathlib import Path  # noqa: E402

import pandas as pd  # noqa: E402

TABLE = Path(__file__).resolve().parent / "paper_implied.csv"
GRID = {
    "pulse_height": (2.2, 2.5, 3.0, 4.0),
    "k_pwm": ("eq8", 32000.0),
    "gains": ((300.0, 300.0, 30.0), (1000.0, 1000.0, 100.0), (3000.0, 3000.0, 300.0)),
    "displacement_read": ("rest", "period", "peak"),
    "plastic_fraction": (0.5, 0.9),
    "step": (0.0003, 0.001),
}
PERIOD_S = 0.01
LOG_TOLERANCE = math.log(1.33)


def _log(value: float) -> float:
    return math.log(value) if value > 0 and math.isfinite(value) else math.inf


def outcomes(frame: pd.DataFrame) -> dict[str, tuple[float, float]]:
    """Each printed outcome: (residual, tolerance); reproduced when |residual| <= tolerance.
    Log residuals for ratios, impulse periods for the times of Fig. 9, a count for shifts."""
    rows = frame.set_index("backend")
    pid, lco = rows.loc["pid-impulse"], rows.loc["limit-cycle-offset"]
    d1, d2, dead_zone = pid["metric_d1"], pid["metric_d2"], pid["metric_dead_zone"]

    def at(value: float, printed: float) -> float:
        return (value - printed) / PERIOD_S if math.isfinite(value) else math.inf

    return {
        "Fig. 7: limit cycle peak to peak = d1": (_log(pid["metric_limit_cycle_pp"] / d1), LOG_TOLERANCE),
        "Sec. 3.2: d2 - d1 < d1": (max(0.0, (d2 - d1) / d1 - 1.0), 0.0),
        "Sec. 3.4: dead zone / 2 = 1e-6 rad": (_log(0.5 * dead_zone / 1e-6), math.log(1.5)),
        "eq. 12: final |e| <= dead zone / 2": (max(0.0, _log(lco["metric_final_error"] / (0.5 * dead_zone))), 0.0),
        "Sec. 3.4: factor of 4": (_log(lco["metric_improvement_vs_pid_impulse"] / 4.0), math.log(2.0)),
        "Fig. 9: off at 0.1 s": (at(lco["metric_first_disable_s"], 0.1), 1.0),
        "Fig. 9: re-activated at 0.12 s": (at(lco["metric_first_reactivation_s"], 0.12), 1.0),
        "Fig. 9: steady at 0.2 s": (at(lco["metric_steady_from_s"], 0.2), 1.0),
        "Fig. 9: 2 shifts, then a third": (max(0, 2 - lco["metric_shifts_before_disable"])
                                           + max(0, 1 - lco["metric_shifts_after_reactivation"]), 0.0),
    }




def configurations() -> list[dict]:
    out = []
    for height, k_pwm, (kp, ki, kd), read, fraction, step in itertools.product(*GRID.values()):
        out.append({"pulse_height": height, "k_pwm": k_pwm, "kp": kp, "ki": ki, "kd": kd, "displacement_read": read,
                    "plastic_fraction": fraction, "step": step})
    return out


def score(config: dict) -> dict:
    from ocsuite.problems.friction.experiments import paper_step

    controller = {k: v for k, v in config.items() if k != "step"}
    frame = paper_step(tuple(sorted(controller.items())), (), config["step"], None, "paper-step")
    row = dict(config)
    if frame.empty:
        return {**row, "reproduced": 0, "error": "fewer than two plastic widths"}
    found = outcomes(frame)
    scaled = 0.0
    reproduced = 0
    for name, (residual, tolerance) in found.items():
        ok = bool(abs(residual) <= tolerance)
        reproduced += ok
        unit = tolerance if tolerance > 0 else 1.0
        scaled += 0.0 if ok else min((abs(residual) - tolerance) / unit, 1e3) ** 2
        row[f"residual: {name}"] = residual
        row[f"ok: {name}"] = ok
    return {**row, "reproduced": int(reproduced), "score": float(scaled), "k_pwm_used": float(frame["metric_k_pwm"].iloc[0]),
            "error": ""}


def fit(jobs: int = 1) -> pd.DataFrame:
    grid = configurations()
    if jobs > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(jobs) as pool:
            rows = list(pool.map(score, grid, chunksize=8))
    else:
        rows = [score(c) for c in grid]
    table = pd.DataFrame(rows)
    return table.sort_values(["reproduced", "score"], ascending=[False, True], kind="stable").reset_index(drop=True)


def names(table: pd.DataFrame) -> list[str]:
    return [c[len("ok: "):] for c in table.columns if c.startswith("ok: ")]


def conflicts(table: pd.DataFrame) -> list[tuple[str, str]]:
    """Pairs of outcomes that some configuration reproduces each, but none together."""
    ok = table[[f"ok: {n}" for n in names(table)]].fillna(False).astype(bool)
    ok.columns = names(table)
    alone = [n for n in ok if ok[n].any()]
    return [(a, b) for a, b in itertools.combinations(alone, 2) if not (ok[a] & ok[b]).any()]


def best(table: pd.DataFrame | None = None) -> pd.Series:
    """The best configuration of the committed table (or of ``table``)."""
    table = pd.read_csv(TABLE, keep_default_na=False) if table is None else table
    return table.iloc[0]


def summary(table: pd.DataFrame) -> str:
    top = best(table)
    lines = [f"best of {len(table)} configurations: reproduces {int(top['reproduced'])} of {len(names(table))} printed outcomes",
             "  " + ", ".join(f"{k} = {top[k]}" for k in ("pulse_height", "k_pwm", "kp", "ki", "kd", "displacement_read",
                                                              "plastic_fraction", "step"))
             + f" (k_pwm used {float(top['k_pwm_used']):.0f})"]
    for name in names(table):
        lines.append(f"  {'yes' if top[f'ok: {name}'] in (True, 'True') else 'no ':3s} {name}: residual {float(top[f'residual: {name}']):.3g}")
    never = [n for n in names(table) if not table[f"ok: {n}"].astype(str).eq("True").any()]
    lines.append("never reproduced on the grid: " + (", ".join(never) or "none"))
    pairs = conflicts(table.assign(**{f"ok: {n}": table[f"ok: {n}"].astype(str).eq("True") for n in names(table)}))
    lines.append("never reproduced together: " + ("; ".join(f"{a} / {b}" for a, b in pairs) or "none"))
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=1, help="processes (default 1)")
    parser.add_argument("--out", type=Path, help=f"write the table here (the committed one is {TABLE.name})")
    args = parser.parse_args()
    table = fit(args.jobs)
    if args.out:
        table.to_csv(args.out, index=False)
    print(summary(table))


if __name__ == "__main__":
    main()
