"""The claims table: a verdict follows the rule on the rows, and no rows means 'not run'."""

import pandas as pd
import pytest

from ocsuite.benchmarks.reporting.claims import claims_table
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


def failed_rows_of_every_problem():
    """One failed row of each registered problem, of an instance that no claim reads."""
    return pd.DataFrame([dict(problem=name, instance="no-such-instance", formulation="-", smoother="none", settings="default",
                              repeat=0, backend="-", status="error", verified=False, success=False) for name in problems()])


def test_claims_without_rows_are_not_run():
    result, _ = verdicts(failed_rows_of_every_problem())
    assert len(result) == len(CLAIMS) == len({c.key for c in CLAIMS})
    model_only = {"gp-sec41-area-ratio", "gp-sec22-basis-count"}
    assert {k for k, v in result.items() if v != "not run"} == model_only
    assert result["gp-sec41-area-ratio"] == "yes"


@pytest.mark.slow
def test_only_the_claims_of_the_problems_with_rows_are_judged():
    result, _ = verdicts(impulse_rows(1e-6))
    assert set(result) == {claim.key for claim in problems()["impulse_scheduling"].claims()}
    assert verdicts(impulse_rows(1e-6).iloc[0:0])[0] == {}


@pytest.mark.slow
def test_a_verdict_follows_its_rule():
    inside, _ = verdicts(impulse_rows(1.4e-6))  # half the dead zone is 1.5e-6
    outside, values = verdicts(impulse_rows(1.6e-6))
    assert inside["vd-eq12-steady-state"] == "yes" and outside["vd-eq12-steady-state"] == "no"
    assert "1.067 x dead zone/2" in values["vd-eq12-steady-state"]
    assert inside["vd-sec34-factor-4"] == "yes"  # the paper's claim, on the paper step
    assert inside["vd-sec34-factor-4-draws"] == "not run"  # the suite's extension, over the Monte-Carlo draws only
    assert inside["vd-fig7-limit-cycle"] == "not run"  # no pid-impulse row


@pytest.mark.slow
def test_a_claim_not_reproduced_gives_its_measured_cause():
    def notes(frame):
        return claims_table(frame).frame.set_index("claim")["note"].to_dict()

    assert notes(impulse_rows(1.4e-6))["vd-eq12-steady-state"] == ""
    cause = notes(impulse_rows(1.6e-6))["vd-eq12-steady-state"]
    # the note names its experiment and what the experiment gave, measured on the model
    assert "sigma_1/sigma_0 = 26.7 ms" in cause and "experiment: sigma_1 / 10, the pole at 2.67 ms" in cause
    assert cause.startswith("cause: ") == ("the claim holds" in cause)
    assert "x dead zone/2" in cause.split("experiment")[1]


@pytest.mark.slow
def test_every_cause_note_says_cause_only_with_its_experiment():
    """A note says "cause" only where an experiment removed the cause in a model variant and
    the claim then held; otherwise what was measured and "cause not established"."""
    for claim in CLAIMS:
        if claim.cause is None:
            continue
        note = claim.cause()
        assert note == "" or note.startswith(("cause: ", "cause not established")), (claim.key, note)
        if note.startswith("cause: "):
            assert "experiment: " in note and "the claim holds" in note, (claim.key, note)


def test_every_claim_has_a_scope_and_the_paper_rows_come_first_in_the_summary():
    from ocsuite.benchmarks.reporting.claims import scope_summary
    from ocsuite.claims import SCOPES

    assert {c.scope for c in CLAIMS} <= set(SCOPES) and any(c.scope != "paper" for c in CLAIMS)
    table = pd.DataFrame({"scope": ["paper", "paper", "robustness", "mechanism"], "reproduced": ["yes", "no", "no", "not run"]})
    assert scope_summary(table) == ("paper claims: 1 yes, 1 no, 0 not run; suite extensions (robustness 1, mechanism 1): "
                                    "0 yes, 1 no, 1 not run")
