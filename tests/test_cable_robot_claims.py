"""Every claim of Zhou et al. has a counterexample: rows built to satisfy a claim give
"yes", rows built to violate it give "no" (small frames, no solver)."""

import math

import numpy as np

import pandas as pd
import pytest

from ocsuite.benchmarks.reporting.claims import claims_table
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


@pytest.mark.slow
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
    from ocsuite.benchmarks.reporting.claims import claims_tables

    claims, table = claims_tables(pd.DataFrame(fig5(1.005)))
    claims, table = claims.frame.set_index("claim"), table.frame
    assert claims.loc["zhou-fig5-full-isotropic", "reproduced"] == "yes"
    summary = claims.loc["zhou-fig5-full-isotropic", "sensitivity"]
    assert "hinges on" in summary and "'close to a circle' (kappa ceiling)" in summary and "kappa <= 1.001" in summary
    mine = table[table["claim"] == "zhou-fig5-full-isotropic"]
    assert list(mine["alternative"]) == ["kappa <= 1.001", "kappa <= 1.01", "kappa <= 1.05"]
    assert list(mine["suite default"]) == ["", "yes", ""]


# -- the sensitivity hook built in the test body (the module's hooks are built at import) --------------
def test_a_hook_built_here_rejudges_the_frame_record_by_record():
    from ocsuite.claims import Sensitivity
    from ocsuite.problems.cable_robot.claims import sweep, zhou_full_isotropic

    hook = sweep(zhou_full_isotropic, ("ceiling", "round_kappa", [("a", 1.001), ("b", 1.01), ("c", 1.05)]))
    text = "kappa 1.005000 (median over 1 rows 1.005000)"
    assert hook(pd.DataFrame(fig5(1.005))) == [Sensitivity("ceiling", "a", text, False),
                                               Sensitivity("ceiling", "b", text, True, default=True),
                                               Sensitivity("ceiling", "c", text, True)]
    assert hook(pd.DataFrame(fig4(1.4))) == [Sensitivity("ceiling", "a", "no rows", None),
                                             Sensitivity("ceiling", "b", "no rows", None, default=True),
                                             Sensitivity("ceiling", "c", "no rows", None)]


def test_a_hook_passes_undecided_on_and_makes_every_other_verdict_a_bool():
    from ocsuite.claims import Sensitivity
    from ocsuite.problems.cable_robot.claims import sweep

    answers = {"none": None, "undecided": ("u", None), "numpy": ("n", np.bool_(True)), "zero": ("z", 0),
               "yes": ("y", True)}

    def check(frame, positional="x", *, mode="yes"):
        assert frame == "frame" and positional == "x"
        return answers[mode]

    hook = sweep(check, ("which", "mode", [(m, m) for m in answers]))
    got = hook("frame")
    assert got == [Sensitivity("which", "none", "no rows", None), Sensitivity("which", "undecided", "u", None),
                   Sensitivity("which", "numpy", "n", True), Sensitivity("which", "zero", "z", False),
                   Sensitivity("which", "yes", "y", True, default=True)]
    assert [type(v.reproduced) for v in got] == [type(None), type(None), bool, bool, bool]
    assert [type(v.default) for v in got] == [bool] * 5
    # only keyword-only parameters are choices; the default exactly once
    with pytest.raises(ValueError, match="no keyword 'positional'"):
        sweep(check, ("p", "positional", [("x", "x")]))
    with pytest.raises(ValueError, match=r"check: twice: the default 'yes' must be one alternative"):
        sweep(check, ("twice", "mode", [("a", "yes"), ("b", "yes")]))


def _hook_choices(hook):
    """The (choice, keyword, alternatives) a module-level hook was built with (its closure)."""
    return dict(zip(hook.__code__.co_freevars, (cell.cell_contents for cell in hook.__closure__)))["choices"]


@pytest.mark.parametrize("key", sorted(CASES))
def test_every_claims_hook_rebuilt_here_gives_one_record_per_alternative(key):
    import inspect

    from ocsuite.claims import Sensitivity
    from ocsuite.problems.cable_robot.claims import sweep

    claim = CLAIMS[key]
    choices = _hook_choices(claim.sensitivity)
    defaults = {n: p.default for n, p in inspect.signature(claim.check).parameters.items() if p.kind is p.KEYWORD_ONLY}
    for rows in CASES[key]:
        frame = pd.DataFrame(rows)
        expected = []
        for choice, keyword, alternatives in choices:
            for label, value in alternatives:
                result = claim.check(frame, **{keyword: value})
                expected.append(Sensitivity(choice, label, "no rows" if result is None else result[0],
                                            None if result is None or result[1] is None else bool(result[1]),
                                            default=value == defaults[keyword]))
        rebuilt = sweep(claim.check, *choices)(frame)
        assert rebuilt == expected == claim.sensitivity(frame)


# -- exactly at every threshold: the side the rule states (values exact in binary floating point) -------
def _verdict(check, rows, **keywords):
    result = check(pd.DataFrame(rows), **keywords)
    return "not run" if result is None else result[1]


def test_tension_rounder_at_its_thresholds():
    from ocsuite.problems.cable_robot.claims import zhou_tension_rounder as check

    assert _verdict(check, fig4(1.05)) is True  # "kappa at least 1.05"
    assert _verdict(check, fig4(1.5, initial=2.0), rounder_by=0.25) is False  # below initial x 0.75, strictly
    assert _verdict(check, fig4(1.25, initial=2.0), rounder_by=0.25) is True
    assert _verdict(check, fig4(1.5, initial=1.5)) is False  # below the initial, strictly


def test_reconfiguration_at_its_threshold():
    from ocsuite.problems.cable_robot.claims import zhou_reconfiguration_beats_tension as check

    assert _verdict(check, sec3c(1.40, tension_kappa=1.40)) is False  # reduction ratio exactly 1: not "more"
    assert _verdict(check, sec3c(1.0, tension_kappa=1.5, initial=2.0), more_by=2.0) is False  # ratio exactly 2
    assert _verdict(check, sec3c(0.99, tension_kappa=1.5, initial=2.0), more_by=2.0) is True


def test_isotropy_traded_at_its_thresholds():
    from ocsuite.problems.cable_robot.claims import zhou_isotropy_traded as check

    assert _verdict(check, sec3e(0.0046, 1.35)) is False  # eq. 10 equal to the isotropic optimum's: not higher
    assert _verdict(check, sec3e(0.5, 1.35, index_iso=0.25), higher_by=2.0) is False  # exactly 2 x
    assert _verdict(check, sec3e(0.5, 1.35, index_iso=0.25), higher_by=1.5) is True
    assert _verdict(check, sec3e(0.0066, 1.01)) is False  # kappa exactly 1.01: not above it
    assert _verdict(check, sec3e(0.0066, 1.25), not_isotropic=1.25) is False


def test_redundancy_wider_at_its_threshold():
    from ocsuite.problems.cable_robot.claims import WIDER_FACTOR, zhou_redundancy_wider as check

    assert _verdict(check, sec5(WIDER_FACTOR * 0.5, tension=0.5)) is False  # exactly the factor: not wider
    assert _verdict(check, sec5(1.0, tension=0.5), factor=2.0) is False
    assert _verdict(check, sec5(1.0, tension=0.5), factor=1.5) is True


def test_full_isotropic_at_its_threshold():
    from ocsuite.problems.cable_robot.claims import zhou_full_isotropic as check

    assert _verdict(check, fig5(1.01)) is True  # kappa at most 1.01
    assert _verdict(check, fig5(1.25), round_kappa=1.25) is True


def test_a_map_pair_at_its_thresholds_is_reached():
    from ocsuite.problems.cable_robot.claims import map_pairs, zhou_directional_map as check

    assert _verdict(check, one_pair(0.1, 1.3)) is True  # axis error at most 0.1 deg
    assert _verdict(check, one_pair(0.0, 1.01)) is True  # kappa at least 1.01
    assert _verdict(check, one_pair(0.5, 1.3), axis_error_deg=0.5) is True
    assert _verdict(check, one_pair(0.0, 1.25), min_kappa=1.2) is True  # MAP_OK's kappas: 1.3, 1.2
    assert _verdict(check, one_pair(0.5, 1.25), axis_error_deg=0.25) is False
    assert _verdict(check, one_pair(0.0, 1.25), min_kappa=1.25) is False
    # the keywords reach map_pairs in their order: axis error, then kappa (pairs sorted by y, x, u)
    frame = pd.DataFrame(one_pair(0.5, 1.25))  # axis errors 0, 0.05, 0.5 at kappa 1.3, 1.2, 1.25
    assert list(map_pairs(frame, 0.5, 1.25)["reached"]) == [True, False, True]
    assert list(map_pairs(frame, 1.25, 0.5)["reached"]) == [True, True, True]
    assert list(map_pairs(frame, 0.25, 1.2)["reached"]) == [True, True, False]


def test_line_perpendicular_at_its_thresholds():
    from ocsuite.problems.cable_robot.claims import zhou_line_perpendicular as check

    assert _verdict(check, fig6(initial=10.0)) is True  # initial axis error at least 10 deg
    assert _verdict(check, fig6(initial=45.0), misaligned_start_deg=45.0) is True
    assert _verdict(check, fig6(aligned=4.0)) is True  # aligned from half the 8 s line on, inclusive
    assert _verdict(check, fig6(aligned=2.0), aligned_by=0.25) is True
    assert _verdict(check, fig6(aligned=2.0), aligned_by=0.125) is False


def test_the_alignment_band_decides_only_on_its_side_of_one_degree():
    from ocsuite.problems.cable_robot.claims import _turned

    assert _turned(4.0, 8.0, 0.5, 1.0) is True and _turned(4.5, 8.0, 0.5, 1.0) is False
    assert _turned(math.nan, 8.0, 1.0, 1.0) is False  # never aligned
    assert _turned(4.0, 8.0, 0.5, 2.0) is True and _turned(4.5, 8.0, 0.5, 2.0) is None  # wider band
    assert _turned(4.5, 8.0, 0.5, 0.5) is False and _turned(4.0, 8.0, 0.5, 0.5) is None  # narrower band


def test_the_three_valued_and():
    from ocsuite.problems.cable_robot.claims import _all

    assert _all([True, True]) is True and _all([]) is True
    assert _all([True, None]) is None and _all([None, False]) is False and _all([False, True]) is False
    assert _all(iter([True, None, True])) is None


def test_raw_jerky_at_its_threshold():
    from ocsuite.problems.cable_robot.claims import zhou_raw_jerky as check

    assert _verdict(check, [raw(5.0)]) is False  # exactly V_max dt: not "further"
    assert _verdict(check, [raw(10.0)], v_max_scale=2.0) is False
    assert _verdict(check, [raw(10.0)], v_max_scale=1.5) is True
    assert _verdict(check, [raw(80.0), raw(4.0)]) is False  # every raw row


def test_rate_limited_at_its_thresholds():
    from ocsuite.problems.cable_robot.claims import ACCELERATION_SLACK, STEP_SLACK_MM, zhou_rate_limited as check

    assert _verdict(check, [RAW, limited(5.0 + STEP_SLACK_MM, 300.0)]) is True  # within V_max dt + slack, inclusive
    assert _verdict(check, [RAW, limited(5.0, 900.0)]) is False  # total variation equal to raw's: not below
    assert _verdict(check, [RAW, limited(5.0, 450.0)], variation_ratio=0.5) is False
    assert _verdict(check, [RAW, limited(5.0, 449.0)], variation_ratio=0.5) is True
    at = [RAW, dict(limited(5.0, 300.0), metric_acceleration_limit_ratio=1.0 + ACCELERATION_SLACK)]
    assert _verdict(check, at, within_acceleration=True) is True
    over = [RAW, dict(limited(5.0, 300.0), metric_acceleration_limit_ratio=1.0 + 2 * ACCELERATION_SLACK)]
    assert _verdict(check, over, within_acceleration=True) is False
    assert _verdict(check, [RAW, limited(5.0, 300.0), limited(6.0, 300.0)]) is False  # every rate-limited row
    # the medians: rate-limited 100, 200, 950 (median 200) against raw 100, 900, 1000 (median 900)
    medians = [limited(5.0, 100.0), limited(5.0, 200.0), limited(5.0, 950.0), RAW, raw(80.0, tv=100.0), raw(80.0, tv=1000.0)]
    assert check(pd.DataFrame(medians))[0].endswith("total variation 200 mm against 900 raw")


def test_optimality_sacrificed_at_its_thresholds():
    from ocsuite.problems.cable_robot.claims import OPTIMALITY_FLOOR_PCT, zhou_optimality_sacrificed as check

    assert _verdict(check, losses(1.5, OPTIMALITY_FLOOR_PCT)) is False  # a loss of exactly the floor: not above it
    assert _verdict(check, losses(1.5, 0.5), floor_pct=0.5) is False
    assert _verdict(check, losses(1.5, 0.5), floor_pct=0.25) is True
    # the raw spread raises the floor, never lowers it, and is itself excluded
    assert _verdict(check, losses(1.5, 0.25, raw_loss=0.25), above_raw_spread=True) is False
    assert _verdict(check, losses(1.5, 0.25, raw_loss=0.125), above_raw_spread=True) is True
    assert _verdict(check, losses(1.5, 0.0015, raw_loss=0.001), above_raw_spread=True) is False
    # an unmeasured loss is left out, not counted against the rule
    nan_row = planning("circle-360", "rate-limited", loss_vs_raw_pct=math.nan)
    assert check(pd.DataFrame(losses(1.5, 0.2) + [nan_row])) == ("loss of mean eq. 10 against raw 0.2% to 1.5% over 2 rows",
                                                                  True)


def test_acceleration_addable_at_its_thresholds():
    from ocsuite.problems.cable_robot.claims import ACCELERATION_SLACK, zhou_acceleration_addable as check

    assert _verdict(check, accel(ratio=1.0 + ACCELERATION_SLACK)) is True  # within 1 + slack, inclusive
    assert _verdict(check, accel(ratio=1.5), acceleration_slack=0.5) is True
    assert _verdict(check, accel(ratio=1.5), acceleration_slack=0.25) is False
    plain = [planning("circle-360", "rate-limited", acceleration_limit_ratio=1.0)]
    assert _verdict(check, accel(ratio=1.0) + plain, smoother_than_velocity_only=True) is False  # equal: not lower
    assert _verdict(check, accel(ratio=0.5) + plain, smoother_than_velocity_only=True) is True
    # some successful row is enough, the others may fail
    assert _verdict(check, accel(failed=2) + accel(ratio=0.5) + accel(success=False)) is True
    assert _verdict(check, accel(failed=2) + accel(ratio=2.0)) is False


def test_joint_filter_at_its_thresholds():
    from ocsuite.problems.cable_robot.claims import zhou_joint_filter_deviates as check

    assert _verdict(check, filtered(1.0, 0.01)) is False  # exactly 1 mm off: not more
    assert _verdict(check, filtered(4.0, 0.1)) is False  # exactly 0.1 mm: not less
    assert _verdict(check, filtered(2.0, 0.01), filtered_off_mm=2.0) is False
    assert _verdict(check, filtered(4.0, 0.5), retimed_on_mm=0.5) is False
    assert _verdict(check, filtered(4.0, 0.5), retimed_on_mm=0.75) is True
    # every Ruckig row off, every TOPP-RA row on
    assert _verdict(check, filtered(4.0, 0.01) + filtered(0.5, 0.01)[:1]) is False
    assert _verdict(check, filtered(4.0, 0.01) + filtered(4.0, 0.5)[1:]) is False


# -- frames missing a metric each check needs: "not run" ------------------------------------------------
def _without(rows, metric, index=None):
    """``rows`` with ``metric`` missing from row ``index`` (every row: None), as NaN."""
    return [dict(r, **{f"metric_{metric}": math.nan}) if index in (None, i) else r for i, r in enumerate(rows)]


NOT_RUN = [
    ("zhou-fig4-tension-rounder", fig4(1.40), ["kappa", "initial_kappa"]),
    ("zhou-fig5-full-isotropic", fig5(1.001), ["kappa"]),
    ("zhou-sec3c-reconfiguration", sec3c(1.0), [("kappa", 0), ("initial_kappa", 0), ("kappa", 1)]),
    ("zhou-sec3e-isotropy-traded", sec3e(0.0066, 1.35), [("max_stiffness_index", 0), ("kappa", 0),
                                                         ("max_stiffness_index", 1)]),
    ("zhou-sec5-redundancy-wider", sec5(0.0066), [("max_stiffness_index", 0), ("max_stiffness_index", 1)]),
    ("zhou-fig6-line-perpendicular", fig6(), ["mean_axis_error_deg", "initial_axis_error_deg", "aligned_from_s",
                                              "duration_s"]),
    ("zhou-fig7-raw-jerky", [RAW], ["largest_step_mm", "step_limit_mm"]),
    ("zhou-fig8-rate-limited", [RAW, limited(5.0, 300.0)], [("largest_step_mm", 1), ("total_variation_mm", 1),
                                                            ("total_variation_mm", 0)]),
    ("zhou-sec4a-optimality-sacrificed", losses(1.5, 0.2), ["loss_vs_raw_pct"]),
    ("zhou-sec4a-joint-filter", filtered(4.0, 0.01), [("path_deviation_max_mm", 0), ("path_deviation_max_mm", 1)]),
]


@pytest.mark.parametrize("key, rows, missing", NOT_RUN, ids=[k for k, _, _ in NOT_RUN])
def test_a_frame_missing_a_needed_metric_is_not_run(key, rows, missing):
    check = CLAIMS[key].check
    assert check(pd.DataFrame(rows))[1] is True
    for gone in missing:
        metric, index = gone if isinstance(gone, tuple) else (gone, None)
        assert check(pd.DataFrame(_without(rows, metric, index))) is None, gone
        dropped = pd.DataFrame(rows).drop(columns=f"metric_{metric}") if index is None or len(rows) == 1 else None
        if dropped is not None:
            assert check(dropped) is None, f"{gone}: no column"


def test_the_claims_with_only_some_rows_are_not_run():
    assert CLAIMS["zhou-sec4a-joint-filter"].check(pd.DataFrame(filtered(4.0, 0.01)[:1])) is None  # no TOPP-RA rows
    assert CLAIMS["zhou-sec4a-joint-filter"].check(pd.DataFrame(filtered(4.0, 0.01)[1:])) is None  # no Ruckig rows
    assert CLAIMS["zhou-sec3c-reconfiguration"].check(pd.DataFrame(sec3c(1.0)[:1])) is None
    assert CLAIMS["zhou-sec3c-reconfiguration"].check(pd.DataFrame(sec3c(1.0)[1:])) is None
    assert CLAIMS["zhou-sec3e-isotropy-traded"].check(pd.DataFrame(sec3e(0.0066, 1.35)[:1])) is None
    assert CLAIMS["zhou-sec5-redundancy-wider"].check(pd.DataFrame(sec5(0.0066)[1:])) is None
    assert CLAIMS["zhou-fig8-rate-limited"].check(pd.DataFrame([limited(5.0, 300.0)])) is None  # no raw rows
    assert CLAIMS["zhou-sec3d-directional"].check(pd.DataFrame(fig5(1.0))) is None  # no map rows
    assert CLAIMS["zhou-sec4a-acceleration"].check(pd.DataFrame(fig5(1.0))) is None
    # acceleration: unsuccessful rows are judged (no), rows without the metrics count as within them
    assert CLAIMS["zhou-sec4a-acceleration"].check(pd.DataFrame(accel(success=False))) == ("0 of 1 rows successful; failed "
                                                                                          "points per row 0 to 0", False)
    check = CLAIMS["zhou-sec4a-acceleration"].check
    bare = [row("slider_planning", "circle-360-accel", "rate-limited")]
    assert check(pd.DataFrame(bare)) == ("1 of 1 rows successful", True)
    assert check(pd.DataFrame([dict(bare[0], success=False)])) == ("0 of 1 rows successful", False)
    assert check(pd.DataFrame([dict(bare[0], metric_acceleration_limit_ratio=1.0)])) == ("1 of 1 rows successful", True)
    assert check(pd.DataFrame([dict(bare[0], metric_acceleration_limit_ratio=2.0)])) == ("1 of 1 rows successful", False)
    assert check(pd.DataFrame([dict(bare[0], metric_failed_points=0)]))[1] is True
    assert check(pd.DataFrame([dict(bare[0], metric_failed_points=1)]))[1] is False


def test_the_undecided_readings_say_why():
    from ocsuite.problems.cable_robot.claims import zhou_acceleration_addable, zhou_optimality_sacrificed, zhou_rate_limited

    text, ok = zhou_optimality_sacrificed(pd.DataFrame(losses(1.5, 0.2)), above_raw_spread=True)
    assert (text, ok) == ("loss of mean eq. 10 against raw 0.2% to 1.5% over 2 rows; no raw losses", None)
    assert zhou_acceleration_addable(pd.DataFrame(accel()), smoother_than_velocity_only=True) == (
        "1 of 1 rows successful; failed points per row 0 to 0; no velocity-only rows to compare", None)
    assert zhou_acceleration_addable(pd.DataFrame(accel(failed=1)), smoother_than_velocity_only=True) == (
        "1 of 1 rows successful; failed points per row 1 to 1; no velocity-only rows to compare", False)
    nan_ratio = [RAW, dict(limited(5.0, 300.0), metric_acceleration_limit_ratio=math.nan)]
    assert zhou_rate_limited(pd.DataFrame(nan_ratio), within_acceleration=True) == (
        "largest step 5 mm (limit 5); total variation 300 mm against 900 raw; no acceleration ratio", None)


# -- decoy rows another filter keeps out: each would flip the verdict if it counted ---------------------
def _decoy(rows, **changes):
    return [dict(r, **changes) for r in rows]


DECOYS = [
    # (claim, rows: verdict yes, decoy rows that would make it no)
    ("zhou-fig4-tension-rounder", fig4(1.40), _decoy(fig4(1.02), formulation="eq10")),
    ("zhou-fig4-tension-rounder", fig4(1.40), _decoy(fig4(1.02), instance="centre-isotropic-full")),
    ("zhou-fig4-tension-rounder", fig4(1.40), _decoy(fig4(1.02), problem="slider_planning")),
    ("zhou-fig4-tension-rounder", fig4(1.40), _decoy(fig4(1.02), success=False)),
    ("zhou-fig4-tension-rounder", fig4(1.40), _decoy(fig4(1.02), smoother="ruckig")),
    ("zhou-fig5-full-isotropic", fig5(1.001), _decoy(fig5(0.5), tolerance_scale=1e4)),  # its min is kappa 0.5: no
    ("zhou-sec3c-reconfiguration", sec3c(1.0), _decoy(sec3c(1.0, tension_kappa=0.5)[1:], formulation="eq10")),
    ("zhou-sec3e-isotropy-traded", sec3e(0.0066, 1.35), _decoy(sec3e(0.1, 1.001)[:1], formulation="smooth")),
    ("zhou-sec3e-isotropy-traded", sec3e(0.0066, 1.35), _decoy(sec3e(0.0066, 1.35, index_iso=0.1)[1:],
                                                               formulation="eq10")),
    ("zhou-sec5-redundancy-wider", sec5(0.0066), _decoy(sec5(0.0066, tension=0.1)[1:], formulation="smooth")),
    ("zhou-sec3d-directional", MAP_OK, [dict(pair(60, 60, 0), formulation="smooth", success=False)]),
    ("zhou-fig6-line-perpendicular", fig6(), _decoy([line("raw", math.nan)], formulation="transcription")),
    ("zhou-fig6-line-perpendicular", fig6(), _decoy([line("raw", 0.0, initial=2.0)], instance="line-other")),
    ("zhou-fig7-raw-jerky", [RAW], _decoy([raw(4.0)], formulation="rate-limited")),
    ("zhou-fig7-raw-jerky", [RAW], _decoy([raw(4.0)], instance="circle-360-accel")),
    ("zhou-fig8-rate-limited", [RAW, limited(5.0, 850.0)], _decoy([raw(80.0, tv=100.0)], formulation="transcription")),
    ("zhou-fig8-rate-limited", [RAW, limited(5.0, 300.0)], _decoy([limited(6.0, 300.0)], formulation="transcription")),
    ("zhou-sec4a-optimality-sacrificed", losses(1.5, 0.2), [planning("circle-360", "raw", loss_vs_raw_pct=-2.0)]),
    ("zhou-sec4a-optimality-sacrificed", losses(1.5, 0.2), _decoy(losses(-2.0, -2.0), instance="circle-360-accel")),
    ("zhou-sec4a-joint-filter", filtered(4.0, 0.01), _decoy(filtered(0.5, 0.01)[:1], formulation="rate-limited")),
    ("zhou-sec4a-joint-filter", filtered(4.0, 0.01), _decoy(filtered(0.5, 0.01)[:1], smoother="toppra")),
    ("zhou-sec4a-joint-filter", filtered(4.0, 0.01), _decoy(filtered(4.0, 0.5)[1:], formulation="raw")),
    ("zhou-sec4a-joint-filter", filtered(4.0, 0.01), _decoy(filtered(4.0, 0.5)[1:], smoother="ruckig")),
]


@pytest.mark.parametrize("key, rows, decoys", DECOYS, ids=[f"{k}: {i}" for i, (k, _, _) in enumerate(DECOYS)])
def test_rows_of_another_formulation_instance_or_smoother_do_not_count(key, rows, decoys):
    check = CLAIMS[key].check
    assert check(pd.DataFrame(rows))[1] is True
    assert check(pd.DataFrame(rows + decoys)) == check(pd.DataFrame(rows))


# the other way round: rows that say no, decoys that would make it yes
DECOYS_AGAINST = [
    ("zhou-fig5-full-isotropic", fig5(1.2), _decoy(fig5(1.001), formulation="eq10")),
    ("zhou-fig5-full-isotropic", fig5(1.2), _decoy(fig5(1.001), instance="centre-isotropic-tension-only")),
    ("zhou-sec3c-reconfiguration", sec3c(1.42), _decoy(sec3c(1.0)[:1], formulation="eq10")),
    ("zhou-sec5-redundancy-wider", sec5(0.0059), _decoy(sec5(0.1)[:1], formulation="smooth")),
    ("zhou-sec3d-directional", one_pair(13.6, 2.4), _decoy([pair(60, 0, 90, axis_error_deg=0.0, kappa=1.3)],
                                                           formulation="smooth")),
    ("zhou-sec4a-acceleration", accel(failed=3), _decoy(accel(), formulation="raw")),
    ("zhou-sec4a-acceleration", accel(failed=3), _decoy(accel(), instance="circle-360")),
]


@pytest.mark.parametrize("key, rows, decoys", DECOYS_AGAINST, ids=[f"{k}: {i}" for i, (k, _, _) in enumerate(DECOYS_AGAINST)])
def test_rows_of_another_formulation_or_instance_do_not_rescue_a_no(key, rows, decoys):
    check = CLAIMS[key].check
    assert check(pd.DataFrame(rows))[1] is False
    assert check(pd.DataFrame(rows + decoys))[1] is False


def test_the_velocity_only_comparison_reads_only_circle_360s_rate_limited_rows():
    from ocsuite.problems.cable_robot.claims import zhou_acceleration_addable as check

    plain = [planning("circle-360", "rate-limited", acceleration_limit_ratio=2.0)]
    rows = accel(ratio=1.0) + plain
    assert _verdict(check, rows, smoother_than_velocity_only=True) is True
    for decoy in (planning("circle-360", "raw", acceleration_limit_ratio=0.5),
                  planning("circle-360", "transcription", acceleration_limit_ratio=0.5),
                  planning("circle-360", "rate-limited", "toppra", acceleration_limit_ratio=0.5)):
        assert _verdict(check, rows + [decoy], smoother_than_velocity_only=True) is True, decoy


def test_the_raw_spread_reads_only_raw_rows():
    from ocsuite.problems.cable_robot.claims import zhou_optimality_sacrificed as check

    rows = losses(1.5, 0.2, raw_loss=0.1)
    assert _verdict(check, rows, above_raw_spread=True) is True
    decoy = planning("circle-360-accel", "raw", loss_vs_raw_pct=5.0)
    assert _verdict(check, rows + [decoy], above_raw_spread=True) is True


def test_the_tension_rounder_reads_the_best_row_and_eq8_rows_count():
    from ocsuite.problems.cable_robot.claims import zhou_tension_rounder as check

    rows = fig4(1.40) + _decoy(fig4(1.30), formulation="eq8")
    assert check(pd.DataFrame(rows)) == ("kappa 1.3 against 1.46 initially", True)
    assert check(pd.DataFrame(fig4(1.40) + _decoy(fig4(1.02), formulation="eq8")))[1] is False


def test_the_isotropy_trade_reads_the_kappa_of_the_highest_eq10_row():
    from ocsuite.problems.cable_robot.claims import zhou_isotropy_traded as check

    best_round = sec3e(0.0066, 1.005) + sec3e(0.005, 1.35)[:1]
    assert check(pd.DataFrame(best_round)) == ("eq. 10 0.0066 at kappa 1.005, against 0.0046 for the isotropic optimum",
                                               False)
    best_not_round = sec3e(0.0066, 1.35) + sec3e(0.005, 1.005)[:1]
    assert check(pd.DataFrame(best_not_round))[1] is True
    # the isotropic optimum is its largest eq. 10
    assert check(pd.DataFrame(sec3e(0.0066, 1.35) + sec3e(0.0066, 1.35, index_iso=0.007)[1:]))[1] is False


def test_the_line_reads_each_formulations_earliest_alignment():
    from ocsuite.problems.cable_robot.claims import zhou_line_perpendicular as check

    rows = fig6() + [line("rate-limited", math.nan), line("raw", 6.0, initial=40.0)]
    text, ok = check(pd.DataFrame(rows))
    assert ok is True and text.startswith("initial axis error 30 deg; rate-limited within 1 deg from 1.9 s of 8 s")
    # the smallest initial error decides "not perpendicular at the start"
    assert check(pd.DataFrame(fig6() + [line("raw", 0.0, initial=9.0)]))[1] is False


# -- the suite value's text, one frame per claim -------------------------------------------------------
TEXTS = [
    ("zhou-fig4-tension-rounder", fig4(1.40), "kappa 1.4 against 1.46 initially"),
    ("zhou-fig5-full-isotropic", fig5(1.001) + fig5(1.2) + fig5(1.3), "kappa 1.001000 (median over 3 rows 1.200000)"),
    ("zhou-sec3c-reconfiguration", sec3c(1.0, tension_kappa=1.5, initial=2.0), "kappa reduced 2 times as much"),
    ("zhou-sec3e-isotropy-traded", sec3e(0.0066, 1.35), "eq. 10 0.0066 at kappa 1.35, against 0.0046 for the isotropic optimum"),
    ("zhou-sec5-redundancy-wider", sec5(0.0066), "eq. 10 0.0066 with every slider, 0.0059 with tensions only (+11.9%)"),
    ("zhou-sec5-redundancy-wider", sec5(0.0059 * 0.5), "eq. 10 0.00295 with every slider, 0.0059 with tensions only (-50.0%)"),
    ("zhou-sec3d-directional", MAP_OK, "3 of 3 (point, u) pairs reached (100%); at the centre 2 of 2"),
    ("zhou-sec3d-directional",
     [pair(0, 0, 0, axis_error_deg=0.0, kappa=1.3), pair(0, 0, 15, axis_error_deg=5.0, kappa=1.3),
      pair(0, 0, 30, axis_error_deg=4.0, kappa=1.3), pair(60, 0, 0, axis_error_deg=3.0, kappa=1.3),
      pair(60, 0, 15, axis_error_deg=2.0, kappa=1.3), pair(0, 60, 15, success=False, axis_error_deg=0.0, kappa=1.3)],
     "1 of 6 (point, u) pairs reached (17%); at the centre 1 of 3 (not u = 15, 30 deg); worst: nan deg at u = 15, "
     "(0, 60), 5 deg at u = 15, (0, 0), 4 deg at u = 30, (0, 0)"),
    ("zhou-fig6-line-perpendicular", fig6(),
     "initial axis error 30 deg; rate-limited within 1 deg from 1.9 s of 8 s (mean axis error 0 deg); raw within 1 deg "
     "from 0 s of 8 s (mean axis error 0 deg)"),
    ("zhou-fig7-raw-jerky", [RAW, raw(60.0)],
     "largest step 60 mm (smallest over 2 rows) against the 5 mm a rate-limited step may take"),
    ("zhou-fig8-rate-limited", [RAW, limited(4.5, 300.0), limited(5.0, 310.0), limited(3.0, 320.0)],
     "largest step 5 mm (limit 5); total variation 310 mm against 900 raw"),
    ("zhou-sec4a-optimality-sacrificed", losses(1.5, 0.2), "loss of mean eq. 10 against raw 0.2% to 1.5% over 2 rows"),
    ("zhou-sec4a-acceleration", accel() + accel(failed=3) + accel(success=False),
     "2 of 3 rows successful; failed points per row 0 to 3"),
    ("zhou-sec4a-joint-filter", filtered(4.0, 0.01) + filtered(3.0, 0.02),
     "end-effector off the path by at least 3 mm with Ruckig through the raw joint waypoints; at most 0.02 mm retiming "
     "the rate-limited path with TOPP-RA"),
]


@pytest.mark.parametrize("key, rows, text", TEXTS, ids=[f"{k}: {i}" for i, (k, _, _) in enumerate(TEXTS)])
def test_the_suite_value_text(key, rows, text):
    assert CLAIMS[key].check(pd.DataFrame(rows))[0] == text


def test_every_claim_has_a_text():
    assert {key for key, _, _ in TEXTS} == set(CLAIMS)


def test_the_suite_value_text_under_the_alternatives():
    from ocsuite.problems.cable_robot.claims import (zhou_acceleration_addable, zhou_line_perpendicular,
                                                     zhou_optimality_sacrificed, zhou_rate_limited)

    assert zhou_line_perpendicular(pd.DataFrame(fig6()), band_deg=2.0)[0].endswith(
        "(mean axis error 0 deg) (a 2 deg band judged from the 1 deg times where they decide it)")
    assert zhou_line_perpendicular(pd.DataFrame(fig6()), band_deg=1.0)[0].endswith("(mean axis error 0 deg)")
    assert zhou_optimality_sacrificed(pd.DataFrame(losses(1.5, 0.2, raw_loss=0.0138)), above_raw_spread=True) == (
        "loss of mean eq. 10 against raw 0.2% to 1.5% over 2 rows; raw rows lose up to 0.0138% against the best raw row",
        True)
    rows = accel(ratio=0.5) + [planning("circle-360", "rate-limited", acceleration_limit_ratio=2.0)]
    assert zhou_acceleration_addable(pd.DataFrame(rows), smoother_than_velocity_only=True) == (
        "1 of 1 rows successful; failed points per row 0 to 0; peak acceleration 0.5 x A_max against 2 x with the "
        "velocity limit only", True)
    rows = [RAW, dict(limited(5.0, 300.0), metric_acceleration_limit_ratio=0.98),
            dict(limited(5.0, 300.0), metric_acceleration_limit_ratio=0.5)]
    assert zhou_rate_limited(pd.DataFrame(rows), within_acceleration=True) == (
        "largest step 5 mm (limit 5); total variation 300 mm against 900 raw; waypoint acceleration up to 0.98 x A_max",
        True)


def test_a_map_without_axis_errors_reaches_nothing():
    bare = [dict(pair(0, 0, 0), success=False)]
    assert CLAIMS["zhou-sec3d-directional"].check(pd.DataFrame(bare)) == (
        "0 of 1 (point, u) pairs reached (0%); at the centre 0 of 1 (not u = 0 deg); worst: nan deg at u = 0, (0, 0)",
        False)
    # a successful row without a measured axis error (and no kappa column) reaches nothing either
    unmeasured = [pair(0, 0, 0, axis_error_deg=math.nan)]
    assert CLAIMS["zhou-sec3d-directional"].check(pd.DataFrame(unmeasured)) == (
        "0 of 1 (point, u) pairs reached (0%); at the centre 0 of 1 (not u = 0 deg); worst: nan deg at u = 0, (0, 0)",
        False)


def test_the_axis_arc_is_the_complement_of_the_widest_gap():
    from ocsuite.problems.cable_robot.claims import _axis_arc

    assert _axis_arc(np.array([10.0, 20.0, 170.0])) == (170.0, 200.0)
    assert _axis_arc(np.array([200.0, 50.0, 100.0])) == (20.0, 100.0)  # 200 is 20 on the 180 deg circle
    assert _axis_arc(np.array([0.0, 90.0])) == (90.0, 180.0)  # two equal gaps: the first
    assert _axis_arc(np.array([30.0])) == (30.0, 30.0)


def test_the_tolerance_bound_recomputed_with_eq10_as_det_over_frobenius():
    """tolerance_loss_bound_pct's slider term (equilibrium_N = 0) recomputed with eq. 10 written
    as det(K)^2 / |K|_F^2 (= lam_1^2 lam_2^2 / (lam_1^2 + lam_2^2)), not from eigenvalues."""
    from ocsuite.problems.cable_robot import stiffness_shaping as ss
    from ocsuite.problems.cable_robot.claims import tolerance_loss_bound_pct
    from ocsuite.problems.cable_robot.model import CableRobot

    robot = CableRobot.from_paper()

    def eq10(l, p):
        K = robot.stiffness_batch(l, p)
        return np.linalg.det(K) ** 2 / np.sum(K * K, axis=(1, 2))

    worst, h = 0.0, 1e-5
    for angle in (math.pi, 2.0 * math.pi):
        p = 60.0 * np.array([math.cos(angle), math.sin(angle)])
        configurations, _ = ss.sampled_configurations(robot, p, step_mm=20.0)
        values = eq10(configurations, p)
        best = np.argsort(values)[-5:]
        l, value = configurations[best], values[best]
        slope = np.zeros(len(l))
        for i in range(3):
            for j in range(2):
                dl = np.zeros((3, 2))
                dl[i, j] = h
                slope += np.abs(eq10(l + dl, p) - eq10(l - dl, p)) / (2.0 * h * value)
        worst = max(worst, float((slope * 1e-5).max()))
    assert tolerance_loss_bound_pct(0.0, 1e-5, points=2, keep=5) == pytest.approx(100.0 * worst, rel=1e-6)
    # regression pins (this checkout's values) and the bound's linearity in each tolerance
    both = tolerance_loss_bound_pct(1e-5, 1e-5, points=2, keep=5)
    assert both == pytest.approx(7.786218698289471e-05, rel=1e-6)
    equilibrium = tolerance_loss_bound_pct(1e-5, 0.0, points=2, keep=5)
    assert equilibrium == pytest.approx(6.585705914699655e-05, rel=1e-6)
    assert tolerance_loss_bound_pct(2e-5, 0.0, points=2, keep=5) == pytest.approx(2.0 * equilibrium, rel=1e-12)
    assert max(equilibrium, 100.0 * worst) <= both <= equilibrium + 100.0 * worst
