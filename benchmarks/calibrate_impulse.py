"""Calibration of the impulse controller's undocumented choices (van Duin et al., Sec. 3.4).

    python -m ocsuite.benchmarks.calibrate_impulse [--draws 20] [--out calibration.csv]

The paper prints the friction table (Fig. 7) but not the pulse height |f_p|, the pulse
width gain k_pwm (eq. 6), the PID gains or the width increment of its simulation. This
script sweeps them over the grid below and judges every setting with the suite's own
claim rules (``problems/friction/claims.py``) on rows made the way a run makes them (the
controller backends, then the problem's verification):

- Fig. 7: pid-impulse's mean peak to peak on ``paper-step`` within [0.75, 1.33] d1;
- Sec. 3.2: d2 - d1 < d1 and the eq. 9 band [dead zone, switching bound) not empty;
- eq. 12: limit-cycle-offset's final |e| on ``paper-step`` at most dead zone / 2;
- Sec. 3.4: over ``--draws`` Monte-Carlo draws (the ``monte-carlo-small`` family, its
  seed and spread), the median tail-error ratio pid-impulse / limit-cycle-offset within
  [2, 8], eq. 9 acting in at least half of the draws and the offset at least as accurate
  as the dead zone alone (``dead-zone-only``).

It prints one Markdown row per setting (and writes them as CSV with ``--out``): which
claims hold, and the numbers behind them. The README's calibration table is its output.
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import itertools  # noqa: E402

import pandas as pd  # noqa: E402

from ocsuite.benchmarks.document import fmt, markdown_table  # noqa: E402
from ocsuite.problems.friction import claims  # noqa: E402
from ocsuite.problems.friction import impulse_scheduling as im  # noqa: E402
from ocsuite.problems.friction.controllers import BACKENDS  # noqa: E402
from ocsuite.problems.instances import bundled_file, load_instance_file  # noqa: E402

# the grid: pulse height |f_p| (F_s = 2), width increment (the control sample: 2 or 4 kHz),
# k_pwm, and the PID gains (kp, kd; ki = 0 as in the bundled file)
HEIGHTS = (2.5, 3.0, 4.0, 6.0)
INCREMENTS_S = (0.0005, 0.00025, 0.0001)
K_PWM = (4000.0, 16000.0, 32000.0)
GAINS = ((300.0, 50.0), (1000.0, 100.0))
CONTROLLERS = ("pid-impulse", "dead-zone-only", "limit-cycle-offset")
JUDGED = ("vd-fig7-limit-cycle", "vd-sec32-increment", "vd-eq12-steady-state", "vd-sec34-factor-4")


def settings_grid() -> list[dict]:
    return [{"pulse_height": h, "width_increment_s": inc, "sample_rate_hz": 1.0 / inc, "k_pwm": k, "kp": kp, "kd": kd}
            for h, inc, k, (kp, kd) in itertools.product(HEIGHTS, INCREMENTS_S, K_PWM, GAINS)]


def rows_for(instances: list[im.Instance], overrides: dict) -> pd.DataFrame:
    """The rows a run would make for ``instances`` with the controller ``overrides``."""
    backends = {b.name: b for b in BACKENDS if b.name in CONTROLLERS}
    rows = []
    for instance in instances:
        instance = dataclasses.replace(instance, data={**instance.data,
                                                       "controller": {**instance.data["controller"], **overrides}})
        data = im.data(instance, "closed-loop")
        for name in CONTROLLERS:
            result = backends[name].build(im.build(instance, "closed-loop"), "default").solve(data)
            check = im.verify(instance, "closed-loop", result.x, data)
            rows.append({"problem": im.NAME, "instance": instance.name, "backend": name, "formulation": "closed-loop",
                         "smoother": "none", "settings": "default", "repeat": 0, "verified": check.verified,
                         "success": check.verified, **{f"metric_{k}": v for k, v in check.metrics.items()}})
    return im.derive(pd.DataFrame(rows))


def judge(frame: pd.DataFrame) -> dict:
    verdicts = {}
    for claim in claims.CLAIMS:
        if claim.key in JUDGED:
            result = claim.check(frame)
            verdicts[claim.key] = "not run" if result is None else ("yes" if result[1] else "no")
    return verdicts


def calibrate(draws: int) -> pd.DataFrame:
    instances = load_instance_file(bundled_file("impulse_scheduling.toml"))
    chosen = [i for i in instances if i.name == "paper-step"]
    chosen += [i for i in instances if i.name.startswith("monte-carlo-small" + im.DRAW)][:draws]
    out = []
    for overrides in settings_grid():
        try:
            frame = rows_for(chosen, overrides)
        except ValueError as err:  # fewer than two plastic widths
            out.append({**overrides, "error": str(err)})
            continue
        step = frame[frame["instance"] == "paper-step"]
        pid = step[step["backend"] == "pid-impulse"].iloc[0]
        offset = step[step["backend"] == "limit-cycle-offset"].iloc[0]
        mc = frame[frame["instance"].map(im.is_draw) & (frame["backend"] == "limit-cycle-offset")]
        verdicts = judge(frame)
        out.append({**overrides, "d1": pid["metric_d1"], "d2_minus_d1_over_d1": (pid["metric_d2"] - pid["metric_d1"]) / pid["metric_d1"],
                    "limit_cycle_over_d1": pid["metric_limit_cycle_pp"] / pid["metric_d1"],
                    "final_over_half_dead_zone": offset["metric_final_error"] / (0.5 * offset["metric_dead_zone"]),
                    "median_ratio_vs_pid": mc["metric_improvement_vs_pid_impulse"].median(),
                    "median_ratio_vs_dead_zone_only": mc["metric_improvement_vs_dead_zone_only"].median(),
                    "eq9_acted_share": (mc["metric_offset_pulses"] > 0).mean(),
                    **verdicts, "all": all(v == "yes" for v in verdicts.values())})
    return pd.DataFrame(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=20, help="Monte-Carlo draws per setting (default 20)")
    parser.add_argument("--out", help="also write the table as CSV here")
    args = parser.parse_args()
    table = calibrate(args.draws)
    if args.out:
        table.to_csv(args.out, index=False)
    shown = table.drop(columns=["sample_rate_hz"]).rename(columns={"width_increment_s": "increment_s"})
    print(markdown_table(shown.map(lambda v: fmt(v, 3) if isinstance(v, float) else str(v))))
    print(f"\n{int(table['all'].sum())} of {len(table)} settings reproduce all four claims")


if __name__ == "__main__":
    main()
