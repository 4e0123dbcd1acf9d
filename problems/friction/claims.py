"""The claims of van Duin et al. that the suite checks: the limit cycle, eqs. 10-12 and the
factor of 4."""

from __future__ import annotations


from ocsuite.benchmarks.claims import fmt as _g
from ocsuite.benchmarks.claims import has_metrics as _has
from ocsuite.benchmarks.claims import rows_of as _rows
from ocsuite.problems.base import Claim

def _impulse(frame, instance, backend):
    return _rows(frame, "impulse_scheduling", instance, backend=backend, successful=False).query("verified")


def vd_limit_cycle(frame):
    rows = _impulse(frame, "paper-step", "pid-impulse")
    if not _has(rows, "limit_cycle_pp", "d1"):
        return None
    ratio = (rows["metric_limit_cycle_pp"] / rows["metric_d1"]).median()
    return f"peak to peak {_g(ratio)} d1 (largest minus smallest over the last third)", bool(0.75 <= ratio <= 1.33)


def vd_increment(frame):
    rows = _impulse(frame, "paper-step", None)
    if not _has(rows, "d1", "d2", "dead_zone", "switching_bound"):
        return None
    r = rows.iloc[0]
    d1, d2 = r["metric_d1"], r["metric_d2"]
    return (f"d1 {_g(d1)}, d2 {_g(d2)}: d2 - d1 = {_g(d2 - d1)}; switching bound {_g(r['metric_switching_bound'])}, "
            f"dead zone {_g(r['metric_dead_zone'])}",
            bool(d2 - d1 < d1 and r["metric_switching_bound"] < d1 / 2 and r["metric_switching_bound"] > r["metric_dead_zone"]))


def vd_steady_state(frame):
    rows = _impulse(frame, "paper-step", "limit-cycle-offset")
    if not _has(rows, "final_error", "dead_zone"):
        return None
    ratio = (rows["metric_final_error"] / (0.5 * rows["metric_dead_zone"])).median()
    return (f"final |e| {_g(rows['metric_final_error'].median())} = {_g(ratio)} x dead zone/2", bool(ratio <= 1.0))


def vd_factor_4(frame):
    rows = _impulse(frame, "paper-step", "limit-cycle-offset")
    if not _has(rows, "improvement_vs_pid_impulse"):
        return None
    factor = rows["metric_improvement_vs_pid_impulse"].median()
    return f"tail error {_g(factor)} times smaller than pid-impulse's", bool(2 <= factor <= 8)


def vd_reactivation(frame):
    rows = _rows(frame, "impulse_scheduling", "*step*", backend="limit-cycle-offset", successful=False).query("verified")
    if not _has(rows, "reactivations", "in_dead_zone"):
        return None
    again = rows[(rows["metric_reactivations"] >= 1) & rows["metric_in_dead_zone"].astype(bool)]
    return (f"{again['instance'].nunique()} of {rows['instance'].nunique()} step instances re-activate and end in the dead zone",
            bool(len(again)))


def slow_pre_sliding_pole() -> str:
    """The cause the suite measures for the limit cycle and eq. 12 misses (model only)."""
    from ocsuite.problems.friction import impulse_scheduling as im
    from ocsuite.problems.friction import lugre
    from ocsuite.problems.instances import bundled_file, load_instance_file

    inst = next(i for i in load_instance_file(bundled_file("impulse_scheduling.toml")) if i.name == "paper-step")
    task = im.build(inst, "closed-loop")
    params, height = lugre.LuGreParams(**inst.data["plant"]), inst.data["controller"]["pulse_height"]
    period = task.period_samples * task.sample_period
    width = task.min_width * task.sample_period
    d1 = lugre.pulse_displacement(width, height, params)
    seen = lugre.pulse_displacement(width, height, params, settle_s=period - width) / d1
    rest = lugre.pulse_displacement(width, height, params, settle_s=1.0) / d1
    return (f"a likely cause, measured on the model: the pre-sliding pole sigma_1/sigma_0 = "
            f"{params.sigma_1 / params.sigma_0 * 1e3:.1f} ms is slower than the {period * 1e3:g} ms impulse period; "
            f"one d1 pulse ({width * 1e3:g} ms) has moved the mass {seen:.2f} d1 when the next pulse is decided and "
            f"{rest:.3f} d1 at rest, so the controller acts on a displacement that is still creeping back, "
            f"while the bounds of eqs. 10-12 are built from each pulse's final displacement")


VD = "van Duin et al. (002)"

CLAIMS: list[Claim] = [
    Claim("vd-fig7-limit-cycle", f"{VD}, Sec. 3.1, Fig. 7",
          "PID + impulse limit-cycles with a peak-to-peak oscillation equal to d1", "d1",
          "peak to peak within [0.75, 1.33] d1", vd_limit_cycle, cause=slow_pre_sliding_pole),
    Claim("vd-sec32-increment", f"{VD}, Sec. 3.2, eqs. 10-11",
          "Successive pulse displacements differ by less than d1 (d2 - d1 < d1), so a switching bound between "
          "the dead zone and d1/2 exists", "d2 - d1 < d1",
          "d2 - d1 < d1 and dead zone < switching bound < d1/2", vd_increment),
    Claim("vd-eq12-steady-state", f"{VD}, Sec. 3.3, eq. 12",
          "With the limit-cycle offset the steady-state error is at most half the dead zone", "|e| <= dead zone/2",
          "final |e| at most dead zone/2 on paper-step", vd_steady_state, cause=slow_pre_sliding_pole),
    Claim("vd-sec34-factor-4", f"{VD}, Sec. 3.4",
          "The limit-cycle offset improves accuracy by a factor of 4", "4",
          "tail-error ratio to pid-impulse within [2, 8] (pulse height and gains are not printed)", vd_factor_4),
    Claim("vd-fig9-reactivation", f"{VD}, Sec. 3.4, Fig. 9",
          "The friction's elasticity moves the mass out of the dead zone and the controller re-activates, then settles",
          "qualitative", "some step instance re-activates and ends in the dead zone", vd_reactivation),
]
