"""The claims table: a verdict follows the rule on the rows, and no rows means 'not run'."""

import pandas as pd

from ocsuite.benchmarks.claims import claims_table
from ocsuite.problems import problems

CLAIMS = [claim for problem in problems().values() for claim in problem.claims()]


def verdicts(frame):
    table = claims_table(frame).frame.set_index("claim")
    return table["reproduced"].to_dict(), table["suite value"].to_dict()


def impulse_rows(final_error, dead_zone=3e-6):
    base = dict(problem="impulse_scheduling", instance="paper-step", formulation="closed-loop", smoother="none",
                settings="default", repeat=0, status="optimal", verified=True, success=True)
    return pd.DataFrame([dict(base, backend="limit-cycle-offset", metric_final_error=final_error,
                              metric_dead_zone=dead_zone, metric_improvement_vs_pid_impulse=4.2)])


def test_claims_without_rows_are_not_run():
    frame = impulse_rows(1e-6).iloc[0:0]
    result, _ = verdicts(frame)
    assert len(result) == len(CLAIMS) == len({c.key for c in CLAIMS})
    model_only = {"gp-sec41-area-ratio", "gp-sec22-basis-count"}
    assert {k for k, v in result.items() if v != "not run"} == model_only
    assert result["gp-sec41-area-ratio"] == "yes"


def test_a_verdict_follows_its_rule():
    inside, _ = verdicts(impulse_rows(1.4e-6))  # half the dead zone is 1.5e-6
    outside, values = verdicts(impulse_rows(1.6e-6))
    assert inside["vd-eq12-steady-state"] == "yes" and outside["vd-eq12-steady-state"] == "no"
    assert "1.067 x dead zone/2" in values["vd-eq12-steady-state"]
    assert inside["vd-sec34-factor-4"] == "yes"
    assert inside["vd-fig7-limit-cycle"] == "not run"  # no pid-impulse row


def test_claims_count_only_answers_within_the_instance_tolerances():
    """A row judged more loosely than the instance file (the QP default profile, x1e4)
    ranks solvers but does not support a claim: here it alone would break the range limit."""
    base = dict(problem="inverse_accommodation", formulation="nearest", smoother="none", repeat=0,
                status="optimal", verified=True, success=True, backend="osqp")
    free = dict(base, instance="paper-eq20", settings="high_accuracy", tolerance_scale=0.1,
                metric_residual_norm=1e-15, metric_damper_max=3.2)
    tight = dict(base, instance="paper-eq20-range-limited", settings="high_accuracy", tolerance_scale=0.1,
                 metric_residual_norm=2.745, metric_damper_max=2.0)
    loose = dict(tight, settings="default", tolerance_scale=1e4, metric_residual_norm=2.7, metric_damper_max=2.0004)
    result, values = verdicts(pd.DataFrame([free, tight, loose]))
    assert result["gp-sec5-range-limited"] == "yes" and "residual 2.745" in values["gp-sec5-range-limited"]
    result, _ = verdicts(pd.DataFrame([free, dict(tight, tolerance_scale=1.0, metric_damper_max=2.0004)]))
    assert result["gp-sec5-range-limited"] == "no"  # the same answer within the file's tolerances breaks the limit


def test_a_claim_not_reproduced_gives_its_measured_cause():
    def notes(frame):
        return claims_table(frame).frame.set_index("claim")["note"].to_dict()

    assert notes(impulse_rows(1.4e-6))["vd-eq12-steady-state"] == ""
    cause = notes(impulse_rows(1.6e-6))["vd-eq12-steady-state"]
    assert "sigma_1/sigma_0 = 26.7 ms" in cause and "1.23 d1" in cause  # measured on the model, not written down
