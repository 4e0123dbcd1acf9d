"""The claims of van Duin et al. that the suite checks: the limit cycle (Fig. 7), the
increment precondition (Sec. 3.2), eq. 12, the factor of 4 and Fig. 9's sequence.

``paper`` rows judge the paper's sentence on the paper step (``paper-step``: the printed
configuration of Sec. 2.3 with the documented choices of ``configuration.toml``);
``robustness`` rows ask the same over the Monte-Carlo draws or the other steps;
``mechanism`` rows ask whether eq. 9's shifts, the stated cause, produce the effect. Each
check takes its thresholds as keyword arguments, so the sensitivity rows re-judge the same
rows under another reading of the sentence as well as under another configuration
(:mod:`ocsuite.problems.friction.experiments`).
"""

from __future__ import annotations

import math

from ocsuite.claims import fmt as _g
from ocsuite.claims import has_metrics as _has
from ocsuite.claims import rows_of as _rows
from ocsuite.claims import Claim, Sensitivity
from ocsuite.problems.friction.impulse_scheduling import DRAW

STEP = "paper-step"


def _impulse(frame, instance, backend):
    return _rows(frame, "impulse_scheduling", instance, backend=backend, successful=False).query("verified")


def _one(frame, backend, *metrics):
    rows = _impulse(frame, STEP, backend)
    return rows.iloc[0] if _has(rows, *metrics) else None


def vd_limit_cycle(frame, low: float = 0.75, high: float = 1.33):
    """Fig. 7: pid-impulse's mean peak to peak, in d1, within [low, high]."""
    r = _one(frame, "pid-impulse", "limit_cycle_pp", "d1")
    if r is None:
        return None
    ratio = r["metric_limit_cycle_pp"] / r["metric_d1"]
    return f"mean peak to peak {_g(ratio)} d1 (turning points at the impulse periods' ends, last third)", bool(low <= ratio <= high)


def vd_increment(frame):
    """Sec. 3.2: d2 - d1 < d1, and eq. 9's band [dead-zone bound, switching bound) not empty."""
    r = _one(frame, None, "d1", "d2", "disable_bound", "switching_bound")
    if r is None:
        return None
    d1, d2 = r["metric_d1"], r["metric_d2"]
    return (f"d1 {_g(d1)}, d2 {_g(d2)}: d2 - d1 = {_g((d2 - d1) / d1)} d1; eq. 9 band [{_g(r['metric_disable_bound'])}, "
            f"switching bound {_g(r['metric_switching_bound'])})",
            bool(d2 - d1 < d1 and r["metric_disable_bound"] < r["metric_switching_bound"]))


def vd_steady_state(frame):
    """Eq. 12: limit-cycle-offset's final |e| at most dead zone / 2, dead zone = (d2 - d1) / 2 (eq. 11)."""
    r = _one(frame, "limit-cycle-offset", "final_error", "dead_zone")
    if r is None:
        return None
    ratio = r["metric_final_error"] / (0.5 * r["metric_dead_zone"])
    return f"final |e| {_g(r['metric_final_error'])} = {_g(ratio)} x dead zone/2", bool(ratio <= 1.0)


def vd_factor_4(frame, low: float = 2.0, high: float = 8.0):
    """Sec. 3.4 on the simulated step: pid-impulse's tail error over limit-cycle-offset's."""
    r = _one(frame, "limit-cycle-offset", "improvement_vs_pid_impulse")
    if r is None:
        return None
    ratio = r["metric_improvement_vs_pid_impulse"]
    return f"tail error {_g(ratio)} times smaller than pid-impulse's", bool(low <= ratio <= high)


def vd_factor_4_draws(frame, low: float = 2.0, high: float = 8.0):
    rows = _impulse(frame, f"*{DRAW}*", "limit-cycle-offset")
    if not _has(rows, "improvement_vs_pid_impulse"):
        return None
    ratio = rows["metric_improvement_vs_pid_impulse"]
    return (f"over {len(rows)} draws: median {_g(ratio.median())} (10-90%: {_g(ratio.quantile(0.1))}-"
            f"{_g(ratio.quantile(0.9))})", bool(low <= ratio.median() <= high))


def vd_factor_4_mechanism(frame, share: float = 2.0):
    """Eq. 9's part of the gain: limit-cycle-offset against the same dead zone without eq. 9
    (dead-zone-only) on the paper step, with at least one pulse widened."""
    r = _one(frame, "limit-cycle-offset", "improvement_vs_dead_zone_only", "offset_pulses")
    if r is None:
        return None
    ratio, widened = r["metric_improvement_vs_dead_zone_only"], int(r["metric_offset_pulses"])
    return (f"tail error {_g(ratio)} times smaller than dead-zone-only's; eq. 9 widened {widened} pulses",
            bool(ratio >= share and widened >= 1))


def fig9_sequence(r, before: int = 2, after: int = 1) -> bool:
    """Fig. 9: at least ``before`` shifts before the controller first switches off, a
    re-activation, at least ``after`` shift after it, and the end off with |e| <= dead zone / 2."""
    return bool(r["metric_shifts_before_disable"] >= before and r["metric_reactivations"] >= 1
                and r["metric_shifts_after_reactivation"] >= after and not math.isnan(r["metric_steady_from_s"])
                and r["metric_final_error"] <= 0.5 * r["metric_dead_zone"])


FIG9 = ("shifts_before_disable", "reactivations", "shifts_after_reactivation", "steady_from_s", "final_error", "dead_zone")


def _fig9_text(r) -> str:
    def at(key: str, happened: str, never: str) -> str:
        value = r[f"metric_{key}"]
        return never if math.isnan(value) else f"{happened} {value:g} s"

    return (f"{int(r['metric_shifts_before_disable'])} shifts, {at('first_disable_s', 'off at', 'never off')}, "
            f"{at('first_reactivation_s', 're-activated at', 'never re-activated')}, "
            f"{int(r['metric_shifts_after_reactivation'])} shifts after, "
            f"{at('steady_from_s', 'off for good from', 'still on at the end')}; final |e| "
            f"{_g(r['metric_final_error'] / (0.5 * r['metric_dead_zone']))} x dead zone/2")


def vd_reactivation(frame, before: int = 2, after: int = 1):
    r = _one(frame, "limit-cycle-offset", *FIG9[:3], "final_error", "dead_zone")
    if r is None:
        return None
    return _fig9_text(r) + " (paper: 2 shifts, off at 0.1 s, on at 0.12 s, a third shift, steady at 0.2 s)", \
        fig9_sequence(r, before, after)


def vd_reactivation_steps(frame):
    rows = _rows(frame, "impulse_scheduling", "*step*", backend="limit-cycle-offset", successful=False).query("verified")
    rows = rows[rows["instance"].eq(STEP) | rows["instance"].str.startswith("step-")]  # the printed configuration's steps
    if not _has(rows, *FIG9[:3], "final_error", "dead_zone"):
        return None
    ok = rows[[fig9_sequence(r) for _, r in rows.iterrows()]]
    return (f"{ok['instance'].nunique()} of {rows['instance'].nunique()} step instances follow Fig. 9's sequence",
            bool(len(ok) * 2 >= len(rows)))


# -- sensitivity: one unprinted choice at a time, on the paper step -------------------------------
CONFIGURATION_CHOICES: list[tuple[str, list[tuple[str, dict, bool]]]] = [
    ("pulse height |f_p| (F_s = 2)", [(f"{h:g}", {"controller": {"pulse_height": h}}, h == 3.0) for h in (2.2, 2.5, 3.0, 4.0, 6.0)]),
    ("pulse width gain k_pwm", [("Sec. 2.3's eq. 8 matching", {}, True), ("8000", {"controller": {"k_pwm": 8000.0}}, False),
                                ("32000", {"controller": {"k_pwm": 32000.0}}, False)]),
    ("PID gains (kp, ki, kd)", [("1000, 1000, 100", {}, True), ("1000, 0, 100 (no integral term)", {"controller": {"ki": 0.0}}, False),
                                ("300, 300, 30", {"controller": {"kp": 300.0, "ki": 300.0, "kd": 30.0}}, False),
                                ("3000, 3000, 300", {"controller": {"kp": 3000.0, "ki": 3000.0, "kd": 300.0}}, False)]),
    ("when the displacement table is read", [(read, {"controller": {"displacement_read": read}}, read == "rest")
                                             for read in ("rest", "period", "peak")]),
    ("d1 rule: share of its peak a pulse keeps at rest", [(f"{f:g}", {"controller": {"plastic_fraction": f}}, f == 0.5)
                                                          for f in (0.3, 0.5, 0.8, 0.9)]),
    ("reading of the dead zone (eqs. 11-12)", [("band |e| <= dead zone / 2", {}, True),
                                               ("full width |e| < dead zone", {"controller": {"dead_zone_reading": "full-width"}}, False)]),
    ("switching bound (eq. 10: below d1 / 2)", [(f"{f:g} d1 / 2", {"controller": {"switching_bound_fraction": f}}, f == 0.95)
                                               for f in (0.5, 0.95)]),
    ("width grid (printed for the experiments, Sec. 2.3)", [
        ("1 ms at 2 kHz", {}, True), ("0.5 ms at 2 kHz", {"controller": {"width_increment_s": 0.0005}}, False),
        ("0.25 ms at 4 kHz", {"controller": {"width_increment_s": 0.00025, "sample_rate_hz": 4000.0}}, False)]),
    ("simulated step (Sec. 3.4 prints none)", [(f"{s * 1e3:g} mrad", {"step": s}, s == 0.001) for s in (0.0003, 0.001, 0.002)]),
    ("horizon", [("0.5 s", {}, True), ("1 s", {"horizon_s": 1.0}, False)]),
    ("whole configuration", [("printed + documented choices", {}, True), ("suite-tuned (earlier defaults)", {"base": "suite-tuned-step"}, False),
                             ("paper-implied fit", {"base": "paper-implied-step"}, False)]),
]


def _frame_of(change: dict):
    from ocsuite.problems.friction.experiments import paper_step

    return paper_step(tuple(sorted(change.get("controller", {}).items())), tuple(sorted(change.get("plant", {}).items())),
                      change.get("step"), change.get("horizon_s"), change.get("base", "paper-step"))


def configuration_sensitivity(check, readings: list[tuple[str, list[tuple[str, dict, bool]]]] = ()):
    """A sensitivity hook: ``check`` under each alternative configuration (re-simulated on the
    model) and under each alternative reading of the rule (keyword arguments of ``check``,
    on the run's rows)."""
    def hook(frame) -> list[Sensitivity]:
        out = []
        for choice, alternatives in readings:
            for label, kwargs, default in alternatives:
                out.append(_sensitivity(choice, label, check(frame, **kwargs), default, "not judged"))
        for choice, alternatives in CONFIGURATION_CHOICES:
            for label, change, default in alternatives:
                rows = frame if default else _frame_of(change)
                out.append(_sensitivity(choice, label, check(rows), default, "not judged" if len(rows) else
                                        "fewer than two plastic widths"))
        return out

    return hook


def _sensitivity(choice, label, result, default, why: str) -> Sensitivity:
    if result is None:
        return Sensitivity(choice, label, why, None, default)
    return Sensitivity(choice, label, result[0], bool(result[1]), default)


FACTOR_READINGS = [("reading of 'a factor of 4'", [("within [2, 8]", {}, True), ("within [3, 5.33]", {"low": 3.0, "high": 16 / 3}, False),
                                                    ("at least 4", {"low": 4.0, "high": math.inf}, False)])]
FIG7_READINGS = [("reading of 'equal to d1'", [("within [0.75, 1.33] d1", {}, True), ("within [0.9, 1.11] d1", {"low": 0.9, "high": 1 / 0.9}, False)])]
FIG9_READINGS = [("shifts Fig. 9 describes", [("2 before, 1 after", {}, True), ("1 before, 0 after", {"before": 1, "after": 0}, False)])]
MECHANISM_READINGS = [("share of the factor eq. 9 must give", [("2 (half of 4, log scale)", {}, True), ("1 (no worse)", {"share": 1.0}, False)])]


# -- causes: an experiment removes the cause in a model variant ----------------------------------
def _experiment(check, change: dict, label: str, measured: str) -> str:
    result = check(_frame_of(change))
    if result is None:
        return f"{measured}; cause not established: the experiment ({label}) has no plastic pair of widths"
    if result[1]:
        return f"cause: {measured}; experiment: {label}, everything else equal, and the claim holds ({result[0]})"
    return f"cause not established: {measured}; experiment: {label}, everything else equal, and the claim still fails ({result[0]})"


def slow_pole_cause(check):
    """The slow pre-sliding pole sigma_1 / sigma_0 against the impulse period: the
    experiment scales sigma_1 down tenfold, so the pole (2.7 ms) is faster than the 10 ms
    period, in the plant and in the controllers' design alike."""
    def cause() -> str:
        from ocsuite.problems.friction.experiments import bundled

        plant = bundled().data["plant"]
        pole = plant["sigma_1"] / plant["sigma_0"]
        measured = (f"the pre-sliding pole sigma_1/sigma_0 = {pole * 1e3:.1f} ms is slower than the 10 ms impulse period "
                    "(a pulse has not settled when the next is decided)")
        return _experiment(check, {"plant": {"sigma_1": plant["sigma_1"] / 10}},
                           f"sigma_1 / 10, the pole at {pole * 1e2:.2f} ms", measured)

    return cause


GRID_MEASURED = ("a pulse's displacement grows about as the square of its width (eq. 8), so d2 - d1 < d1 needs d2's width "
                 "below sqrt(2) times d1's, which the printed 1 ms grid gives only from a 3 ms d1")
BAND_MEASURED = ("on the printed 1 ms grid d2 - d1 is several d1, so eq. 9's band [dead zone / 2, switching bound) is empty "
                 "and eq. 9 never widens a pulse")


def width_grid_cause(check, measured: str, increment_s: float, rate_hz: float = 2000.0):
    """A finer width grid, everything else equal: does the claim then hold?"""
    def cause() -> str:
        change = {"controller": {"width_increment_s": increment_s, "sample_rate_hz": rate_hz}}
        return _experiment(check, change, f"a {increment_s * 1e3:g} ms width grid at {rate_hz / 1e3:g} kHz", measured)

    return cause


VD = "van Duin et al., modified impulse controller"
ON_STEP = "on paper-step (the printed configuration, Sec. 2.3)"

CLAIMS: list[Claim] = [
    Claim("vd-fig7-limit-cycle", f"{VD}, Sec. 3.1, Fig. 7",
          "PID + impulse limit-cycles with a mean peak-to-peak oscillation equal to d1", "d1",
          f"mean peak to peak within [0.75, 1.33] d1, {ON_STEP}", vd_limit_cycle, cause=slow_pole_cause(vd_limit_cycle),
          sensitivity=configuration_sensitivity(vd_limit_cycle, FIG7_READINGS)),
    Claim("vd-sec32-increment", f"{VD}, Sec. 3.2, eqs. 10-11",
          "Successive pulse displacements differ by less than d1 (d2 - d1 < d1), so a switching bound between "
          "the dead zone and d1/2 exists", "d2 - d1 < d1",
          f"d2 - d1 < d1 and eq. 9's band [dead-zone bound, switching bound) not empty, {ON_STEP}", vd_increment,
          cause=width_grid_cause(vd_increment, GRID_MEASURED, 0.0005), sensitivity=configuration_sensitivity(vd_increment)),
    Claim("vd-eq12-steady-state", f"{VD}, Sec. 3.3, eq. 12",
          "With the limit-cycle offset the steady-state error is at most half the dead zone", "|e| <= dead zone/2",
          f"limit-cycle-offset's final |e| at most (d2 - d1) / 4, {ON_STEP}", vd_steady_state,
          cause=slow_pole_cause(vd_steady_state), sensitivity=configuration_sensitivity(vd_steady_state)),
    Claim("vd-sec34-factor-4", f"{VD}, Sec. 3.4",
          "The limit-cycle offset improves accuracy by a factor of 4", "4",
          f"pid-impulse's tail error (largest |e| over the last third) over limit-cycle-offset's within [2, 8], {ON_STEP}",
          vd_factor_4, cause=slow_pole_cause(vd_factor_4), sensitivity=configuration_sensitivity(vd_factor_4, FACTOR_READINGS)),
    Claim("vd-sec34-factor-4-draws", f"{VD}, Sec. 3.4 (suite extension)",
          "The factor of 4 over perturbed plants and steps", "4",
          "median over the Monte-Carlo draws (friction +/-10%, steps 0.5-2 mrad) within [2, 8]", vd_factor_4_draws,
          scope="robustness"),
    Claim("vd-sec34-factor-4-mechanism", f"{VD}, Sec. 3.2-3.4 (suite ablation)",
          "The gain comes from eq. 9's shifts, not from the dead zone alone", "qualitative",
          f"limit-cycle-offset's tail error at least 2 times (half the factor 4 on a log scale) smaller than dead-zone-only's, "
          f"with a pulse widened by eq. 9, {ON_STEP}", vd_factor_4_mechanism, scope="mechanism",
          cause=width_grid_cause(vd_factor_4_mechanism, BAND_MEASURED, 0.00025, 4000.0),
          sensitivity=configuration_sensitivity(vd_factor_4_mechanism, MECHANISM_READINGS)),
    Claim("vd-fig9-reactivation", f"{VD}, Sec. 3.4, Fig. 9",
          "Two shifts, the controller off; the friction's elasticity moves the mass out of the dead zone, the "
          "controller re-activates and shifts a third time, then settles", "off 0.1 s, on 0.12 s, steady 0.2 s",
          f"at least 2 eq. 9 shifts before the first switch-off, a re-activation, a shift after it, off at the end with "
          f"|e| <= dead zone / 2, {ON_STEP}", vd_reactivation, cause=width_grid_cause(vd_reactivation, BAND_MEASURED, 0.00025, 4000.0),
          sensitivity=configuration_sensitivity(vd_reactivation, FIG9_READINGS)),
    Claim("vd-fig9-reactivation-steps", f"{VD}, Sec. 3.4, Fig. 9 (suite extension)",
          "Fig. 9's sequence on other steps", "qualitative",
          "at least half of the step instances (unsmoothed) follow Fig. 9's sequence", vd_reactivation_steps, scope="robustness"),
]
