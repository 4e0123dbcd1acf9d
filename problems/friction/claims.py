"""The claims of van Duin et al. that the suite checks: the limit cycle, eqs. 10-12 and the
factor of 4."""

from __future__ import annotations


from ocsuite.benchmarks.claims import fmt as _g
from ocsuite.benchmarks.claims import has_metrics as _has
from ocsuite.benchmarks.claims import rows_of as _rows
from ocsuite.problems.base import Claim
from ocsuite.problems.friction.impulse_scheduling import DRAW

def _impulse(frame, instance, backend):
    return _rows(frame, "impulse_scheduling", instance, backend=backend, successful=False).query("verified")


def vd_limit_cycle(frame):
    rows = _impulse(frame, "paper-step", "pid-impulse")
    if not _has(rows, "limit_cycle_pp", "d1"):
        return None
    ratio = (rows["metric_limit_cycle_pp"] / rows["metric_d1"]).median()
    return (f"mean peak to peak {_g(ratio)} d1 (turning points at the impulse periods' ends, last third)",
            bool(0.75 <= ratio <= 1.33))


def vd_increment(frame):
    rows = _impulse(frame, "paper-step", None)
    if not _has(rows, "d1", "d2", "dead_zone", "switching_bound"):
        return None
    r = rows.iloc[0]
    d1, d2 = r["metric_d1"], r["metric_d2"]
    return (f"d1 {_g(d1)}, d2 {_g(d2)}: d2 - d1 = {_g((d2 - d1) / d1)} d1; eq. 9 band [dead zone {_g(r['metric_dead_zone'])}, "
            f"switching bound {_g(r['metric_switching_bound'])})",
            bool(d2 - d1 < d1 and r["metric_dead_zone"] < r["metric_switching_bound"]))


def vd_steady_state(frame):
    rows = _impulse(frame, "paper-step", "limit-cycle-offset")
    if not _has(rows, "final_error", "dead_zone"):
        return None
    ratio = (rows["metric_final_error"] / (0.5 * rows["metric_dead_zone"])).median()
    return (f"final |e| {_g(rows['metric_final_error'].median())} = {_g(ratio)} x dead zone/2", bool(ratio <= 1.0))


def vd_factor_4(frame):
    """Judged over the Monte-Carlo draws: the offset's gain over pid-impulse, and over the
    dead zone alone (so the dead zone is not credited with eq. 9's effect)."""
    rows = _impulse(frame, f"*{DRAW}*", "limit-cycle-offset")
    if not _has(rows, "improvement_vs_pid_impulse", "improvement_vs_dead_zone_only", "offset_pulses"):
        return None
    ratio = rows["metric_improvement_vs_pid_impulse"]
    over_dead_zone = rows["metric_improvement_vs_dead_zone_only"].median()
    acted = float((rows["metric_offset_pulses"] > 0).mean())
    return (f"over {len(rows)} draws: tail error {_g(ratio.median())} times smaller than pid-impulse's (10-90%: "
            f"{_g(ratio.quantile(0.1))}-{_g(ratio.quantile(0.9))}), {_g(over_dead_zone)} times dead-zone-only's; "
            f"eq. 9 widened a pulse in {100 * acted:.0f}% of the draws",
            bool(2 <= ratio.median() <= 8 and acted >= 0.5 and over_dead_zone >= 1))


def vd_reactivation(frame):
    rows = _rows(frame, "impulse_scheduling", "*step*", backend="limit-cycle-offset", successful=False).query("verified")
    if not _has(rows, "reactivations", "in_dead_zone"):
        return None
    again = rows[(rows["metric_reactivations"] >= 1) & rows["metric_in_dead_zone"].astype(bool)]
    return (f"{again['instance'].nunique()} of {rows['instance'].nunique()} step instances re-activate and end in the dead zone",
            bool(len(again)))


def slow_pre_sliding_pole() -> str:
    """The cause the suite measures for the limit cycle, eq. 12 and factor-4 misses (model only)."""
    from ocsuite.problems.friction import impulse_scheduling as im
    from ocsuite.problems.instances import bundled_file, load_instance_file

    inst = next(i for i in load_instance_file(bundled_file("impulse_scheduling.toml")) if i.name == "paper-step")
    design = im.design(tuple(sorted(inst.data["controller"].items())))
    plant = inst.data["plant"]
    first = design["usable"][0]
    seen, peak = design["table_seen"][first] / design["d1"], design["table_peak"][first] / design["d1"]
    period = design["period"] * design["sample"]
    return (f"a likely cause, measured on the model: the pre-sliding pole sigma_1/sigma_0 = "
            f"{plant['sigma_1'] / plant['sigma_0'] * 1e3:.1f} ms is slower than the {period * 1e3:g} ms impulse period; "
            f"a d1 pulse ({design['min_width'] * design['sample'] * 1e3:g} ms) peaks at {peak:.2f} d1 and is still at "
            f"{seen:.2f} d1 when the next pulse is decided, creeping back to d1 at rest, so the controller acts on "
            f"displacements that are not yet those of the table the bounds of eqs. 10-12 are built from")


def width_grid() -> str:
    """Why d2 - d1 < d1 fails on a width grid (model only): eq. 8's quadratic growth."""
    return ("a likely cause: a pulse's displacement grows at least as the square of its width (eq. 8), so "
            "d2 - d1 < d1 needs d2's width below sqrt(2) times d1's; a finer width increment (or a smaller "
            "|f_p|, which widens the smallest plastic pulse) meets it")


VD = "van Duin et al., modified impulse controller"

CLAIMS: list[Claim] = [
    Claim("vd-fig7-limit-cycle", f"{VD}, Sec. 3.1, Fig. 7",
          "PID + impulse limit-cycles with a mean peak-to-peak oscillation equal to d1", "d1",
          "mean peak to peak within [0.75, 1.33] d1 on paper-step", vd_limit_cycle, cause=slow_pre_sliding_pole),
    Claim("vd-sec32-increment", f"{VD}, Sec. 3.2, eqs. 10-11",
          "Successive pulse displacements differ by less than d1 (d2 - d1 < d1), so a switching bound between "
          "the dead zone and d1/2 exists", "d2 - d1 < d1",
          "d2 - d1 < d1 and dead zone < switching bound (0.95 d1/2)", vd_increment, cause=width_grid),
    Claim("vd-eq12-steady-state", f"{VD}, Sec. 3.3, eq. 12",
          "With the limit-cycle offset the steady-state error is at most half the dead zone", "|e| <= dead zone/2",
          "final |e| at most dead zone/2 on paper-step", vd_steady_state, cause=slow_pre_sliding_pole),
    Claim("vd-sec34-factor-4", f"{VD}, Sec. 3.4",
          "The limit-cycle offset improves accuracy by a factor of 4", "4",
          "over the Monte-Carlo draws: median tail-error ratio to pid-impulse within [2, 8], eq. 9 acting in at "
          "least half of them, and at least as accurate as dead-zone-only (median ratio >= 1)", vd_factor_4,
          cause=slow_pre_sliding_pole),
    Claim("vd-fig9-reactivation", f"{VD}, Sec. 3.4, Fig. 9",
          "The friction's elasticity moves the mass out of the dead zone and the controller re-activates, then settles",
          "qualitative", "some step instance re-activates and ends in the dead zone", vd_reactivation),
]
