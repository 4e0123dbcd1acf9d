"""Every claim of Zhou et al. has a counterexample: rows built to satisfy a claim give
"yes", rows built to violate it give "no" (small frames, no solver)."""

import math

import numpy as np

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


# -- boundaries: every threshold of every rule, a frame just inside it and one just outside ------------
def fig4(kappa, initial=1.46):
    return [shaping("centre-isotropic-tension-only", "smooth", kappa=kappa, initial_kappa=initial)]


def fig5(kappa):
    return [shaping("centre-isotropic-full", "smooth", kappa=kappa)]


def sec3c(full_kappa, tension_kappa=1.40, initial=1.46):
    return [shaping("centre-isotropic-full", "smooth", kappa=full_kappa, initial_kappa=initial),
            shaping("centre-isotropic-tension-only", "smooth", kappa=tension_kappa)]


def sec3e(index, kappa, index_iso=0.0046):
    return [shaping("centre-max-stiffness-full", "eq10", max_stiffness_index=index, kappa=kappa),
            shaping("centre-isotropic-full", "smooth", max_stiffness_index=index_iso)]


def sec5(full, tension=0.0059):
    return [shaping("centre-max-stiffness-full", "eq10", max_stiffness_index=full),
            shaping("centre-max-stiffness-tension-only", "eq10", max_stiffness_index=tension)]


def fig6(initial=30.0, aligned=1.9):
    return [line("raw", 0.0, initial=initial), line("rate-limited", aligned, initial=initial)]


def raw(largest, tv=900.0, **metrics):
    return planning("circle-360", "raw", largest_step_mm=largest, step_limit_mm=5.0, total_variation_mm=tv, **metrics)


def losses(limited, transcription, raw_loss=None):
    rows = [planning("circle-360", "rate-limited", loss_vs_raw_pct=limited),
            planning("circle-360", "transcription", loss_vs_raw_pct=transcription)]
    return rows + ([planning("circle-360", "raw", loss_vs_raw_pct=raw_loss)] if raw_loss is not None else [])


def accel(failed=0, ratio=1.0, success=True):
    return [row("slider_planning", "circle-360-accel", "rate-limited", success=success, failed_points=failed,
                acceleration_limit_ratio=ratio)]


def filtered(ruckig, toppra):
    return [planning("circle-360", "raw", "ruckig", path_deviation_max_mm=ruckig),
            planning("circle-360", "rate-limited", "toppra", path_deviation_max_mm=toppra)]


def one_pair(axis_error, kappa):
    return MAP_OK[:2] + [pair(60, 0, 90, axis_error_deg=axis_error, kappa=kappa)]


# (claim, threshold, rows just inside it: "yes", rows just outside it: "no")
BOUNDARIES = [
    ("zhou-fig4-tension-rounder", "kappa >= 1.05", fig4(1.0505), fig4(1.0495)),
    ("zhou-fig4-tension-rounder", "kappa < initial", fig4(1.40, initial=1.40 * 1.01), fig4(1.40, initial=1.40)),
    ("zhou-fig5-full-isotropic", "kappa <= 1.01", fig5(1.0099), fig5(1.0101)),
    ("zhou-sec3c-reconfiguration", "ratio > 1", sec3c(1.46 - 0.06 * 1.01), sec3c(1.46 - 0.06 * 0.99)),
    ("zhou-sec3e-isotropy-traded", "eq. 10 above isotropic", sec3e(0.0046 * 1.01, 1.35), sec3e(0.0046 * 0.99, 1.35)),
    ("zhou-sec3e-isotropy-traded", "kappa > 1.01", sec3e(0.0066, 1.0102), sec3e(0.0066, 1.0098)),
    ("zhou-sec5-redundancy-wider", "> 1.01 x", sec5(0.0059 * 1.0106), sec5(0.0059 * 1.0094)),
    ("zhou-sec3d-directional", "axis error <= 0.1 deg", one_pair(0.099, 1.3), one_pair(0.101, 1.3)),
    ("zhou-sec3d-directional", "kappa >= 1.01", one_pair(0.0, 1.0101), one_pair(0.0, 1.0099)),
    ("zhou-fig6-line-perpendicular", "initial >= 10 deg", fig6(initial=10.1), fig6(initial=9.9)),
    ("zhou-fig6-line-perpendicular", "half the line", fig6(aligned=3.96), fig6(aligned=4.04)),
    ("zhou-fig7-raw-jerky", "step > V_max dt", [raw(5.05)], [raw(4.95)]),
    ("zhou-fig8-rate-limited", "step <= V_max dt + 1e-5 mm", [RAW, limited(5.0 + 0.9e-5, 300.0)],
     [RAW, limited(5.0 + 1.1e-5, 300.0)]),
    ("zhou-fig8-rate-limited", "total variation < raw's", [RAW, limited(5.0, 891.0)], [RAW, limited(5.0, 909.0)]),
    ("zhou-sec4a-optimality-sacrificed", "loss > 0.002%", losses(0.00202, 0.00202), losses(0.00202, 0.00198)),
    ("zhou-sec4a-acceleration", "no failed point", accel(failed=0), accel(failed=1)),
    ("zhou-sec4a-acceleration", "acceleration ratio <= 1 + 1e-6", accel(ratio=1 + 0.9e-6), accel(ratio=1 + 1.1e-6)),
    ("zhou-sec4a-acceleration", "successful", accel(), accel(success=False)),
    ("zhou-sec4a-joint-filter", "Ruckig > 1 mm", filtered(1.01, 0.01), filtered(0.99, 0.01)),
    ("zhou-sec4a-joint-filter", "TOPP-RA < 0.1 mm", filtered(4.0, 0.099), filtered(4.0, 0.101)),
]


@pytest.mark.parametrize("key, threshold, inside, outside", BOUNDARIES, ids=[f"{k}: {t}" for k, t, _, _ in BOUNDARIES])
def test_every_threshold_holds_just_inside_and_fails_just_outside(key, threshold, inside, outside):
    assert CLAIMS[key].check(pd.DataFrame(inside))[1] is True, f"{threshold}: just inside"
    assert CLAIMS[key].check(pd.DataFrame(outside))[1] is False, f"{threshold}: just outside"


def test_every_claim_has_a_boundary():
    assert {key for key, _, _, _ in BOUNDARIES} == set(CLAIMS)


def test_the_fig6_band_is_one_degree_in_the_rows_metric():
    """aligned_from_s (slider_planning.turning_metrics) counts a point aligned within 1 deg."""
    from ocsuite.problems.cable_robot.slider_planning import turning_metrics
    from ocsuite.problems.instances import bundled_file, load_instance_file

    inst = next(i for i in load_instance_file(bundled_file("slider_planning.toml")) if i.name == "line-directional")
    errors = np.full(81, 0.99)
    errors[:10] = 20.0
    assert turning_metrics(inst, errors, 0.1)["aligned_from_s"] == pytest.approx(1.0)
    errors[40] = 1.01
    assert turning_metrics(inst, errors, 0.1)["aligned_from_s"] == pytest.approx(4.1)
    errors[-1] = 1.01
    assert math.isnan(turning_metrics(inst, errors, 0.1)["aligned_from_s"])


def test_the_optimality_floor_is_ten_times_what_the_tolerances_could_produce():
    """The floor against the loss the instance file's verification tolerances allow between two
    rows (model only): loosening the tolerances or lowering the floor turns this red."""
    from ocsuite.problems.cable_robot.claims import OPTIMALITY_FLOOR_PCT, tolerance_loss_bound_pct
    from ocsuite.problems.instances import bundled_file, load_instance_file

    inst = next(i for i in load_instance_file(bundled_file("slider_planning.toml")) if i.name == "circle-360")
    tol = inst.data["tolerances"]
    two_rows = 2.0 * tolerance_loss_bound_pct(tol["equilibrium_N"], tol["bounds_mm"], points=6, keep=20)
    assert 1e-4 < two_rows < 2e-4  # the 1.8e-4 % of the rule text
    assert OPTIMALITY_FLOOR_PCT >= 10.0 * two_rows
    assert 10.0 * tolerance_loss_bound_pct(1e-4, 1e-4, points=6, keep=20) > OPTIMALITY_FLOOR_PCT


def test_a_loss_of_zero_is_not_a_sacrifice():
    assert CLAIMS["zhou-sec4a-optimality-sacrificed"].check(pd.DataFrame(losses(0.0, 0.0)))[1] is False


# -- scopes ----------------------------------------------------------------------------------------------
def test_scopes():
    assert {key: claim.scope for key, claim in CLAIMS.items() if claim.scope != "paper"} == {
        "zhou-sec3d-directional": "robustness"}
    directional = CLAIMS["zhou-sec3d-directional"]
    assert "suite extension of eq. 9" in directional.rule and "Suite extension of eq. 9" in directional.statement


# -- sensitivity -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("key", sorted(CASES))
def test_the_default_alternative_gives_the_claims_verdict(key):
    for rows in CASES[key]:
        frame = pd.DataFrame(rows)
        verdict = CLAIMS[key].check(frame)[1]
        variants = CLAIMS[key].sensitivity(frame)
        choices = {v.choice for v in variants}
        assert choices and all(2 <= sum(v.choice == c for v in variants) <= 5 for c in choices)
        for choice in choices:
            defaults = [v for v in variants if v.choice == choice and v.default]
            assert len(defaults) == 1 and defaults[0].reproduced is verdict, choice


# (claim, rows, choice contains, alternative, reproduced under it) where the default says the opposite
FLIPS = [
    ("zhou-fig4-tension-rounder", fig4(1.40), "more round", "at least 5% below", False),
    ("zhou-fig4-tension-rounder", fig4(1.08), "not round", "kappa >= 1.1", False),
    ("zhou-fig5-full-isotropic", fig5(1.005), "close to a circle", "kappa <= 1.001", False),
    ("zhou-fig5-full-isotropic", fig5(1.03), "close to a circle", "kappa <= 1.05", True),
    ("zhou-sec3c-reconfiguration", sec3c(1.46 - 0.06 * 1.2), "more significant", "ratio > 1.5", False),
    ("zhou-sec3e-isotropy-traded", sec3e(0.0066, 1.03), "strict isotropy", "kappa > 1.05", False),
    ("zhou-sec3e-isotropy-traded", sec3e(0.0046 * 1.05, 1.35), "higher stiffness", "at least 10% higher", False),
    ("zhou-sec5-redundancy-wider", sec5(0.0062), "wider range", "> 1.1 x", False),
    ("zhou-sec5-redundancy-wider", sec5(0.0059 * 1.005), "wider range", "> 1 x", True),
    ("zhou-sec3d-directional", MAP_OK, "axis-error tolerance", "0.01 deg", False),
    ("zhou-sec3d-directional", one_pair(0.5, 1.3), "axis-error tolerance", "1 deg", True),
    ("zhou-sec3d-directional", one_pair(0.0, 1.03), "kappa floor", "kappa >= 1.05", False),
    ("zhou-fig6-line-perpendicular", fig6(), "at the start", ">= 45 deg", False),
    ("zhou-fig6-line-perpendicular", fig6(aligned=5.0), "gets aligned", "from three quarters", True),
    ("zhou-fig6-line-perpendicular", fig6(aligned=3.0), "gets aligned", "from a quarter of the line", False),
    ("zhou-fig7-raw-jerky", [raw(8.0)], "V_max", "2 x", False),
    ("zhou-fig7-raw-jerky", [raw(4.0)], "V_max", "0.5 x the instance file's", True),
    ("zhou-fig8-rate-limited", [RAW, limited(5.0, 850.0)], "smooth", "at least 10% below", False),
    ("zhou-fig8-rate-limited", [RAW, dict(limited(5.0, 300.0), metric_acceleration_limit_ratio=3.06)],
     "implementable", "also the acceleration limit (A_max, not printed)", False),
    ("zhou-sec4a-optimality-sacrificed", losses(0.03, 0.005), "loss floor", "a hundred times the bound (0.02%)", False),
    ("zhou-sec4a-optimality-sacrificed", losses(0.0015, 0.03), "loss floor", "the tolerance bound itself (0.0002%)", True),
    ("zhou-sec4a-optimality-sacrificed", losses(0.03, 0.005, raw_loss=0.0138), "local optima",
     "also above the largest loss of a raw row against the best raw row", False),
    ("zhou-sec4a-acceleration", accel(ratio=1 + 5e-7), "slack", "0", False),
    ("zhou-sec4a-acceleration", accel(ratio=1 + 5e-4), "slack", "1e-3", True),
    ("zhou-sec4a-acceleration", accel() + [planning("circle-360", "rate-limited", acceleration_limit_ratio=0.5)],
     "more smoothness", "and a lower peak acceleration than circle-360's rate-limited rows", False),
    ("zhou-sec4a-joint-filter", filtered(4.0, 0.01), "unexpected", "> 5 mm", False),
    ("zhou-sec4a-joint-filter", filtered(4.0, 0.01), "follows the path", "< 0.01 mm", False),
    ("zhou-sec4a-joint-filter", filtered(0.7, 0.01), "unexpected", "> 0.5 mm", True),
]


def _variant(key, rows, choice, alternative):
    variants = CLAIMS[key].sensitivity(pd.DataFrame(rows))
    match = [v for v in variants if choice in v.choice and v.alternative == alternative]
    assert len(match) == 1, [(v.choice, v.alternative) for v in variants]
    return match[0]


@pytest.mark.parametrize("key, rows, choice, alternative, expected", FLIPS,
                         ids=[f"{k}: {a}" for k, _, _, a, _ in FLIPS])
def test_an_alternative_flips_the_verdict_where_expected(key, rows, choice, alternative, expected):
    assert CLAIMS[key].check(pd.DataFrame(rows))[1] is (not expected)
    variant = _variant(key, rows, choice, alternative)
    assert not variant.default and variant.reproduced is expected


def test_every_claim_has_a_flip():
    assert {key for key, *_ in FLIPS} == set(CLAIMS)


def test_the_alignment_band_is_judged_only_where_the_one_degree_times_decide_it():
    good, late = fig6(aligned=1.9), fig6(aligned=4.5)
    assert _variant("zhou-fig6-line-perpendicular", good, "band", "2 deg").reproduced is True
    assert _variant("zhou-fig6-line-perpendicular", good, "band", "0.5 deg").reproduced is None
    assert _variant("zhou-fig6-line-perpendicular", late, "band", "0.5 deg").reproduced is False
    assert _variant("zhou-fig6-line-perpendicular", late, "band", "5 deg").reproduced is None


def test_a_reading_the_rows_cannot_judge_is_undecided():
    rows = [RAW, limited(5.0, 300.0)]  # no acceleration ratios
    assert _variant("zhou-fig8-rate-limited", rows, "implementable",
                    "also the acceleration limit (A_max, not printed)").reproduced is None


def test_the_map_reached_at_the_defaults_is_the_reports():
    from ocsuite.problems.cable_robot.claims import map_pairs
    from ocsuite.problems.cable_robot.report import directional_map

    rows = pd.DataFrame(one_pair(0.101, 1.3) + [pair(0, 0, 15, axis_error_deg=0.0, kappa=1.0099)])
    ours, report = map_pairs(rows), directional_map(rows)
    assert list(ours["reached"]) == list(report["reached"]) and not all(ours["reached"])


def test_a_choice_without_the_default_is_refused():
    from ocsuite.problems.cable_robot.claims import sweep, zhou_full_isotropic

    with pytest.raises(ValueError, match="must be one alternative"):
        sweep(zhou_full_isotropic, ("close", "round_kappa", [("1.05", 1.05)]))
    with pytest.raises(ValueError, match="no keyword"):
        sweep(zhou_full_isotropic, ("close", "kappa", [("1.01", 1.01)]))


def test_the_sensitivity_reaches_the_claims_tables():
    from ocsuite.benchmarks.claims import claims_tables

    claims, table = claims_tables(pd.DataFrame(fig5(1.005)))
    claims, table = claims.frame.set_index("claim"), table.frame
    assert claims.loc["zhou-fig5-full-isotropic", "reproduced"] == "yes"
    summary = claims.loc["zhou-fig5-full-isotropic", "sensitivity"]
    assert "hinges on" in summary and "'close to a circle' (kappa ceiling)" in summary and "kappa <= 1.001" in summary
    mine = table[table["claim"] == "zhou-fig5-full-isotropic"]
    assert list(mine["alternative"]) == ["kappa <= 1.001", "kappa <= 1.01", "kappa <= 1.05"]
    assert list(mine["suite default"]) == ["", "yes", ""]
