"""Every claim of van Duin et al. has a frame that satisfies it ("yes") and one that violates it ("no")."""

import pandas as pd
import pytest

from ocsuite.problems.friction.claims import CLAIMS

D1, D2 = 2.5e-6, 4.5e-6
BASE = dict(problem="impulse_scheduling", formulation="closed-loop", smoother="none", settings="default", repeat=0,
            status="optimal", verified=True, success=True, metric_d1=D1, metric_d2=D2,
            metric_dead_zone=(D2 - D1) / 2, metric_switching_bound=0.95 * D1 / 2)


def verdict(key: str, rows: list[dict]) -> str:
    """The verdict the claims table gives (see ``benchmarks.claims.claims_table``)."""
    result = next(c for c in CLAIMS if c.key == key).check(pd.DataFrame([dict(BASE, **r) for r in rows]))
    return "not run" if result is None else ("yes" if result[1] else "no")


def test_every_claim_is_tested_here():
    assert {c.key for c in CLAIMS} == {"vd-fig7-limit-cycle", "vd-sec32-increment", "vd-eq12-steady-state",
                                       "vd-sec34-factor-4", "vd-fig9-reactivation"}


@pytest.mark.parametrize("peak_to_peak, expected", [(1.0 * D1, "yes"), (1.3 * D1, "yes"), (1.6 * D1, "no"), (0.5 * D1, "no")])
def test_fig7_limit_cycle(peak_to_peak, expected):
    row = dict(instance="paper-step", backend="pid-impulse", metric_limit_cycle_pp=peak_to_peak)
    assert verdict("vd-fig7-limit-cycle", [row]) == expected


@pytest.mark.parametrize("d2, expected", [(1.8 * D1, "yes"), (2.2 * D1, "no"), (1.97 * D1, "no")])
def test_sec32_increment(d2, expected):
    """d2 - d1 < d1 is not enough: eq. 9's band [dead zone, 0.95 d1 / 2) must not be empty."""
    row = dict(instance="paper-step", backend="pid-impulse", metric_d2=d2, metric_dead_zone=(d2 - D1) / 2)
    assert verdict("vd-sec32-increment", [row]) == expected


@pytest.mark.parametrize("final, expected", [(0.9 * (D2 - D1) / 4, "yes"), (1.1 * (D2 - D1) / 4, "no")])
def test_eq12_steady_state(final, expected):
    row = dict(instance="paper-step", backend="limit-cycle-offset", metric_final_error=final)
    assert verdict("vd-eq12-steady-state", [row]) == expected


def _draws(ratio_pid: float, ratio_dead_zone: float, widened: list[int]) -> list[dict]:
    return [dict(instance=f"monte-carlo-small/draw={k:04d}", backend="limit-cycle-offset",
                 metric_improvement_vs_pid_impulse=ratio_pid, metric_improvement_vs_dead_zone_only=ratio_dead_zone,
                 metric_offset_pulses=n) for k, n in enumerate(widened)]


@pytest.mark.parametrize("ratio_pid, ratio_dead_zone, widened, expected", [
    (4.0, 1.5, [1, 2, 0, 3], "yes"),
    (4.0, 1.0, [1, 1, 1, 1], "yes"),
    (1.5, 1.5, [1, 1, 1, 1], "no"),    # not the factor
    (9.0, 1.5, [1, 1, 1, 1], "no"),
    (4.0, 0.9, [1, 1, 1, 1], "no"),    # the dead zone alone does better
    (4.0, 1.5, [0, 0, 0, 1], "no"),    # eq. 9 hardly acted: the dead zone would get its credit
])
def test_sec34_factor_4_is_judged_over_the_draws(ratio_pid, ratio_dead_zone, widened, expected):
    assert verdict("vd-sec34-factor-4", _draws(ratio_pid, ratio_dead_zone, widened)) == expected


def test_sec34_factor_4_needs_draws():
    single = dict(instance="paper-step", backend="limit-cycle-offset", metric_improvement_vs_pid_impulse=4.0,
                  metric_improvement_vs_dead_zone_only=2.0, metric_offset_pulses=3)
    assert verdict("vd-sec34-factor-4", [single]) == "not run"


@pytest.mark.parametrize("reactivations, in_dead_zone, expected", [(1, True, "yes"), (0, True, "no"), (2, False, "no")])
def test_fig9_reactivation(reactivations, in_dead_zone, expected):
    row = dict(instance="step-0.0003", backend="limit-cycle-offset", metric_reactivations=reactivations,
               metric_in_dead_zone=in_dead_zone)
    assert verdict("vd-fig9-reactivation", [row]) == expected
