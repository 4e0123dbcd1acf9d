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


def test_a_reading_of_the_rule_is_a_sensitivity_row():
    row = dict(BASE, instance="paper-step", backend="limit-cycle-offset", metric_improvement_vs_pid_impulse=3.0)
    frame = pd.DataFrame([row])
    found = {v.alternative: v for v in claim("vd-sec34-factor-4").sensitivity(frame) if v.choice == "reading of 'a factor of 4'"}
    assert found["within [2, 8]"].default and found["within [2, 8]"].reproduced
    assert found["within [3, 5.33]"].reproduced and not found["at least 4"].reproduced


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
