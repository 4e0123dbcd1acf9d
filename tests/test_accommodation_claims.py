"""Seed 001's claims: each rule says "yes" on rows (or a model) that satisfy it and "no" on
ones built to break it; the model-only claims break when the model function they call does."""

import math

import numpy as np
import pandas as pd
import pytest

from ocsuite.benchmarks.claims import claims_table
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


@pytest.mark.usefixtures("cold_cache")
def test_basis_count_sensitivity_follows_the_reconstruction_tolerance(monkeypatch):
    real = ac.basis_coefficients
    monkeypatch.setattr(ac, "basis_coefficients", lambda A: real(A) * (1 + 1e-10))
    assert verdict("gp-sec22-basis-count") == "no"
    assert judged("gp-sec22-basis-count", EMPTY, "reconstruction", "1e-9") == "yes"
    assert judged("gp-sec22-basis-count", EMPTY, "reconstruction", "1e-14") == "no"
    assert judged("gp-sec22-basis-count", EMPTY, "coefficient", "1e-9") == "no"


def test_the_sensitivity_table_carries_the_alternatives():
    from ocsuite.benchmarks.claims import claims_tables

    claims, table = claims_tables(pd.DataFrame([dict(EQ20, metric_dominance_margin=0.0612)]))
    rows = table.frame[table.frame["claim"] == "gp-eq20-implementable"]
    assert set(rows["scope"]) == {"paper"} and (rows["suite default"] == "yes").sum() == 3
    summary = claims.frame.set_index("claim").loc["gp-eq20-implementable", "sensitivity"]
    assert summary.startswith("hinges on") and "window around the printed damper 0.06" in summary and "+/-0.001" in summary
    assert "relative error" not in summary and "which answers" not in summary  # 6.5e-16: no other choice flips it
