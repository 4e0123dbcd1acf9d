"""Every claim of van Duin et al.: each threshold of its rule with a frame just inside it
("yes") and one just outside it ("no"), its scope, and its sensitivity and cause hooks."""

import math

import pandas as pd
import pytest

from ocsuite.problems.friction import claims as fc
from ocsuite.problems.friction.claims import CLAIMS

D1, D2 = 2.5e-6, 4.5e-6
DZ = (D2 - D1) / 2
BASE = dict(problem="impulse_scheduling", formulation="closed-loop", smoother="none", settings="default", repeat=0,
            status="optimal", verified=True, success=True, metric_d1=D1, metric_d2=D2,
            metric_dead_zone=DZ, metric_disable_bound=DZ / 2, metric_switching_bound=0.95 * D1 / 2)


def claim(key: str):
    return next(c for c in CLAIMS if c.key == key)


def verdict(key: str, rows: list[dict]) -> str:
    """The verdict the claims table gives (see ``benchmarks.claims.claims_table``)."""
    result = claim(key).check(pd.DataFrame([dict(BASE, **r) for r in rows]))
    return "not run" if result is None else ("yes" if result[1] else "no")


def test_every_claim_is_tested_here_with_its_scope():
    assert {c.key: c.scope for c in CLAIMS} == {
        "vd-fig7-limit-cycle": "paper", "vd-sec32-increment": "paper", "vd-eq12-steady-state": "paper",
        "vd-sec34-factor-4": "paper", "vd-sec34-factor-4-draws": "robustness", "vd-sec34-factor-4-mechanism": "mechanism",
        "vd-fig9-reactivation": "paper", "vd-fig9-reactivation-steps": "robustness"}


@pytest.mark.parametrize("ratio, expected", [(0.76, "yes"), (0.74, "no"), (1.32, "yes"), (1.34, "no"), (1.0, "yes")])
def test_fig7_limit_cycle_at_its_bounds(ratio, expected):
    row = dict(instance="paper-step", backend="pid-impulse", metric_limit_cycle_pp=ratio * D1)
    assert verdict("vd-fig7-limit-cycle", [row]) == expected


def test_fig7_is_judged_on_the_paper_step_only():
    row = dict(instance="step-0.0003", backend="pid-impulse", metric_limit_cycle_pp=D1)
    assert verdict("vd-fig7-limit-cycle", [row]) == "not run"


@pytest.mark.parametrize("d2, bound, expected", [
    (1.98 * D1, 0.99, "yes"),
    (2.02 * D1, 0.99, "no"),   # d2 - d1 just above d1
    (1.98 * D1, 1.01, "no"),   # eq. 9's band [bound, switching bound) empty
])
def test_sec32_increment_at_its_bounds(d2, bound, expected):
    row = dict(instance="paper-step", backend="pid-impulse", metric_d2=d2, metric_disable_bound=bound * 0.95 * D1 / 2)
    assert verdict("vd-sec32-increment", [row]) == expected


@pytest.mark.parametrize("final, expected", [(0.99 * DZ / 2, "yes"), (1.01 * DZ / 2, "no")])
def test_eq12_steady_state_at_its_bound(final, expected):
    row = dict(instance="paper-step", backend="limit-cycle-offset", metric_final_error=final)
    assert verdict("vd-eq12-steady-state", [row]) == expected


@pytest.mark.parametrize("ratio, expected", [(2.02, "yes"), (1.98, "no"), (7.9, "yes"), (8.1, "no")])
def test_factor_4_on_the_paper_step_at_its_bounds(ratio, expected):
    row = dict(instance="paper-step", backend="limit-cycle-offset", metric_improvement_vs_pid_impulse=ratio)
    assert verdict("vd-sec34-factor-4", [row]) == expected
    draw = dict(row, instance="monte-carlo/draw=0001")
    assert verdict("vd-sec34-factor-4", [draw]) == "not run"


@pytest.mark.parametrize("ratios, expected", [([1.0, 2.02, 9.0], "yes"), ([1.0, 1.98, 9.0], "no"),
                                              ([1.0, 7.9, 9.0], "yes"), ([1.0, 8.1, 9.0], "no")])
def test_factor_4_over_the_draws_judges_the_median(ratios, expected):
    rows = [dict(instance=f"monte-carlo/draw={k:04d}", backend="limit-cycle-offset", metric_improvement_vs_pid_impulse=r)
            for k, r in enumerate(ratios)]
    assert verdict("vd-sec34-factor-4-draws", rows) == expected
    assert verdict("vd-sec34-factor-4-draws", [dict(rows[1], instance="paper-step")]) == "not run"


@pytest.mark.parametrize("ratio, widened, expected", [(2.02, 1, "yes"), (1.98, 1, "no"), (2.02, 0, "no")])
def test_mechanism_needs_eq9_to_give_half_the_factor(ratio, widened, expected):
    row = dict(instance="paper-step", backend="limit-cycle-offset", metric_improvement_vs_dead_zone_only=ratio,
               metric_offset_pulses=widened)
    assert verdict("vd-sec34-factor-4-mechanism", [row]) == expected


FIG9 = dict(instance="paper-step", backend="limit-cycle-offset", metric_shifts_before_disable=2, metric_reactivations=1,
            metric_shifts_after_reactivation=1, metric_first_disable_s=0.1, metric_first_reactivation_s=0.12,
            metric_steady_from_s=0.2, metric_final_error=0.99 * DZ / 2)


@pytest.mark.parametrize("change, expected", [
    ({}, "yes"),
    ({"metric_shifts_before_disable": 1}, "no"),        # one shift: Fig. 9 needs the second
    ({"metric_reactivations": 0}, "no"),
    ({"metric_shifts_after_reactivation": 0}, "no"),   # the third shift
    ({"metric_steady_from_s": math.nan}, "no"),        # still on at the end
    ({"metric_final_error": 1.01 * DZ / 2}, "no"),
])
def test_fig9_needs_the_sequence_it_describes(change, expected):
    assert verdict("vd-fig9-reactivation", [dict(FIG9, **change)]) == expected


@pytest.mark.parametrize("good, expected", [(2, "yes"), (1, "no")])
def test_fig9_over_the_steps_needs_half_of_them(good, expected):
    rows = [dict(FIG9, instance=name, metric_reactivations=1 if k < good else 0)
            for k, name in enumerate(["paper-step", "step-0.0003", "step-minus-0.002", "step-0.002"])]
    assert verdict("vd-fig9-reactivation-steps", rows) == expected
    assert verdict("vd-fig9-reactivation-steps", [dict(FIG9, instance="suite-tuned-step")]) == "not run"


@pytest.mark.slow
def test_a_reading_of_the_rule_is_a_sensitivity_row():
    row = dict(BASE, instance="paper-step", backend="limit-cycle-offset", metric_improvement_vs_pid_impulse=3.0)
    frame = pd.DataFrame([row])
    found = {v.alternative: v for v in claim("vd-sec34-factor-4").sensitivity(frame) if v.choice == "reading of 'a factor of 4'"}
    assert found["within [2, 8]"].default and found["within [2, 8]"].reproduced
    assert found["within [3, 5.33]"].reproduced and not found["at least 4"].reproduced


@pytest.mark.slow
def test_sensitivity_re_simulates_each_alternative_and_keeps_the_default():
    """On the model's paper step: the default alternative gives the claim's own verdict, and
    the full-width reading of the dead zone flips eq. 12 (the controller then switches off
    at |e| < (d2 - d1) / 2, which eq. 12's bound does not follow from)."""
    from ocsuite.problems.friction.experiments import paper_step

    frame = paper_step()
    c = claim("vd-eq12-steady-state")
    own = c.check(frame)[1]
    rows = c.sensitivity(frame)
    assert all(v.reproduced == own for v in rows if v.default)
    reading = {v.alternative: v.reproduced for v in rows if v.choice == "reading of the dead zone (eqs. 11-12)"}
    assert reading == {"band |e| <= dead zone / 2": True, "full width |e| < dead zone": False}


@pytest.mark.parametrize("holds, start", [(True, "cause: "), (False, "cause not established: ")])
def test_a_cause_note_names_its_experiment_and_says_cause_only_when_it_removes_the_effect(holds, start):
    seen = []

    def check(frame):
        seen.append(float(frame.loc[frame["backend"] == "pid-impulse", "metric_d1"].iloc[0]))
        return "measured", holds

    note = fc.slow_pole_cause(check)()
    assert note.startswith(start) and "experiment: sigma_1 / 10" in note and "(measured)" in note
    assert seen and seen[0] > 0  # the experiment ran the model variant


# -- at the thresholds, exactly (unit d1: the compared ratios are exact in binary) --------------
UNIT = dict(BASE, metric_d1=1.0, metric_d2=1.75, metric_dead_zone=0.375, metric_disable_bound=0.1875,
            metric_switching_bound=0.475)


def at(key: str, rows: list[dict]) -> tuple[str, bool] | None:
    return claim(key).check(pd.DataFrame([dict(UNIT, **r) for r in rows]))


@pytest.mark.parametrize("key, row, expected", [
    ("vd-fig7-limit-cycle", dict(backend="pid-impulse", metric_limit_cycle_pp=0.75), True),
    ("vd-fig7-limit-cycle", dict(backend="pid-impulse", metric_limit_cycle_pp=1.33), True),
    ("vd-sec32-increment", dict(backend="pid-impulse", metric_d2=2.0), False),                  # d2 - d1 = d1: not below
    ("vd-sec32-increment", dict(backend="pid-impulse", metric_disable_bound=0.475), False),     # band [b, b) empty
    ("vd-eq12-steady-state", dict(backend="limit-cycle-offset", metric_final_error=0.1875), True),
    ("vd-sec34-factor-4", dict(backend="limit-cycle-offset", metric_improvement_vs_pid_impulse=2.0), True),
    ("vd-sec34-factor-4", dict(backend="limit-cycle-offset", metric_improvement_vs_pid_impulse=8.0), True),
    ("vd-sec34-factor-4-mechanism", dict(backend="limit-cycle-offset", metric_improvement_vs_dead_zone_only=2.0,
                                         metric_offset_pulses=1), True),
    ("vd-fig9-reactivation", dict(FIG9, metric_final_error=0.1875, metric_dead_zone=0.375), True),
])
def test_each_bound_is_on_the_side_its_rule_says(key, row, expected):
    assert at(key, [dict(row, instance="paper-step")])[1] is expected


@pytest.mark.parametrize("median, expected", [(2.0, True), (8.0, True)])
def test_the_draws_bounds_are_inclusive(median, expected):
    rows = [dict(instance=f"monte-carlo/draw={k:04d}", backend="limit-cycle-offset", metric_improvement_vs_pid_impulse=r)
            for k, r in enumerate([1.0, median, 9.0])]
    assert at("vd-sec34-factor-4-draws", rows)[1] is expected


# -- every required metric, every filter ---------------------------------------------------------
FULL = {
    "vd-fig7-limit-cycle": dict(backend="pid-impulse", metric_limit_cycle_pp=1.0),
    "vd-sec32-increment": dict(backend="pid-impulse"),
    "vd-eq12-steady-state": dict(backend="limit-cycle-offset", metric_final_error=0.1),
    "vd-sec34-factor-4": dict(backend="limit-cycle-offset", metric_improvement_vs_pid_impulse=4.0),
    "vd-sec34-factor-4-mechanism": dict(backend="limit-cycle-offset", metric_improvement_vs_dead_zone_only=4.0,
                                        metric_offset_pulses=2),
    "vd-fig9-reactivation": dict(FIG9, metric_final_error=0.1, metric_dead_zone=0.375),
}
NEEDED = {
    "vd-fig7-limit-cycle": ("limit_cycle_pp", "d1"),
    "vd-sec32-increment": ("d1", "d2", "disable_bound", "switching_bound"),
    "vd-eq12-steady-state": ("final_error", "dead_zone"),
    "vd-sec34-factor-4": ("improvement_vs_pid_impulse",),
    "vd-sec34-factor-4-mechanism": ("improvement_vs_dead_zone_only", "offset_pulses"),
    "vd-fig9-reactivation": ("shifts_before_disable", "reactivations", "shifts_after_reactivation", "final_error", "dead_zone"),
}


@pytest.mark.parametrize("key, metric", [(k, m) for k, ms in NEEDED.items() for m in ms])
def test_a_row_without_a_metric_the_rule_needs_is_not_judged(key, metric):
    row = dict(FULL[key], instance="paper-step")
    assert at(key, [row]) is not None
    assert at(key, [dict(row, **{f"metric_{metric}": math.nan})]) is None


@pytest.mark.parametrize("key", [k for k in FULL if k != "vd-sec32-increment"])
def test_only_the_claim_s_controller_on_the_paper_step_counts(key):
    """A decoy row of another controller, or of another instance, that would flip the verdict."""
    row = dict(FULL[key], instance="paper-step")
    verdict = at(key, [row])[1]
    other = {"pid-impulse": "limit-cycle-offset", "limit-cycle-offset": "pid-impulse"}[row["backend"]]
    flipped = {k: (v * 100 if isinstance(v, float) and k.startswith("metric_") and k not in ("metric_d1",) else v)
               for k, v in row.items()}
    flipped = {**flipped, **({"metric_offset_pulses": 0} if "metric_offset_pulses" in row else {}),
               **({"metric_shifts_before_disable": 0} if "metric_shifts_before_disable" in row else {})}
    assert at(key, [flipped])[1] is not verdict  # the decoy's values alone give the other verdict
    assert at(key, [dict(flipped, backend=other), row])[1] is verdict
    assert at(key, [dict(flipped, instance="step-0.0003"), row])[1] is verdict


def test_a_verified_row_counts_whether_or_not_it_is_a_success():
    """The controllers' rows are judged on what the model re-simulated (verified), success or not."""
    row = dict(FULL["vd-eq12-steady-state"], instance="paper-step", success=False)
    assert at("vd-eq12-steady-state", [row]) is not None
    assert at("vd-eq12-steady-state", [dict(row, verified=False)]) is None
    rows = [dict(FIG9, instance=name, success=False) for name in ("paper-step", "step-0.0003")]
    assert at("vd-fig9-reactivation-steps", rows)[1] is True


def test_the_steps_claim_needs_only_the_sequence_metrics():
    rows = [dict(FIG9, instance=name, metric_steady_from_s=math.nan) for name in ("paper-step", "step-0.0003")]
    assert at("vd-fig9-reactivation-steps", rows) == ("0 of 2 step instances follow Fig. 9's sequence", False)


def test_the_fig9_rule_takes_its_shifts_as_arguments():
    r = pd.Series(dict(FIG9, metric_shifts_after_reactivation=0, metric_final_error=0.1, metric_dead_zone=0.375))
    assert fc.fig9_sequence(r, 2, 0) and not fc.fig9_sequence(r, 2, 1)
    frame = pd.DataFrame([dict(UNIT, **r.to_dict())])
    assert fc.vd_reactivation(frame, before=2, after=0)[1] and not fc.vd_reactivation(frame)[1]


# -- the suite values as a reader sees them ----------------------------------------------------------
@pytest.mark.parametrize("key, rows, text", [
    ("vd-fig7-limit-cycle", [FULL["vd-fig7-limit-cycle"]],
     "mean peak to peak 1 d1 (turning points at the impulse periods' ends, last third)"),
    ("vd-sec32-increment", [FULL["vd-sec32-increment"]],
     "d1 1, d2 1.75: d2 - d1 = 0.75 d1; eq. 9 band [0.1875, switching bound 0.475)"),
    ("vd-eq12-steady-state", [dict(FULL["vd-eq12-steady-state"], metric_final_error=0.375)],
     "final |e| 0.375 = 2 x dead zone/2"),
    ("vd-sec34-factor-4", [FULL["vd-sec34-factor-4"]], "tail error 4 times smaller than pid-impulse's"),
    ("vd-sec34-factor-4-mechanism", [FULL["vd-sec34-factor-4-mechanism"]],
     "tail error 4 times smaller than dead-zone-only's; eq. 9 widened 2 pulses"),
    ("vd-fig9-reactivation", [FULL["vd-fig9-reactivation"]],
     "2 shifts, off at 0.1 s, re-activated at 0.12 s, 1 shifts after, off for good from 0.2 s; final |e| 0.5333 x "
     "dead zone/2 (paper: 2 shifts, off at 0.1 s, on at 0.12 s, a third shift, steady at 0.2 s)"),
    ("vd-fig9-reactivation", [dict(FULL["vd-fig9-reactivation"], metric_first_disable_s=math.nan,
                                   metric_first_reactivation_s=math.nan, metric_steady_from_s=math.nan)],
     "2 shifts, never off, never re-activated, 1 shifts after, still on at the end; final |e| 0.5333 x dead zone/2 "
     "(paper: 2 shifts, off at 0.1 s, on at 0.12 s, a third shift, steady at 0.2 s)"),
])
def test_the_suite_value_text(key, rows, text):
    assert at(key, [dict(r, instance="paper-step") for r in rows])[0] == text


def test_the_increment_text_in_d1():
    row = dict(FULL["vd-sec32-increment"], instance="paper-step", metric_d1=2.0, metric_d2=3.0)
    assert at("vd-sec32-increment", [row])[0] == "d1 2, d2 3: d2 - d1 = 0.5 d1; eq. 9 band [0.1875, switching bound 0.475)"


def test_the_draws_claim_filters_and_needs_its_metric():
    rows = [dict(instance=f"monte-carlo/draw={k:04d}", backend="limit-cycle-offset", metric_improvement_vs_pid_impulse=r)
            for k, r in enumerate([1.0, 3.0, 9.0])]
    decoys = [dict(r, backend="pid-impulse", metric_improvement_vs_pid_impulse=1.0) for r in rows]
    assert at("vd-sec34-factor-4-draws", rows + decoys)[1] is True
    assert at("vd-sec34-factor-4-draws", [dict(r, metric_improvement_vs_pid_impulse=math.nan) for r in rows]) is None


def test_the_steps_claim_filters_its_controller_and_needs_its_metrics():
    good = [dict(FIG9, instance=name) for name in ("paper-step", "step-0.0003")]
    decoys = [dict(r, backend=b, metric_reactivations=0) for r in good for b in ("pid-impulse", "dead-zone-only")]
    assert at("vd-fig9-reactivation-steps", good + decoys)[1] is True
    for metric in ("final_error", "dead_zone"):
        assert at("vd-fig9-reactivation-steps", [dict(r, **{f"metric_{metric}": math.nan}) for r in good]) is None
    one_of_three = [dict(FIG9, instance=n, metric_reactivations=int(n == "paper-step"))
                    for n in ("paper-step", "step-0.0003", "step-minus-0.002")]
    assert at("vd-fig9-reactivation-steps", one_of_three)[1] is False  # 1 of 3 is below half


def test_the_draws_text():
    rows = [dict(instance=f"monte-carlo/draw={k:04d}", backend="limit-cycle-offset", metric_improvement_vs_pid_impulse=r)
            for k, r in enumerate([1.0, 3.0, 9.0])]
    assert at("vd-sec34-factor-4-draws", rows)[0] == "over 3 draws: median 3 (10-90%: 1.4-7.8)"


# -- the hooks built here, not at import ---------------------------------------------------------------
def test_a_hook_lists_every_reading_and_configuration_record_by_record(monkeypatch):
    from ocsuite.claims import Sensitivity
    from ocsuite.problems.friction.experiments import paper_step

    frame = pd.DataFrame([dict(UNIT, instance="paper-step", **dict(FULL["vd-sec34-factor-4"],
                                                                   metric_improvement_vs_pid_impulse=3.0))])
    hook = fc.configuration_sensitivity(fc.vd_factor_4, fc.FACTOR_READINGS)
    rows = hook(frame)
    three = "tail error 3 times smaller than pid-impulse's"
    assert rows[:3] == [Sensitivity("reading of 'a factor of 4'", "within [2, 8]", three, True, True),
                        Sensitivity("reading of 'a factor of 4'", "within [3, 5.33]", three, True, False),
                        Sensitivity("reading of 'a factor of 4'", "at least 4", three, False, False)]
    configurations = [(c, label) for c, alternatives in fc.CONFIGURATION_CHOICES for label, _, _ in alternatives]
    assert [(r.choice, r.alternative) for r in rows[3:]] == configurations
    defaults = [r for r in rows[3:] if r.default]
    assert all(r.suite_value == three for r in defaults)  # the run's own rows
    grid = next(r for r in rows if r.alternative == "0.25 ms at 4 kHz")
    expected = fc.vd_factor_4(paper_step((("sample_rate_hz", 4000.0), ("width_increment_s", 0.00025)), ()))
    assert (grid.suite_value, grid.reproduced, grid.default) == (expected[0], expected[1], False)
    # a check that cannot judge: said so; a configuration without two plastic widths: said so
    unjudged = fc.configuration_sensitivity(lambda _f, **_k: None, fc.FACTOR_READINGS)(frame)
    assert {r.suite_value for r in unjudged} == {"not judged"} and all(r.reproduced is None for r in unjudged)
    assert unjudged[0] == Sensitivity("reading of 'a factor of 4'", "within [2, 8]", "not judged", None, True)
    assert unjudged[3] == Sensitivity(fc.CONFIGURATION_CHOICES[0][0], fc.CONFIGURATION_CHOICES[0][1][0][0], "not judged",
                                      None, False)
    monkeypatch.setattr(fc, "_frame_of", lambda _change: pd.DataFrame())
    empty = fc.configuration_sensitivity(lambda f, **_k: None if f.empty else ("v", True))(frame)
    assert {r.suite_value for r in empty if not r.default} == {"fewer than two plastic widths"}
    assert {(r.suite_value, r.reproduced) for r in empty if r.default} == {("v", True)}


def test_the_configurations_a_hook_tries_are_the_ones_it_names():
    """Each alternative changes what it says (the frames differ where they should)."""
    base = fc._frame_of({})
    step = fc._frame_of({"step": 0.0003})
    longer = fc._frame_of({"horizon_s": 1.0})
    tuned = fc._frame_of({"base": "suite-tuned-step"})
    pole = fc._frame_of({"plant": {"sigma_1": 1200.0}})

    def metric(frame, name, backend="pid-impulse"):
        return float(frame.loc[frame["backend"] == backend, f"metric_{name}"].iloc[0])

    assert metric(base, "step") == 0.001 and metric(step, "step") == 0.0003
    assert metric(longer, "pulses") == 2 * metric(base, "pulses") == 100
    assert metric(tuned, "k_pwm") == 32000.0 and metric(base, "k_pwm") != 32000.0
    assert metric(pole, "d1") != metric(base, "d1")


def test_the_cause_notes_in_full():
    from ocsuite.problems.friction.experiments import paper_step

    seen = {}

    def check(frame):
        seen["d1"] = float(frame["metric_d1"].iloc[0])
        seen["d2"] = float(frame["metric_d2"].iloc[0])
        return "measured", True

    assert fc.slow_pole_cause(check)() == (
        "cause: the pre-sliding pole sigma_1/sigma_0 = 26.7 ms is slower than the 10 ms impulse period (a pulse has not "
        "settled when the next is decided); experiment: sigma_1 / 10, the pole at 2.67 ms, everything else equal, and the "
        "claim holds (measured)")
    assert seen["d1"] == float(paper_step((), (("sigma_1", 1200.0),))["metric_d1"].iloc[0])
    assert fc.width_grid_cause(check, "what was measured", 0.0005)() == (
        "cause: what was measured; experiment: a 0.5 ms width grid at 2 kHz, everything else equal, and the claim holds "
        "(measured)")
    assert seen["d2"] == float(paper_step((("sample_rate_hz", 2000.0), ("width_increment_s", 0.0005)), ())["metric_d2"].iloc[0])
    assert fc.width_grid_cause(lambda _frame: ("m", False), "what", 0.00025, 4000.0)() == (
        "cause not established: what; experiment: a 0.25 ms width grid at 4 kHz, everything else equal, and the claim "
        "still fails (m)")
    assert fc.width_grid_cause(lambda _frame: None, "what", 0.00025, 4000.0)() == (
        "what; cause not established: the experiment (a 0.25 ms width grid at 4 kHz) has no plastic pair of widths")
