"""Every claim of Zhou et al. has a counterexample: rows built to satisfy a claim give
"yes", rows built to violate it give "no" (small frames, no solver)."""

import math

import pandas as pd
import pytest

from ocsuite.benchmarks.claims import claims_table
from ocsuite.problems.cable_robot.claims import PLANNING_CLAIMS, STIFFNESS_CLAIMS

CLAIMS = {claim.key: claim for claim in STIFFNESS_CLAIMS + PLANNING_CLAIMS}


def row(problem, instance, formulation, smoother="none", success=True, **metrics):
    return dict(problem=problem, instance=instance, formulation=formulation, backend="casadi-ipopt",
                settings="default", smoother=smoother, repeat=0, status="optimal" if success else "infeasible",
                verified=success, success=success, tolerance_scale=1.0,
                **{f"metric_{name}": value for name, value in metrics.items()})


def shaping(instance, formulation, **metrics):
    return row("stiffness_shaping", instance, formulation, **metrics)


def planning(instance, formulation, smoother="none", **metrics):
    return row("slider_planning", instance, formulation, smoother, **metrics)


def pair(x, y, u, **metrics):
    return shaping(f"directional-map/x={x:g},y={y:g},u={u:g}", "squared", **metrics)


def line(formulation, aligned_from_s, initial=30.0, mean=0.0):
    return planning("line-directional", formulation, initial_axis_error_deg=initial, aligned_from_s=aligned_from_s,
                    mean_axis_error_deg=mean, duration_s=8.0)


def limited(largest, tv):
    return planning("circle-360", "rate-limited", largest_step_mm=largest, step_limit_mm=5.0, total_variation_mm=tv)


MAP_OK = [pair(0, 0, 0, axis_error_deg=0.0, kappa=1.3), pair(0, 0, 90, axis_error_deg=0.05, kappa=1.2),
          pair(60, 0, 90, axis_error_deg=1e-6, kappa=1.1)]
RAW = planning("circle-360", "raw", largest_step_mm=80.0, step_limit_mm=5.0, total_variation_mm=900.0)

# claim -> (rows that satisfy it, rows that violate it)
CASES = {
    "zhou-fig4-tension-rounder": (
        [shaping("centre-isotropic-tension-only", "smooth", kappa=1.40, initial_kappa=1.46)],
        [shaping("centre-isotropic-tension-only", "smooth", kappa=1.02, initial_kappa=1.46)]),  # round: not "not round"
    "zhou-fig5-full-isotropic": (
        [shaping("centre-isotropic-full", "smooth", kappa=1.001)],
        [shaping("centre-isotropic-full", "smooth", kappa=1.2)]),
    "zhou-sec3c-reconfiguration": (
        [shaping("centre-isotropic-full", "smooth", kappa=1.0, initial_kappa=1.46),
         shaping("centre-isotropic-tension-only", "smooth", kappa=1.40)],
        [shaping("centre-isotropic-full", "smooth", kappa=1.42, initial_kappa=1.46),
         shaping("centre-isotropic-tension-only", "smooth", kappa=1.40)]),
    "zhou-sec3e-isotropy-traded": (
        [shaping("centre-max-stiffness-full", "eq10", max_stiffness_index=0.0066, kappa=1.35),
         shaping("centre-isotropic-full", "smooth", max_stiffness_index=0.0046)],
        [shaping("centre-max-stiffness-full", "eq10", max_stiffness_index=0.0066, kappa=1.005),
         shaping("centre-isotropic-full", "smooth", max_stiffness_index=0.0046)]),
    "zhou-sec5-redundancy-wider": (
        [shaping("centre-max-stiffness-full", "eq10", max_stiffness_index=0.0066),
         shaping("centre-max-stiffness-tension-only", "eq10", max_stiffness_index=0.0059)],
        [shaping("centre-max-stiffness-full", "eq10", max_stiffness_index=0.00591),
         shaping("centre-max-stiffness-tension-only", "eq10", max_stiffness_index=0.0059)]),
    "zhou-sec3d-directional": (
        MAP_OK,
        MAP_OK[:2] + [pair(60, 0, 90, axis_error_deg=13.6, kappa=2.4)]),
    "zhou-fig6-line-perpendicular": (
        [line("raw", 0.0), line("rate-limited", 1.9, mean=3.7)],
        [line("raw", 0.0, initial=2.0), line("rate-limited", 0.0, initial=2.0)]),  # never misaligned: no turn tested
    "zhou-fig7-raw-jerky": (
        [RAW],
        [planning("circle-360", "raw", largest_step_mm=4.0, step_limit_mm=5.0, total_variation_mm=900.0)]),
    "zhou-fig8-rate-limited": (
        [RAW, limited(5.0, 300.0)],
        [RAW, limited(6.0, 300.0)]),
    "zhou-sec4a-optimality-sacrificed": (
        [planning("circle-360", "rate-limited", loss_vs_raw_pct=1.5),
         planning("circle-360", "transcription", loss_vs_raw_pct=0.2)],
        [planning("circle-360", "rate-limited", loss_vs_raw_pct=1.5),
         planning("circle-360", "transcription", loss_vs_raw_pct=-2.0)]),
    "zhou-sec4a-acceleration": (
        [planning("circle-360-accel", "rate-limited", failed_points=0, acceleration_limit_ratio=1.0)],
        [planning("circle-360-accel", "rate-limited", failed_points=3, acceleration_limit_ratio=1.0)]),
    "zhou-sec4a-joint-filter": (
        [planning("circle-360", "raw", "ruckig", path_deviation_max_mm=4.0),
         planning("circle-360", "rate-limited", "toppra", path_deviation_max_mm=0.01)],
        [planning("circle-360", "raw", "ruckig", path_deviation_max_mm=0.5),
         planning("circle-360", "rate-limited", "toppra", path_deviation_max_mm=0.01)]),
}


def test_every_claim_has_a_case():
    assert set(CASES) == set(CLAIMS)


@pytest.mark.parametrize("key", sorted(CASES))
def test_claim_holds_on_its_example_and_fails_on_its_counterexample(key):
    good, bad = CASES[key]
    assert CLAIMS[key].check(pd.DataFrame(good))[1] is True
    assert CLAIMS[key].check(pd.DataFrame(bad))[1] is False


def test_the_same_verdicts_through_the_claims_table():
    good, bad = CASES["zhou-fig5-full-isotropic"]
    table = claims_table(pd.DataFrame(good)).frame.set_index("claim")
    assert table.loc["zhou-fig5-full-isotropic", "reproduced"] == "yes"
    table = claims_table(pd.DataFrame(bad)).frame.set_index("claim")
    assert table.loc["zhou-fig5-full-isotropic", "reproduced"] == "no"


@pytest.mark.parametrize("rows", [
    [pair(0, 0, 0, axis_error_deg=0.0, kappa=1.005)],  # isotropic: no major axis to turn
    [pair(0, 0, 0, axis_error_deg=0.0, kappa=1.3, success=False)],  # no successful row for the pair
    [pair(0, 0, 0, axis_error_deg=0.0, kappa=1.3), pair(0, 0, 90, axis_error_deg=0.2, kappa=1.3)],
])
def test_a_map_pair_counts_only_reached_at_kappa_and_within_the_tolerance(rows):
    value, reproduced = CLAIMS["zhou-sec3d-directional"].check(pd.DataFrame(rows))
    assert not reproduced and "pairs reached" in value


def test_the_map_pairs_are_read_from_the_best_row():
    worse = pair(0, 0, 90, axis_error_deg=20.0, kappa=1.8)
    value, reproduced = CLAIMS["zhou-sec3d-directional"].check(pd.DataFrame(MAP_OK + [worse]))
    assert reproduced and value.startswith("3 of 3 (point, u) pairs reached (100%)")


def test_a_line_that_turns_only_late_or_never_is_not_aligned():
    late = [line("raw", 0.0), line("rate-limited", 4.5)]  # more than half the 8 s line off
    never = [line("raw", 0.0), line("rate-limited", math.nan)]
    only_raw = [line("raw", 0.0)]
    for rows in (late, never, only_raw):
        assert CLAIMS["zhou-fig6-line-perpendicular"].check(pd.DataFrame(rows))[1] is False


def test_rows_judged_more_loosely_do_not_count():
    good, _ = CASES["zhou-fig5-full-isotropic"]
    loose = [dict(good[0], tolerance_scale=1e4)]
    assert CLAIMS["zhou-fig5-full-isotropic"].check(pd.DataFrame(loose)) is None


def test_the_directional_cause_is_measured_on_the_model():
    cause = CLAIMS["zhou-sec3d-directional"].cause()
    assert "of the map's 108 pairs have no configuration within 1 deg" in cause
    assert "at the centre the major axis stays within" in cause and "u = 90, 105, 120, 135 deg" in cause
