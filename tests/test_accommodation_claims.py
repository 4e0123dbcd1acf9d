"""Goswami and Peshkin (1999), the claims: each rule says "yes" on rows (or a model) that satisfy it and "no" on
ones built to break it; the model-only claims break when the model function they call does."""

import math

import numpy as np
import pandas as pd
import pytest

from ocsuite.benchmarks.reporting.claims import claims_table
from ocsuite.problems.accommodation import claims as gp
from ocsuite.problems.accommodation import model as ac
from ocsuite.problems.accommodation import region as ar

CLAIMS = {claim.key: claim for claim in gp.INVERSE_CLAIMS + gp.REGION_CLAIMS}
EMPTY = pd.DataFrame(columns=["problem", "instance", "backend", "smoother", "success"])


def verdict(key, frame=EMPTY):
    result = CLAIMS[key].check(frame)
    return "not run" if result is None else ("yes" if result[1] else "no")


def inverse_row(instance, backend="scipy-lsq", **metrics):
    return dict(problem="inverse_accommodation", instance=instance, backend=backend, formulation="nearest",
                smoother="none", settings="high_accuracy", repeat=0, status="optimal", verified=True, success=True,
                tolerance_scale=0.1, **{f"metric_{k}": v for k, v in metrics.items()})


def region_row(instance="planar-fine", **metrics):
    base = dict(region_points=691, family_lp_mismatch=2, family_gamma_max=8.0, family_gamma_high=8.0,
                region_between_side_axes=1.0, parallelogram_mismatch=0.0029)
    return dict(problem="accommodation_region", instance=instance, backend="scipy-highs", formulation="lp",
                smoother="none", settings="default", repeat=0, status="optimal", verified=True, success=True,
                tolerance_scale=1.0, **{f"metric_{k}": v for k, v in {**base, **metrics}.items()})


# -- gp-eq20-implementable ---------------------------------------------------------------------------
def test_eq20_implementable():
    good = inverse_row("paper-eq20", relative_error=6.5e-16, dominance_margin=0.0612)
    assert verdict("gp-eq20-implementable", pd.DataFrame([good])) == "yes"
    assert verdict("gp-eq20-implementable", pd.DataFrame([dict(good, metric_relative_error=1e-3)])) == "no"
    assert verdict("gp-eq20-implementable", pd.DataFrame([dict(good, metric_dominance_margin=0.2)])) == "no"
    assert verdict("gp-eq20-implementable") == "not run"


# -- gp-sec22-basis-count (model only) -------------------------------------------------------------------
def test_basis_count_holds_on_the_model():
    value, ok = CLAIMS["gp-sec22-basis-count"].check(EMPTY)
    assert ok and "3, 6, 10, 15, 21 (n(n+1)/2" in value


def test_random_dominant_matrices_are_generic_and_dominant():
    for n in range(2, 7):
        for A in gp.random_dominant(n, 20, seed=n):
            assert ac.is_dominant(A) and np.all(ac.dominance_margins(A) > 0)
            assert np.all(A[~np.eye(n, dtype=bool)] != 0)


@pytest.fixture
def cold_cache(monkeypatch, tmp_path):
    """The model-only verdicts are cached on disk by their inputs, which a patched model
    function does not change: an empty cache makes the rule call it."""
    monkeypatch.setenv("OCSUITE_CACHE_DIR", str(tmp_path))


@pytest.mark.usefixtures("cold_cache")
def test_basis_count_fails_with_one_basis_matrix_too_many(monkeypatch):
    real = ac.basis_coefficients

    def one_more(A):  # move weight from a_1 and a_2 onto both arms of pair (1, 2): still A, one more non-zero
        alpha = real(A).copy()
        shift = 0.25 * min(alpha[0], alpha[1])
        alpha[[0, 1]] -= 2.0 * shift
        alpha[[A.shape[0], A.shape[0] + 1]] += shift
        return alpha

    A = gp.random_dominant(3, 1, seed=0)[0]
    assert np.allclose(np.tensordot(one_more(A), ac.dominant_basis(3), axes=1), A, atol=1e-12)
    assert np.count_nonzero(one_more(A) > 1e-12) == 7
    monkeypatch.setattr(ac, "basis_coefficients", one_more)
    assert verdict("gp-sec22-basis-count") == "no"


@pytest.mark.usefixtures("cold_cache")
@pytest.mark.parametrize("damage", [lambda a: a * (1 + 1e-9), lambda a: np.where(a == a.max(), -a, a)])
def test_basis_count_fails_when_the_coefficients_do_not_rebuild_A(monkeypatch, damage):
    real = ac.basis_coefficients
    monkeypatch.setattr(ac, "basis_coefficients", lambda A: damage(real(A)))
    assert verdict("gp-sec22-basis-count") == "no"


# -- gp-sec5-range-limited ---------------------------------------------------------------------------------
LIMITS = {"paper-eq20-range-limited": (2.0, 0.4047), "paper-eq20-range-limited-outside": (6.35, 5.208e-4),
          "paper-eq20-range-limited-inside": (6.36, 6.5e-16)}
LARGEST_DAMPER = 6.357691


def range_rows(**changes):
    rows = []
    for name, (a_max, error) in LIMITS.items():
        s = a_max / LARGEST_DAMPER
        row = inverse_row(name, relative_error=error, damper_max=min(a_max, LARGEST_DAMPER), damper_upper_bound=a_max,
                          scale_limit=s, scale_limit_closed_form=s)
        rows.append(dict(row, **changes.get(name, {})))
    return pd.DataFrame(rows)


def test_range_limited_follows_its_rule():
    assert verdict("gp-sec5-range-limited", range_rows()) == "yes"
    s = 6.35 / LARGEST_DAMPER
    for name, change in [
        ("paper-eq20-range-limited-outside", {"metric_scale_limit": s * (1 + 1e-5)}),  # LP off the closed form
        ("paper-eq20-range-limited-inside", {"metric_relative_error": 1e-4}),  # below the limit, a residual
        ("paper-eq20-range-limited-outside", {"metric_relative_error": 1e-8}),  # above the limit, none
        ("paper-eq20-range-limited", {"metric_damper_max": 2.0004}),  # a damper over its bound
    ]:
        assert verdict("gp-sec5-range-limited", range_rows(**{name: change})) == "no", (name, change)
    # both bracketing instances on one side of the limit: the rule is not tested, so it fails
    inside = 6.36 / LARGEST_DAMPER
    same_side = {"paper-eq20-range-limited-outside": {"metric_scale_limit": inside, "metric_scale_limit_closed_form": inside,
                                                     "metric_relative_error": 1e-15},
                 "paper-eq20-range-limited": {"metric_scale_limit": inside, "metric_scale_limit_closed_form": inside,
                                              "metric_relative_error": 1e-15}}
    assert verdict("gp-sec5-range-limited", range_rows(**same_side)) == "no"
    assert verdict("gp-sec5-range-limited", range_rows()[:2]) == "not run"
    # a row whose LP measured no limit counts against the rule, not for it
    unmeasured = dict(range_rows().iloc[0], backend="osqp", metric_scale_limit=math.nan)
    assert verdict("gp-sec5-range-limited", pd.concat([range_rows(), pd.DataFrame([unmeasured])])) == "no"


def test_range_limited_counts_only_answers_within_the_instance_tolerances():
    loose = dict(range_rows().iloc[0], settings="default", tolerance_scale=1e4, metric_damper_max=2.0004)
    assert verdict("gp-sec5-range-limited", pd.concat([range_rows(), pd.DataFrame([loose])])) == "yes"
    assert verdict("gp-sec5-range-limited", pd.concat([range_rows(), pd.DataFrame([dict(loose, tolerance_scale=1.0)])])) == "no"


def test_range_limited_scale_is_exact_only_where_an_arm_is_the_largest_damper():
    A = ac.inverse_accommodation(np.diag([3.0, 1.0, 6.0]), ac.planar_wrist_jacobian(0.1, 0.6))
    assert ac.range_limited_scale(A, 2.0) == pytest.approx(2.0 / 6.357691, rel=1e-6)
    assert math.isnan(ac.range_limited_scale(np.array([[1.0, 0.9, 0.0], [0.9, 1.0, 0.9], [0.0, 0.9, 1.0]]), 1.0))
    # a single damper of eq. 2 the largest (a_1 = 3): a quarter moved onto both arms of the pair
    # builds the same matrix with every damper <= 2.5, so the closed form is only a lower bound
    A = np.array([[4.0, 1.0], [1.0, 2.0]])
    assert ac.range_limited_scale(A, 3.0) == pytest.approx(1.0)
    alpha = np.array([2.5, 0.5, 1.25, 0.25])
    assert np.allclose(np.tensordot(alpha, ac.dominant_basis(2), axes=1), A)
    assert max(float(np.max(d)) for d in ac.network_dampers(alpha, 2)) == pytest.approx(2.5)


# -- gp-sec41-area-ratio (model only) ----------------------------------------------------------------------
def sampler(result):
    def sample(n, samples, seed=0):
        assert n == 2 and samples > 0 and seed >= 0
        return result
    return sample


def test_area_ratio_follows_the_sample(monkeypatch):
    assert verdict("gp-sec41-area-ratio") == "yes"
    monkeypatch.setattr(ac, "dominant_fraction_sample", sampler((0.6, 0.595, 0.605)))  # an interval missing 2/pi
    assert verdict("gp-sec41-area-ratio") == "no"
    monkeypatch.setattr(ac, "dominant_fraction_sample", sampler((2 / math.pi, 0.63, 0.64)))
    assert verdict("gp-sec41-area-ratio") == "yes"


# -- gp-fig10-parallelogram ------------------------------------------------------------------------------------
def test_parallelogram_follows_its_rule():
    assert verdict("gp-fig10-parallelogram", pd.DataFrame([region_row()])) == "yes"
    assert verdict("gp-fig10-parallelogram", pd.DataFrame([region_row(parallelogram_mismatch=0.02)])) == "no"
    assert verdict("gp-fig10-parallelogram", pd.DataFrame([region_row(region_between_side_axes=0.98)])) == "no"
    # planar-fine is the one judged when both grids ran
    both = pd.DataFrame([region_row("planar-coarse", parallelogram_mismatch=0.5), region_row()])
    assert verdict("gp-fig10-parallelogram", both) == "yes"


def test_parallelogram_lines_come_from_the_geometry_not_the_region():
    width, low, high = ar.paper_parallelogram()
    q = math.sin(math.radians(60))
    assert (width, low, high) == pytest.approx((q, -q, q), abs=1e-12)
    X, Y = np.meshgrid(np.linspace(-2.0, 2.0, 121), np.linspace(-2.5, 1.5, 121))
    s_side, s_middle, _ = ar.band_coordinates(X, Y)
    band = (s_side > 0) & (s_side < width)
    exact = ar.compare_with_paper(X, Y, band & (np.abs(s_middle) < q))
    assert exact["parallelogram_mismatch"] < 0.005  # grid points on its edges only
    # a region of the same shape but narrower across the middle axis is not Fig. 10's parallelogram
    narrow = ar.compare_with_paper(X, Y, band & (np.abs(s_middle) < 0.75 * q))
    assert narrow["region_between_side_axes"] == 1.0 and narrow["parallelogram_mismatch"] > 0.2
    assert verdict("gp-fig10-parallelogram", pd.DataFrame([region_row(**narrow)])) == "no"


# -- gp-eq19-family ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("metrics, expected", [
    ({}, "yes"),
    ({"family_gamma_max": 8.0009}, "yes"),
    ({"family_gamma_max": 8.5}, "no"),  # 8 is not the sharp end of the range
    ({"family_gamma_max": 7.9}, "no"),  # some region point is lost before gamma = 8
    ({"family_lp_mismatch": 10, "region_points": 100}, "no"),
])
def test_eq19_family_follows_its_rule(metrics, expected):
    assert verdict("gp-eq19-family", pd.DataFrame([region_row(**metrics)])) == expected


def test_family_gamma_max_is_the_sharp_end_of_each_points_range():
    rng = np.random.default_rng(5)
    tx, ty = rng.uniform(-1.0, 0.5, 400), rng.uniform(-1.8, 0.8, 400)
    gamma = ar.family_gamma_max(tx, ty)
    assert np.any(gamma == 0) and np.any(np.isfinite(gamma) & (gamma > 0))
    for k in np.flatnonzero(np.isfinite(gamma) & (gamma > 0))[:40]:
        below = ar.family_region(tx[k:k + 1], ty[k:k + 1], gamma_range=(1e-6, gamma[k] * (1 - 1e-9)))[0]
        above = ar.family_region(tx[k:k + 1], ty[k:k + 1], gamma_range=(1e-6, gamma[k] * (1 + 1e-6)))[0]
        assert below and not above
    # eq. 20's point: dominant up to gamma = 10.96 (inverse_accommodation.toml's eq19-gamma-12)
    assert ar.family_gamma_max(np.array(0.1), np.array(0.6)) == pytest.approx(10.96, abs=0.01)


@pytest.mark.slow
def test_the_claims_table_carries_the_verdicts():
    frame = pd.concat([range_rows(), pd.DataFrame([region_row(family_gamma_max=8.5)])])
    table = claims_table(frame).frame.set_index("claim")["reproduced"]
    assert table["gp-sec5-range-limited"] == "yes" and table["gp-eq19-family"] == "no"
    assert table["gp-fig10-parallelogram"] == "yes" and table["gp-eq20-implementable"] == "not run"


# -- scopes (claims.py's module docstring: every claim asks the paper's sentence on the paper's case) --
def test_every_claim_is_scoped_and_has_a_sensitivity_hook():
    assert {key: claim.scope for key, claim in CLAIMS.items()} == {
        "gp-eq20-implementable": "paper",   # eq. 20's own target and point
        "gp-sec22-basis-count": "paper",    # Sec. 2.2 states it "for any given n x n matrix": draws of that sentence
        "gp-sec5-range-limited": "paper",   # Sec. 5's sentence on eq. 20's network (Fig. 11)
        "gp-sec41-area-ratio": "paper",     # the plane a + c = sqrt(2) of Sec. 4.1
        "gp-fig10-parallelogram": "paper",  # Fig. 10's nominal wrist
        "gp-eq19-family": "paper",          # eq. 19 on the same wrist
    }
    assert all(claim.sensitivity is not None for claim in CLAIMS.values())


# -- every threshold: a frame just inside it says "yes", one just outside "no" -------------------------
EQ20 = inverse_row("paper-eq20", relative_error=6.5e-16, dominance_margin=0.0612)


@pytest.mark.parametrize("metrics, expected", [
    ({"relative_error": 0.97e-6}, "yes"), ({"relative_error": 1.03e-6}, "no"),  # eq. 20 exact: 1e-6
    ({"dominance_margin": 0.06 + 0.0148}, "yes"), ({"dominance_margin": 0.06 + 0.0152}, "no"),  # 0.06 +/- 0.015
    ({"dominance_margin": 0.06 - 0.0148}, "yes"), ({"dominance_margin": 0.06 - 0.0152}, "no"),
])
def test_eq20_thresholds(metrics, expected):
    row = dict(EQ20, **{f"metric_{k}": v for k, v in metrics.items()})
    assert verdict("gp-eq20-implementable", pd.DataFrame([row])) == expected


def test_eq20_judges_the_best_answer():
    worse = dict(EQ20, backend="osqp", metric_relative_error=1e-3, metric_dominance_margin=0.2)
    assert verdict("gp-eq20-implementable", pd.DataFrame([EQ20, worse])) == "yes"
    assert verdict("gp-eq20-implementable", pd.DataFrame([worse])) == "no"


def range_verdict(name, **metrics):
    return verdict("gp-sec5-range-limited", range_rows(**{name: {f"metric_{k}": v for k, v in metrics.items()}}))


@pytest.mark.parametrize("name, metrics, expected", [
    # below the limit: relative error <= 1e-6
    ("paper-eq20-range-limited-inside", {"relative_error": 0.97e-6}, "yes"),
    ("paper-eq20-range-limited-inside", {"relative_error": 1.03e-6}, "no"),
    # above it: relative error >= 1e-5
    ("paper-eq20-range-limited-outside", {"relative_error": 1.03e-5}, "yes"),
    ("paper-eq20-range-limited-outside", {"relative_error": 0.97e-5}, "no"),
    # the LP's s within 1e-6 (relative) of the closed form
    ("paper-eq20-range-limited-outside", {"scale_limit": 6.35 / LARGEST_DAMPER * (1 + 0.97e-6)}, "yes"),
    ("paper-eq20-range-limited-outside", {"scale_limit": 6.35 / LARGEST_DAMPER * (1 + 1.03e-6)}, "no"),
    ("paper-eq20-range-limited-outside", {"scale_limit": 6.35 / LARGEST_DAMPER * (1 - 1.03e-6)}, "no"),
    # every damper within 1e-6 max(1, a_max) of its bound
    ("paper-eq20-range-limited", {"damper_max": 2.0 * (1 + 0.97e-6)}, "yes"),
    ("paper-eq20-range-limited", {"damper_max": 2.0 * (1 + 1.03e-6)}, "no"),
])
def test_range_limited_thresholds(name, metrics, expected):
    assert range_verdict(name, **metrics) == expected


@pytest.mark.parametrize("metrics, expected", [
    ({"region_between_side_axes": 0.9903}, "yes"), ({"region_between_side_axes": 0.9897}, "no"),  # 99% (1% off by 3%)
    ({"parallelogram_mismatch": 0.0097}, "yes"), ({"parallelogram_mismatch": 0.0103}, "no"),  # 1%
])
def test_parallelogram_thresholds(metrics, expected):
    assert verdict("gp-fig10-parallelogram", pd.DataFrame([region_row(**metrics)])) == expected


@pytest.mark.parametrize("metrics, expected", [
    ({"family_gamma_max": 8 + 0.97e-3}, "yes"), ({"family_gamma_max": 8 + 1.03e-3}, "no"),  # 8 +/- 1e-3
    ({"family_gamma_max": 8 - 0.97e-3}, "yes"), ({"family_gamma_max": 8 - 1.03e-3}, "no"),
    ({"family_lp_mismatch": 97, "region_points": 10000}, "yes"),  # 1% of the region's points
    ({"family_lp_mismatch": 103, "region_points": 10000}, "no"),
])
def test_eq19_thresholds(metrics, expected):
    assert verdict("gp-eq19-family", pd.DataFrame([region_row(**metrics)])) == expected


def interval_missing_by(share, half=1.5e-3):
    """A sampler result whose 95% interval (half-width ``half``) ends ``share`` half-widths
    short of 2/pi (negative: past it)."""
    estimate = 2 / math.pi - (1 + share) * half
    return estimate, estimate - half, estimate + half


@pytest.mark.parametrize("share, expected", [(0.03, "no"), (-0.03, "yes")])
def test_area_ratio_interval_edge(monkeypatch, share, expected):
    monkeypatch.setattr(ac, "dominant_fraction_sample", sampler(interval_missing_by(share)))
    assert verdict("gp-sec41-area-ratio") == expected
    low, high = interval_missing_by(share)[1:]
    monkeypatch.setattr(ac, "dominant_fraction_sample", sampler((4 / math.pi - high, 4 / math.pi - high, 4 / math.pi - low)))
    assert verdict("gp-sec41-area-ratio") == expected  # the same from above


def with_unused_arm(monkeypatch, relative):
    """basis_coefficients that put ``relative`` max |A| on the unused arm of pair (1, 2),
    the same on the used one and -2x on a_1, a_2: the same matrix, one coefficient more
    (or a negative one)."""
    real = ac.basis_coefficients

    def damaged(A):
        alpha, n = real(A).copy(), A.shape[0]
        c = relative * float(np.abs(A).max())
        alpha[[n, n + 1]] += c  # both arms of pair (1, 2): A_12 unchanged
        alpha[[0, 1]] -= 2.0 * c  # the diagonal unchanged
        return alpha

    A = gp.random_dominant(4, 1, seed=0)[0]
    assert np.allclose(np.tensordot(damaged(A), ac.dominant_basis(4), axes=1), A, rtol=0, atol=1e-13)
    monkeypatch.setattr(ac, "basis_coefficients", damaged)


@pytest.mark.usefixtures("cold_cache")
@pytest.mark.parametrize("relative, expected", [
    (0.97e-12, "yes"), (1.03e-12, "no"),  # a coefficient counts as used above 1e-12 max |A|
    (-0.97e-12, "yes"), (-1.03e-12, "no"),  # and as negative below -1e-12 max |A|
])
def test_basis_count_coefficient_threshold(monkeypatch, relative, expected):
    with_unused_arm(monkeypatch, relative)
    assert verdict("gp-sec22-basis-count") == expected


@pytest.mark.usefixtures("cold_cache")
@pytest.mark.parametrize("factor, expected", [(0.97, "yes"), (1.03, "no")])
def test_basis_count_reconstruction_threshold(monkeypatch, factor, expected):
    real = ac.basis_coefficients
    monkeypatch.setattr(ac, "basis_coefficients", lambda A: real(A) * (1 + factor * 1e-12))  # error factor x 1e-12
    assert verdict("gp-sec22-basis-count") == expected


# -- the sensitivity hooks ----------------------------------------------------------------------------
def every_row():
    return pd.concat([pd.DataFrame([EQ20]), range_rows(),
                      pd.DataFrame([region_row("planar-coarse", region_points=99, family_lp_mismatch=0,
                                               family_gamma_max=8.000061, parallelogram_mismatch=0.0),
                                    region_row()])])


def variants(key, frame=EMPTY):
    return CLAIMS[key].sensitivity(frame)


def judged(key, frame, choice, alternative):
    [v] = [v for v in variants(key, frame) if v.choice.startswith(choice) and v.alternative.startswith(alternative)]
    return "-" if v.reproduced is None else ("yes" if v.reproduced else "no")


@pytest.mark.slow
def test_each_choice_has_one_default_and_it_gives_the_claims_verdict():
    frame = every_row()
    for key in CLAIMS:
        rows = variants(key, frame)
        choices = {v.choice for v in rows}
        assert len(choices) >= 2, key
        for choice in choices:
            [default] = [v for v in rows if v.choice == choice and v.default]
            assert ("yes" if default.reproduced else "no") == verdict(key, frame), (key, choice)
            assert 2 <= sum(v.choice == choice for v in rows) <= 4 or choice == "LP grid judged", (key, choice)


def test_a_choice_without_its_default_is_refused():
    with pytest.raises(ValueError, match="default"):
        gp.sweep(gp.gp_eq20_implementable, ("x", "error_max", [("1e-8", 1e-8), ("1e-4", 1e-4)]))
    with pytest.raises(ValueError, match="no keyword"):
        gp.sweep(gp.gp_eq20_implementable, ("x", "error_limit", [("1e-6", 1e-6)]))


def test_eq20_sensitivity_flips_where_the_choice_decides():
    frame = pd.DataFrame([dict(EQ20, metric_relative_error=5e-7)])
    assert verdict("gp-eq20-implementable", frame) == "yes"
    assert judged("gp-eq20-implementable", frame, "relative error", "1e-8") == "no"
    assert judged("gp-eq20-implementable", frame, "relative error", "1e-4") == "yes"
    assert judged("gp-eq20-implementable", frame, "window", "+/-0.001") == "no"  # 0.0612 is 0.0012 from 0.06
    assert judged("gp-eq20-implementable", frame, "window", "+/-0.005") == "yes"
    worse = dict(EQ20, backend="osqp", metric_relative_error=1e-3)
    assert judged("gp-eq20-implementable", pd.DataFrame([EQ20, worse]), "which answers", "every") == "no"
    assert judged("gp-eq20-implementable", pd.DataFrame([EQ20, worse]), "which answers", "the best") == "yes"


@pytest.mark.slow
def test_range_limited_sensitivity_flips_where_the_choice_decides():
    frame = range_rows()  # a_max = 6.35: relative error 5.2e-4, a residual but a small one
    assert judged("gp-sec5-range-limited", frame, "relative error that counts as positive", "1e-3") == "no"
    assert judged("gp-sec5-range-limited", frame, "relative error that counts as positive", "1e-4") == "yes"
    assert judged("gp-sec5-range-limited", frame, "bounds judged", "a_max = 6.35, 6.36") == "yes"
    off = range_rows(**{"paper-eq20-range-limited-outside": {"metric_scale_limit": 6.35 / LARGEST_DAMPER * (1 + 1e-5)}})
    assert judged("gp-sec5-range-limited", off, "LP and closed-form", "1e-4") == "yes"
    assert judged("gp-sec5-range-limited", off, "bounds judged", "a_max = 2, 6.36") == "yes"  # 6.35 not judged
    loose = range_rows(**{"paper-eq20-range-limited-inside": {"metric_relative_error": 1e-5}})
    assert verdict("gp-sec5-range-limited", loose) == "no"
    assert judged("gp-sec5-range-limited", loose, "relative error that counts as zero", "1e-4") == "yes"


def test_region_sensitivity_judges_each_grid_the_run_has():
    both = pd.DataFrame([region_row("planar-coarse", parallelogram_mismatch=0.5), region_row()])
    grids = [v for v in variants("gp-fig10-parallelogram", both) if v.choice == "LP grid judged"]
    assert [(v.alternative, v.reproduced, v.default) for v in grids] == [
        ("planar-fine grid", True, True), ("planar-coarse grid", False, False)]
    coarse_only = pd.DataFrame([region_row("planar-coarse")])
    [grid] = [v for v in variants("gp-eq19-family", coarse_only) if v.choice == "LP grid judged"]
    assert (grid.alternative, grid.default) == ("planar-coarse grid", True)
    fine = pd.DataFrame([region_row()])  # 2 of 691 region points differ
    assert judged("gp-eq19-family", fine, "share of region points", "none") == "no"
    assert judged("gp-eq19-family", pd.DataFrame([region_row(family_gamma_max=8.005)]), "distance", "1e-2") == "yes"
    assert judged("gp-fig10-parallelogram", fine, "share of the parallelogram", "0.5%") == "yes"
    assert judged("gp-fig10-parallelogram", pd.DataFrame([region_row(region_between_side_axes=0.97)]),
                  "share of the region", "95%") == "yes"


def test_area_ratio_sensitivity_follows_the_interval_level(monkeypatch):
    monkeypatch.setattr(ac, "dominant_fraction_sample", sampler(interval_missing_by(0.03)))  # 95% misses by 3%
    assert verdict("gp-sec41-area-ratio") == "no"
    assert judged("gp-sec41-area-ratio", EMPTY, "interval level", "99%") == "yes"
    monkeypatch.setattr(ac, "dominant_fraction_sample", sampler(interval_missing_by(-0.03)))
    assert judged("gp-sec41-area-ratio", EMPTY, "interval level", "90%") == "no"
    assert judged("gp-sec41-area-ratio", EMPTY, "interval level", "95%") == "yes"


@pytest.mark.slow
@pytest.mark.usefixtures("cold_cache")
def test_basis_count_sensitivity_follows_the_reconstruction_tolerance(monkeypatch):
    real = ac.basis_coefficients
    monkeypatch.setattr(ac, "basis_coefficients", lambda A: real(A) * (1 + 1e-10))
    assert verdict("gp-sec22-basis-count") == "no"
    assert judged("gp-sec22-basis-count", EMPTY, "reconstruction", "1e-9") == "yes"
    assert judged("gp-sec22-basis-count", EMPTY, "reconstruction", "1e-14") == "no"
    assert judged("gp-sec22-basis-count", EMPTY, "coefficient", "1e-9") == "no"


def test_the_sensitivity_table_carries_the_alternatives():
    from ocsuite.benchmarks.reporting.claims import claims_tables

    claims, table = claims_tables(pd.DataFrame([dict(EQ20, metric_dominance_margin=0.0612)]))
    rows = table.frame[table.frame["claim"] == "gp-eq20-implementable"]
    assert set(rows["scope"]) == {"paper"} and (rows["suite default"] == "yes").sum() == 3
    summary = claims.frame.set_index("claim").loc["gp-eq20-implementable", "sensitivity"]
    assert summary.startswith("hinges on") and "window around the printed damper 0.06" in summary and "+/-0.001" in summary
    assert "relative error" not in summary and "which answers" not in summary  # 6.5e-16: no other choice flips it


# -- the sensitivity hook built in the test body (the module's hooks are built at import) --------------
def test_a_hook_built_here_gives_one_record_per_alternative():
    from ocsuite.claims import Sensitivity

    answers = {"none": None, "numpy": ("n", np.bool_(True)), "zero": ("z", 0), "yes": ("y", True)}

    def check(frame, positional="x", *, mode="yes", other=1.0):
        assert frame == "frame" and positional == "x" and other == 1.0
        return answers[mode]

    hook = gp.sweep(check, ("which", "mode", [(m, m) for m in answers]),
                    ("listed by the frame", "mode", lambda frame: [("a", "zero", np.bool_(frame == "frame")), ("b", "yes", 0)]))
    got = hook("frame")
    assert got == [Sensitivity("which", "none", "no rows", None), Sensitivity("which", "numpy", "n", True),
                   Sensitivity("which", "zero", "z", False), Sensitivity("which", "yes", "y", True, default=True),
                   Sensitivity("listed by the frame", "a", "z", False, default=True),
                   Sensitivity("listed by the frame", "b", "y", True)]
    assert [type(v.reproduced) for v in got] == [type(None)] + [bool] * 5
    assert [type(v.default) for v in got] == [bool] * 6
    with pytest.raises(ValueError, match="no keyword 'positional'"):
        gp.sweep(check, ("p", "positional", [("x", "x")]))
    with pytest.raises(ValueError, match=r"check: twice: the default 'yes' must be one alternative"):
        gp.sweep(check, ("twice", "mode", [("a", "yes"), ("b", "yes")]))
    gp.sweep(check, ("any list", "mode", lambda _frame: []))  # a function of the frame is not checked up front


def test_a_hook_built_here_rejudges_eq20_record_by_record():
    from ocsuite.claims import Sensitivity

    hook = gp.sweep(gp.gp_eq20_implementable, ("error", "error_max", [("a", 1e-8), ("b", 1e-6)]), gp.JUDGED)
    frame = pd.DataFrame([dict(EQ20, metric_relative_error=5e-7)])
    text = "relative error 5e-07 (scipy-lsq; at most 5e-07 over 1 successful rows); smallest damper value (eq. 2) 0.0612"
    assert hook(frame) == [Sensitivity("error", "a", text, False), Sensitivity("error", "b", text, True, default=True),
                           Sensitivity("which answers are judged", "the best answer of any backend", text, True,
                                       default=True),
                           Sensitivity("which answers are judged", "every successful answer",
                                       text + " (farthest from 0.06: 0.0612)", True)]
    assert hook(EMPTY) == [Sensitivity("error", "a", "no rows", None), Sensitivity("error", "b", "no rows", None, True),
                           Sensitivity("which answers are judged", "the best answer of any backend", "no rows", None, True),
                           Sensitivity("which answers are judged", "every successful answer", "no rows", None)]


def test_a_hook_built_here_lists_the_grids_of_the_frame():
    from ocsuite.claims import Sensitivity

    hook = gp.sweep(gp.gp_parallelogram, gp.GRID)
    both = pd.DataFrame([region_row("planar-coarse", parallelogram_mismatch=0.5), region_row()])
    fine = "planar-fine: 100.0% of the region between the side axes; 0.29% of the parallelogram mismatched"
    coarse = "planar-coarse: 100.0% of the region between the side axes; 50.00% of the parallelogram mismatched"
    assert hook(both) == [Sensitivity("LP grid judged", "planar-fine grid", fine, True, default=True),
                          Sensitivity("LP grid judged", "planar-coarse grid", coarse, False)]


def _hook_choices(hook):
    """The (choice, keyword, alternatives) a module-level hook was built with (its closure)."""
    return dict(zip(hook.__code__.co_freevars, (cell.cell_contents for cell in hook.__closure__)))["choices"]


@pytest.mark.parametrize("key", ["gp-eq20-implementable", "gp-sec5-range-limited", "gp-fig10-parallelogram",
                                 "gp-eq19-family"])
def test_every_claims_hook_rebuilt_here_gives_the_same_records(key):
    import inspect

    from ocsuite.claims import Sensitivity

    claim, frame = CLAIMS[key], every_row()
    choices = _hook_choices(claim.sensitivity)
    defaults = {n: p.default for n, p in inspect.signature(claim.check).parameters.items() if p.kind is p.KEYWORD_ONLY}
    expected = []
    for choice, keyword, alternatives in choices:
        listed = alternatives(frame) if callable(alternatives) else [(l, v, v == defaults[keyword]) for l, v in alternatives]
        for label, value, is_default in listed:
            result = claim.check(frame, **{keyword: value})
            expected.append(Sensitivity(choice, label, "no rows" if result is None else result[0],
                                        None if result is None else bool(result[1]), default=bool(is_default)))
    assert gp.sweep(claim.check, *choices)(frame) == expected == claim.sensitivity(frame)


# -- exactly at every threshold (values exact in binary floating point): the side the rule states -------
def test_eq20_at_its_thresholds():
    check = gp.gp_eq20_implementable
    for metrics, expected in [({"relative_error": 1e-6}, True),  # at most 1e-6
                              ({"dominance_margin": 0.075}, True), ({"dominance_margin": 0.045}, True)]:  # 0.06 +/- 0.015
        row = dict(EQ20, **{f"metric_{k}": v for k, v in metrics.items()})
        assert abs(row["metric_dominance_margin"] - 0.06) <= 0.015
        assert check(pd.DataFrame([row]))[1] is expected, metrics
    assert check(pd.DataFrame([dict(EQ20, metric_dominance_margin=0.1225)]), damper_window=0.0625)[1] is True
    assert check(pd.DataFrame([dict(EQ20, metric_relative_error=0.25)]), error_max=0.25)[1] is True
    assert check(pd.DataFrame([dict(EQ20, metric_relative_error=0.25)]), error_max=0.125)[1] is False


def test_eq20_judges_every_answer_when_asked():
    worse = dict(EQ20, backend="osqp", metric_relative_error=1e-7, metric_dominance_margin=0.2)
    frame = pd.DataFrame([EQ20, worse])
    assert gp.gp_eq20_implementable(frame)[1] is True
    assert gp.gp_eq20_implementable(frame, judged="every") == (
        "relative error 6.5e-16 (scipy-lsq; at most 1e-07 over 2 successful rows); smallest damper value (eq. 2) 0.0612 "
        "(farthest from 0.06: 0.2)", False)
    # the best answer is the one of smallest relative error, whatever its order
    best_last = pd.DataFrame([dict(EQ20, backend="osqp", metric_relative_error=1e-3, metric_dominance_margin=0.2), EQ20])
    assert gp.gp_eq20_implementable(best_last) == (
        "relative error 6.5e-16 (scipy-lsq; at most 0.001 over 2 successful rows); smallest damper value (eq. 2) 0.0612",
        True)
    with pytest.raises(ValueError, match="judged: expected 'best' or 'every', got 'all'"):
        gp.gp_eq20_implementable(frame, judged="all")


def test_range_limited_at_its_thresholds():
    check = gp.gp_range_limited
    inside, outside, low = "paper-eq20-range-limited-inside", "paper-eq20-range-limited-outside", "paper-eq20-range-limited"
    assert check(range_rows(**{inside: {"metric_relative_error": 1e-6}}))[1] is True  # zero: at most 1e-6
    assert check(range_rows(**{outside: {"metric_relative_error": 1e-5}}))[1] is True  # positive: at least 1e-5
    assert check(range_rows(**{inside: {"metric_relative_error": 0.25}}), inside_error_max=0.25)[1] is True
    assert check(range_rows(**{outside: {"metric_relative_error": 0.25}}), outside_error_min=0.25)[1] is True
    assert check(range_rows(**{outside: {"metric_relative_error": 0.25}}), outside_error_min=0.5)[1] is False
    # the LP's s within closed_form_rtol of the closed form, inclusive
    closed = 6.35 / LARGEST_DAMPER
    s = closed * (1 + 1e-6)
    apart = abs(s / closed - 1.0)
    off = range_rows(**{outside: {"metric_scale_limit": s}})
    assert check(off, closed_form_rtol=apart)[1] is True and check(off, closed_form_rtol=apart / 2)[1] is False
    # every damper within bound_rtol max(1, a_max) of its bound, inclusive (a_max = 2; and 1 for a_max below 1)
    assert check(range_rows(**{low: {"metric_damper_max": 2.0 + 1e-6 * 2.0}}))[1] is True
    assert check(range_rows(**{low: {"metric_damper_max": 2.5}}), bound_rtol=0.25)[1] is True
    assert check(range_rows(**{low: {"metric_damper_max": 2.5}}), bound_rtol=0.125)[1] is False
    small = {"metric_damper_upper_bound": 0.5, "metric_damper_max": 0.75}
    assert check(range_rows(**{low: small}), bound_rtol=0.25)[1] is True  # 0.5 + 0.25 x 1
    assert check(range_rows(**{low: small}), bound_rtol=0.125)[1] is False


def test_range_limited_a_closed_form_scale_of_exactly_one_is_above_the_limit():
    check = gp.gp_range_limited
    low, inside = "paper-eq20-range-limited", "paper-eq20-range-limited-inside"
    at_one = {"metric_scale_limit": 1.0, "metric_scale_limit_closed_form": 1.0}
    below = {"metric_scale_limit": 1.5, "metric_scale_limit_closed_form": 1.5, "metric_relative_error": 0.0}
    # s = 1 is not "below the limit" (s > 1): its answer must leave a residual
    assert check(range_rows(**{low: below, inside: dict(at_one, metric_relative_error=1e-3)}))[1] is True
    assert check(range_rows(**{low: below, inside: dict(at_one, metric_relative_error=0.0)}))[1] is False


def test_range_limited_text_for_the_best_and_for_every_answer():
    second = {"paper-eq20-range-limited": 0.5, "paper-eq20-range-limited-outside": 1e-3,
              "paper-eq20-range-limited-inside": 1e-9}
    frame = pd.concat([range_rows(), range_rows(**{n: {"backend": "osqp", "metric_relative_error": e}
                                                   for n, e in second.items()})], ignore_index=True)
    head = "a_max 2: s = 0.3145796 (closed form 0.3145796), {} relative error 0.4047; " \
           "a_max 6.35: s = 0.9987903 (closed form 0.9987903), {} relative error 0.0005208; " \
           "a_max 6.36: s = 1.000363 (closed form 1.000363), {} relative error {}; LP and closed form at most 0 apart " \
           "(relative)"
    assert gp.gp_range_limited(frame) == (head.format("best", "best", "best", "6.5e-16"), True)
    # every answer: the largest error where none may be, the smallest where one must be
    assert gp.gp_range_limited(frame, judged="every") == (head.format("worst", "worst", "worst", "1e-09"), True)
    off = range_rows(**{"paper-eq20-range-limited-outside": {"metric_scale_limit": 6.35 / LARGEST_DAMPER * 1.5}})
    assert gp.gp_range_limited(off)[0].endswith("LP and closed form at most 0.5 apart (relative)")
    assert gp.gp_range_limited(frame, bounds=("paper-eq20-range-limited",)) == (
        "a_max 2: s = 0.3145796 (closed form 0.3145796), best relative error 0.4047; LP and closed form at most 0 apart "
        "(relative)", False)  # one side only


@pytest.mark.parametrize("metrics, expected", [
    ({"region_between_side_axes": 0.99}, True), ({"parallelogram_mismatch": 0.01}, True)])
def test_parallelogram_at_its_thresholds(metrics, expected):
    assert gp.gp_parallelogram(pd.DataFrame([region_row(**metrics)]))[1] is expected


def test_parallelogram_thresholds_by_keyword():
    check = gp.gp_parallelogram
    assert check(pd.DataFrame([region_row(region_between_side_axes=0.75)]), between_min=0.75)[1] is True
    assert check(pd.DataFrame([region_row(region_between_side_axes=0.75)]), between_min=0.875)[1] is False
    assert check(pd.DataFrame([region_row(parallelogram_mismatch=0.25)]), mismatch_max=0.25)[1] is True
    assert check(pd.DataFrame([region_row(parallelogram_mismatch=0.25)]), mismatch_max=0.125)[1] is False


def test_eq19_at_its_thresholds():
    check = gp.gp_eq19_family
    assert 1 / 100 == 0.01
    assert check(pd.DataFrame([region_row(family_lp_mismatch=1, region_points=100)]))[1] is True  # at most 1%
    assert check(pd.DataFrame([region_row(family_lp_mismatch=1, region_points=4)]), mismatch_max=0.25)[1] is True
    assert check(pd.DataFrame([region_row(family_lp_mismatch=1, region_points=4)]), mismatch_max=0.125)[1] is False
    for gamma in (8 + 2 ** -10, 8 - 2 ** -10):  # within gamma_tol of 8, inclusive, on either side
        assert check(pd.DataFrame([region_row(family_gamma_max=gamma)]), gamma_tol=2 ** -10)[1] is True
        assert check(pd.DataFrame([region_row(family_gamma_max=gamma)]), gamma_tol=2 ** -11)[1] is False


def fake_decompositions(calls, extra=0.0, lowest=0.0, error=1e-13, counts=None):
    """basis_decompositions' result for two matrices per n (listed from n = 6 down): n(n+1)/2
    coefficients 0.5 (in the first ``counts[n]`` if given) and one coefficient ``extra`` in the second,
    ``lowest`` in the first; reconstruction errors ``error`` and 0."""
    def fake(samples, seed_offset=0):
        calls.append((samples, seed_offset))
        out = {}
        for n in range(6, 1, -1):
            ratios = np.zeros((2, n * n))
            ratios[0, :(counts or {}).get(n, n * (n + 1) // 2)] = 0.5
            ratios[1, :n * (n + 1) // 2] = 0.5
            ratios[1, -1], ratios[0, -1] = extra, lowest
            out[n] = (ratios, np.array([error, 0.0]))
        return out
    return fake


def test_basis_count_text_and_its_inputs(monkeypatch):
    calls = []
    monkeypatch.setattr(gp, "basis_decompositions", fake_decompositions(calls))
    assert gp.gp_basis_count(EMPTY) == (
        "basis matrices used for n = 2..6: 3, 6, 10, 15, 21 (n(n+1)/2 = 3, 6, 10, 15, 21) over 10 random dominant "
        "matrices; largest reconstruction error 1e-13 relative, smallest coefficient 0", True)
    gp.gp_basis_count(EMPTY, samples=7, seed_offset=3)
    assert calls == [(200, 0), (7, 3)]
    monkeypatch.setattr(gp, "basis_decompositions", fake_decompositions(calls, counts={3: 7, 5: 14}))
    value, ok = gp.gp_basis_count(EMPTY)
    assert not ok and value.startswith("basis matrices used for n = 2..6: 3, 6-7, 10, 14-15, 21 (")


@pytest.mark.parametrize("damage, expected", [
    ({"extra": 1e-12}, True), ({"extra": 2e-12}, False),  # used: above 1e-12 (relative)
    ({"lowest": -1e-12}, True), ({"lowest": -2e-12}, False),  # negative: below -1e-12
    ({"error": 1e-12}, True), ({"error": 2e-12}, False),  # rebuilt within 1e-12
])
def test_basis_count_at_its_thresholds(monkeypatch, damage, expected):
    monkeypatch.setattr(gp, "basis_decompositions", fake_decompositions([], **damage))
    assert gp.gp_basis_count(EMPTY)[1] is expected


def test_basis_count_thresholds_by_keyword(monkeypatch):
    monkeypatch.setattr(gp, "basis_decompositions", fake_decompositions([], extra=0.25, lowest=-0.25, error=0.25))
    assert gp.gp_basis_count(EMPTY, coefficient_tol=0.25, rebuild_tol=0.25)[1] is True
    assert gp.gp_basis_count(EMPTY, coefficient_tol=0.25, rebuild_tol=0.125)[1] is False
    assert gp.gp_basis_count(EMPTY, coefficient_tol=0.125, rebuild_tol=0.25)[1] is False
    assert gp.gp_basis_count(EMPTY, coefficient_tol=0.25)[0].endswith(
        "largest reconstruction error 0.25 relative, smallest coefficient -0.25")


def test_area_ratio_text_inputs_and_interval_ends(monkeypatch):
    calls = []

    def sample(n, samples, seed=0):
        calls.append((n, samples, seed))
        return 0.6, 0.6 - 1.96 * 0.01, 0.6 + 1.96 * 0.01

    monkeypatch.setattr(ac, "dominant_fraction_sample", sample)
    assert gp.gp_area_ratio(EMPTY) == ("sampled dominant share of the PSD section 0.60000, 95% interval [0.58040, 0.61960]",
                                       False)
    assert gp.gp_area_ratio(EMPTY, level=0.99) == (
        "sampled dominant share of the PSD section 0.60000, 99% interval [0.57424, 0.62576]", False)
    assert gp.gp_area_ratio(EMPTY, level=0.90)[0].endswith("90% interval [0.58355, 0.61645]")
    gp.gp_area_ratio(EMPTY, samples=123, seed=7)
    assert calls == [(2, 400_000, 2)] * 3 + [(2, 123, 7)]
    for interval in [(0.64, 2 / math.pi, 0.65), (0.63, 0.62, 2 / math.pi)]:  # 2/pi at an end counts as inside
        monkeypatch.setattr(ac, "dominant_fraction_sample", sampler(interval))
        assert gp.gp_area_ratio(EMPTY)[1] is True
    # at 95% the model's interval is taken as it is, not rebuilt from the estimate (which would round
    # this upper end, 0.0126 + (2/pi - 0.0126), to just below 2/pi)
    assert 0.0126 + (2 / math.pi - 0.0126) < 2 / math.pi
    monkeypatch.setattr(ac, "dominant_fraction_sample", sampler((0.0126, 0.01, 2 / math.pi)))
    assert gp.gp_area_ratio(EMPTY)[1] is True


# -- frames missing a metric each check needs: "not run" ------------------------------------------------
@pytest.mark.parametrize("key, frame, metric, name", [
    ("gp-eq20-implementable", pd.DataFrame([EQ20]), "relative_error", None),
    ("gp-eq20-implementable", pd.DataFrame([EQ20]), "dominance_margin", None),
    ("gp-fig10-parallelogram", pd.DataFrame([region_row()]), "region_between_side_axes", None),
    ("gp-fig10-parallelogram", pd.DataFrame([region_row()]), "parallelogram_mismatch", None),
    ("gp-eq19-family", pd.DataFrame([region_row()]), "family_lp_mismatch", None),
    ("gp-eq19-family", pd.DataFrame([region_row()]), "region_points", None),
    ("gp-eq19-family", pd.DataFrame([region_row()]), "family_gamma_max", None),
    *[("gp-sec5-range-limited", range_rows(), metric, name) for metric, name in [
        ("relative_error", "paper-eq20-range-limited"), ("damper_max", "paper-eq20-range-limited-outside"),
        ("damper_upper_bound", "paper-eq20-range-limited-inside"), ("scale_limit", "paper-eq20-range-limited"),
        ("scale_limit_closed_form", "paper-eq20-range-limited-outside")]],
])
def test_a_frame_missing_a_needed_metric_is_not_run(key, frame, metric, name):
    assert verdict(key, frame) == "yes"
    column = f"metric_{metric}"
    gone = frame.copy()
    gone[column] = gone[column].astype(float)
    gone.loc[gone["instance"] == name if name else slice(None), column] = math.nan
    assert verdict(key, gone) == "not run"
    if name is None:
        assert verdict(key, frame.drop(columns=column)) == "not run"


# -- decoy rows another filter keeps out: each would flip the verdict if it counted ---------------------
@pytest.mark.parametrize("key, frame, decoy", [
    ("gp-eq20-implementable", [EQ20], dict(EQ20, instance="paper-eq20-range-limited", metric_relative_error=0.0,
                                          metric_dominance_margin=0.5)),
    ("gp-eq20-implementable", [EQ20], dict(EQ20, problem="accommodation_region", metric_relative_error=0.0,
                                          metric_dominance_margin=0.5)),
    ("gp-eq20-implementable", [EQ20], dict(EQ20, success=False, metric_relative_error=0.0, metric_dominance_margin=0.5)),
    ("gp-fig10-parallelogram", [region_row()], region_row("planar-other", parallelogram_mismatch=0.5)),
    ("gp-fig10-parallelogram", [region_row()], dict(region_row(parallelogram_mismatch=0.5), problem="inverse_accommodation")),
    ("gp-eq19-family", [region_row()], dict(region_row(family_gamma_max=7.0), success=False)),
])
def test_rows_of_another_instance_or_problem_do_not_count(key, frame, decoy):
    assert verdict(key, pd.DataFrame(frame)) == "yes"
    assert CLAIMS[key].check(pd.DataFrame([decoy] + frame)) == CLAIMS[key].check(pd.DataFrame(frame))


def test_the_region_rows_of_any_smoother_count_and_the_fine_grid_first():
    smoothed = region_row(smoother="whatever")
    assert verdict("gp-eq19-family", pd.DataFrame([smoothed])) == "yes"
    assert gp.gp_eq19_family(pd.DataFrame([smoothed]))[0].startswith("planar-fine: ")
    both = pd.DataFrame([region_row("planar-coarse", family_gamma_max=7.0), region_row()])
    assert verdict("gp-eq19-family", both) == "yes"
    assert gp.gp_eq19_family(both, grid="planar-coarse")[1] is False
    assert gp.gp_parallelogram(both, grid="planar-coarse")[0].startswith("planar-coarse: ")
    assert gp.gp_eq19_family(both, grid="planar-none") is None


def test_range_limited_reads_each_instance_by_name():
    frame = range_rows()
    decoy = dict(frame.iloc[2], instance="paper-eq20-range-limited-inside-2", metric_relative_error=0.5)
    assert gp.gp_range_limited(pd.concat([frame, pd.DataFrame([decoy])], ignore_index=True)) == gp.gp_range_limited(frame)


# -- the suite value's text, one frame per claim -------------------------------------------------------
@pytest.mark.parametrize("key, frame, text", [
    ("gp-eq20-implementable", pd.DataFrame([EQ20]),
     "relative error 6.5e-16 (scipy-lsq; at most 6.5e-16 over 1 successful rows); smallest damper value (eq. 2) 0.0612"),
    ("gp-sec5-range-limited", range_rows(),
     "a_max 2: s = 0.3145796 (closed form 0.3145796), best relative error 0.4047; a_max 6.35: s = 0.9987903 (closed form "
     "0.9987903), best relative error 0.0005208; a_max 6.36: s = 1.000363 (closed form 1.000363), best relative error "
     "6.5e-16; LP and closed form at most 0 apart (relative)"),
    ("gp-fig10-parallelogram", pd.DataFrame([region_row()]),
     "planar-fine: 100.0% of the region between the side axes; 0.29% of the parallelogram mismatched"),
    ("gp-eq19-family", pd.DataFrame([region_row(family_gamma_max=8.0001234, family_gamma_high=12.0)]),
     "planar-fine: every region point dominant for gamma in (0, 8.00012] and no further; 2 of 691 region points differ "
     "between the eq. 19 family (gamma <= 12) and the LP region"),
])
def test_the_suite_value_text(key, frame, text):
    assert CLAIMS[key].check(frame)[0] == text


def test_the_model_only_texts_on_the_model():
    value, ok = gp.gp_basis_count(EMPTY)
    assert ok and value.startswith("basis matrices used for n = 2..6: 3, 6, 10, 15, 21 (n(n+1)/2 = 3, 6, 10, 15, 21) "
                                   "over 1000 random dominant matrices; largest reconstruction error ")
    assert value.endswith(" relative, smallest coefficient 0")


def test_random_dominant_matrices_are_seeded_symmetric_and_of_the_shape_asked():
    A = gp.random_dominant(4, 3, seed=11)
    assert A.shape == (3, 4, 4) and np.array_equal(A, A.transpose(0, 2, 1))
    assert np.array_equal(A, gp.random_dominant(4, 3, seed=11)) and not np.allclose(A, gp.random_dominant(4, 3, seed=12))
    # regression pin of the draw: the off-diagonal from the first normals, the margins the exponentials after them
    rng = np.random.default_rng(11)
    off = np.triu(rng.standard_normal((3, 4, 4)), 1)
    margins = rng.exponential(size=(3, 4))
    assert np.array_equal(A[:, 0, 1:], off[:, 0, 1:])
    assert np.allclose(ac.dominance_margins(A[0]), margins[0], rtol=1e-12, atol=1e-12)
