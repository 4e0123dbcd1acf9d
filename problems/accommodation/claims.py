"""The claims of Goswami and Peshkin that the suite checks: the nearest implementable
accommodation and the centre-of-accommodation region.

Every claim is scoped ``paper``: each rule judges one sentence of the paper on the
paper's own case (the planar wrist of Sec. 4.2-4.3 and eq. 18, eq. 20's target at
(0.1, 0.6), eq. 19's family, the plane a + c = sqrt(2) of Sec. 4.1) or, where the
sentence is universal ("for any given n x n matrix", Sec. 2.2), on seeded draws of the
matrices it speaks of. None is an ablation, and none asks the claim over cases the paper
does not speak of.

Each check takes its thresholds (and the other choices the paper does not print) as
keyword arguments with the suite's defaults; :func:`sweep` builds the claim's
sensitivity hook by calling the same check once per alternative of each choice, the
others at their defaults (the claims' sensitivity table).
"""

from __future__ import annotations

import inspect
import math

import numpy as np

from ocsuite.claims import fmt as _g
from ocsuite.claims import has_metrics as _has
from ocsuite.claims import rows_of as _rows
from ocsuite.problems.accommodation import model
from ocsuite.claims import Claim, Sensitivity
from ocsuite.cache import cached


# -- sensitivity: one pattern for every claim -----------------------------------------------------
def sweep(check, *choices):
    """The sensitivity hook of a claim whose check is ``check(frame, **keywords)``.

    Each choice is (what the paper leaves open, the check's keyword, alternatives): a
    list of (label, value) holding the check's default exactly once, or a function of the
    frame giving (label, value, is_default) triples (alternatives that depend on the rows
    the run has, such as the region's grids). The hook judges the frame once per
    alternative, every other keyword at its default."""
    defaults = {name: p.default for name, p in inspect.signature(check).parameters.items()
                if p.kind is p.KEYWORD_ONLY}
    for choice, keyword, alternatives in choices:
        if keyword not in defaults:
            raise ValueError(f"{check.__name__}: {choice}: no keyword {keyword!r}")
        if not callable(alternatives) and sum(value == defaults[keyword] for _, value in alternatives) != 1:
            raise ValueError(f"{check.__name__}: {choice}: the default {defaults[keyword]!r} must be one alternative")

    def hook(frame) -> list[Sensitivity]:
        out = []
        for choice, keyword, alternatives in choices:
            listed = (alternatives(frame) if callable(alternatives)
                      else [(label, value, value == defaults[keyword]) for label, value in alternatives])
            for label, value, is_default in listed:
                result = check(frame, **{keyword: value})
                out.append(Sensitivity(choice, label, "no rows" if result is None else result[0],
                                       None if result is None else bool(result[1]), default=bool(is_default)))
        return out

    return hook


def _judged_rows(rows, judged):
    """The rows a rule reads: the best answer (smallest relative error) or every answer."""
    if judged == "best":
        return rows.loc[[rows["metric_relative_error"].idxmin()]]
    if judged == "every":
        return rows
    raise ValueError(f"judged: expected 'best' or 'every', got {judged!r}")


JUDGED = ("which answers are judged", "judged",
          [("the best answer of any backend", "best"), ("every successful answer", "every")])


# -- gp-eq20-implementable (Sec. 4.3, eqs. 18-20) -------------------------------------------------
EQ20_DAMPER = 0.06  # printed: a_1 = 1.79 - 1.08 - 0.65 (eq. 2 on eq. 20's first row)


def gp_eq20_implementable(frame, *, error_max=1e-6, damper_window=0.015, judged="best"):
    """Eq. 20: the target diag(3, 1, 6) at (0.1, 0.6) is implemented exactly (relative
    error at most ``error_max``), and its eq. 2 damper a_1 is the printed 0.06 within
    ``damper_window`` (0.015: a_1 is three entries of eq. 20, each printed to 0.01)."""
    rows = _rows(frame, "inverse_accommodation", "paper-eq20")
    if not _has(rows, "relative_error", "dominance_margin"):
        return None
    best = rows.loc[rows["metric_relative_error"].idxmin()]
    judged_rows = _judged_rows(rows, judged)
    errors, margins = judged_rows["metric_relative_error"], judged_rows["metric_dominance_margin"]
    far = judged_rows.loc[(margins - EQ20_DAMPER).abs().idxmax()]
    ok = bool((errors <= error_max).all() and ((margins - EQ20_DAMPER).abs() <= damper_window).all())
    return (f"relative error {_g(best['metric_relative_error'])} ({best['backend']}; at most "
            f"{_g(rows['metric_relative_error'].max())} over {len(rows)} successful rows); smallest damper value (eq. 2) "
            f"{_g(best['metric_dominance_margin'])}" + ("" if judged == "best" else
                                                      f" (farthest from 0.06: {_g(far['metric_dominance_margin'])})"),
            ok)


EQ20_SENSITIVITY = sweep(
    gp_eq20_implementable,
    ("relative error that counts as eq. 20 implemented exactly", "error_max",
     [("1e-8", 1e-8), ("1e-6", 1e-6), ("1e-4", 1e-4)]),
    ("window around the printed damper 0.06", "damper_window",
     [("+/-0.001 (0.06 taken as exact to 0.001)", 0.001), ("+/-0.005 (0.06's own last digit)", 0.005),
      ("+/-0.015 (three entries of eq. 20 rounded to 0.01, eq. 2)", 0.015), ("+/-0.03 (half of 0.06)", 0.03)]),
    JUDGED,
)


# -- gp-sec22-basis-count (Sec. 2.2, eqs. 11-13; model only) ---------------------------------------
# Scope "paper": Sec. 2.2 states the count "for any given n x n matrix", not for a printed
# case (eqs. 8-13 are the symbolic 3 x 3 instance; the paper names n = 2 in Sec. 2.3 and
# n = 6 in Sec. 2.4). Seeded generic dominant matrices for n = 2..6 are the only numeric
# reading of "any", so they ask the paper's own sentence, not a wider one.
BASIS_SAMPLES = 200  # seeded random dominant matrices per n


def random_dominant(n: int, count: int, seed: int) -> np.ndarray:
    """(count, n, n) dominant matrices with every off-diagonal entry non-zero and every
    margin of Definition 2 positive: the generic case of Sec. 2.2."""
    rng = np.random.default_rng(seed)
    off = np.triu(rng.standard_normal((count, n, n)), 1)
    off = off + off.transpose(0, 2, 1)
    diagonal = np.abs(off).sum(axis=2) + rng.exponential(size=(count, n))
    return off + diagonal[:, :, None] * np.eye(n)


@cached  # up to 5000 decompositions, the same for every report
def basis_decompositions(samples: int, seed_offset: int = 0) -> dict:
    """Per n = 2..6 (seed ``seed_offset + n``): the eq. 11-13 coefficients of ``samples``
    random dominant matrices over each matrix's largest entry, shape (samples, n^2), and
    each reconstruction's largest error (eq. 4) over that entry."""
    out = {}
    for n in range(2, 7):
        basis = model.dominant_basis(n)
        ratios, errors = [], []
        for A in random_dominant(n, samples, seed=seed_offset + n):
            alpha = np.asarray(model.basis_coefficients(A), dtype=float)
            scale = float(np.abs(A).max())
            ratios.append(alpha / scale)
            errors.append(float(np.abs(np.tensordot(alpha, basis, axes=1) - A).max()) / scale)
        out[n] = (np.array(ratios), np.array(errors))
    return out


def gp_basis_count(frame=None, *, samples=BASIS_SAMPLES, coefficient_tol=1e-12, rebuild_tol=1e-12, seed_offset=0):
    """Sec. 2.2: eqs. 11-13 write a generic dominant n x n matrix with exactly n(n+1)/2 of
    the n^2 basis matrices (model only). A coefficient counts as used above
    ``coefficient_tol`` and as negative below ``-coefficient_tol`` (both relative to the
    matrix's largest entry); the sum of eq. 4 must rebuild A within ``rebuild_tol``."""
    decompositions = basis_decompositions(samples, seed_offset)
    ranges, worst_error, negative, total = [], 0.0, 0.0, 0
    for n, (ratios, errors) in sorted(decompositions.items()):
        counts = np.sum(ratios > coefficient_tol, axis=1)
        ranges.append((n, int(counts.min()), int(counts.max())))
        negative = min(negative, float(ratios.min()))
        worst_error = max(worst_error, float(errors.max()))
        total += len(counts)
    exact = all(low == high == n * (n + 1) // 2 for n, low, high in ranges)
    used = ", ".join(f"{low}" if low == high else f"{low}-{high}" for _, low, high in ranges)
    return (f"basis matrices used for n = 2..6: {used} (n(n+1)/2 = 3, 6, 10, 15, 21) over {total} random dominant "
            f"matrices; largest reconstruction error {_g(worst_error)} relative, smallest coefficient {_g(negative)}",
            bool(exact and worst_error <= rebuild_tol and negative >= -coefficient_tol))


BASIS_SENSITIVITY = sweep(
    gp_basis_count,
    ("random dominant matrices per n", "samples", [("50", 50), ("200", 200), ("1000", 1000)]),
    ("coefficient that counts as zero (relative to max |A|)", "coefficient_tol",
     [("1e-15", 1e-15), ("1e-12", 1e-12), ("1e-9", 1e-9)]),
    ("reconstruction error allowed (relative to max |A|)", "rebuild_tol",
     [("1e-14", 1e-14), ("1e-12", 1e-12), ("1e-9", 1e-9)]),
    ("random seeds", "seed_offset", [("n", 0), ("1000 + n", 1000)]),
)


# -- gp-sec5-range-limited (Sec. 5, on eq. 20's target) ---------------------------------------------
# Scope "paper": the sentence of Sec. 5 asked on the paper's only worked network (eq. 20,
# Fig. 11), with bounds bracketing the largest damper that network needs (a_231 = 2 x 3.18).
RANGE_LIMITED = ("paper-eq20-range-limited", "paper-eq20-range-limited-outside", "paper-eq20-range-limited-inside")


def gp_range_limited(frame, *, inside_error_max=1e-6, outside_error_min=1e-5, closed_form_rtol=1e-6, bound_rtol=1e-6,
                     bounds=RANGE_LIMITED, judged="best"):
    """Sec. 5: with dampers <= a_max the largest implementable scale of eq. 20's target is
    a_max over its largest eq. 2-3 damper; the residual is zero below it (relative error
    <= ``inside_error_max``), positive above (>= ``outside_error_min``); the suite's LP
    meets the closed form within ``closed_form_rtol``; every damper is within
    ``bound_rtol`` of its bound. ``bounds`` names the instances judged (both sides needed)."""
    parts, apart, ok, sides = [], 0.0, True, set()
    for name in bounds:
        rows = _rows(frame, "inverse_accommodation", name)
        if not _has(rows, "relative_error", "damper_max", "damper_upper_bound", "scale_limit", "scale_limit_closed_form"):
            return None
        s, closed = rows["metric_scale_limit"], rows["metric_scale_limit_closed_form"]
        a_max = float(rows["metric_damper_upper_bound"].iloc[0])
        errors = _judged_rows(rows, judged)["metric_relative_error"]
        apart = max(apart, float((s / closed - 1.0).abs().fillna(math.inf).max()))  # nan: no limit measured
        inside = bool(closed.iloc[0] > 1.0)
        sides.add(inside)
        ok &= bool((errors <= inside_error_max).all() if inside else (errors >= outside_error_min).all())
        ok &= bool(rows["metric_damper_max"].max() <= a_max + bound_rtol * max(1.0, a_max))
        shown = errors.min() if judged == "best" else (errors.max() if inside else errors.min())
        parts.append(f"a_max {_g(a_max)}: s = {s.iloc[0]:.7g} (closed form {closed.iloc[0]:.7g}), "
                     f"{'best' if judged == 'best' else 'worst'} relative error {_g(shown)}")
    return (f"{'; '.join(parts)}; LP and closed form at most {_g(apart)} apart (relative)",
            bool(ok and apart <= closed_form_rtol and sides == {True, False}))


RANGE_SENSITIVITY = sweep(
    gp_range_limited,
    ("relative error that counts as zero below the limit", "inside_error_max",
     [("1e-8", 1e-8), ("1e-6", 1e-6), ("1e-4", 1e-4)]),
    ("relative error that counts as positive above the limit", "outside_error_min",
     [("1e-6", 1e-6), ("1e-5", 1e-5), ("1e-4", 1e-4), ("1e-3", 1e-3)]),
    ("LP and closed-form scale agreement (relative)", "closed_form_rtol",
     [("1e-9", 1e-9), ("1e-6", 1e-6), ("1e-4", 1e-4)]),
    ("damper allowed over its bound (relative)", "bound_rtol", [("1e-9", 1e-9), ("1e-6", 1e-6), ("1e-4", 1e-4)]),
    ("bounds judged", "bounds",
     [("a_max = 2, 6.35, 6.36", RANGE_LIMITED), ("a_max = 6.35, 6.36 (the bracket)", RANGE_LIMITED[1:]),
      ("a_max = 2, 6.36", (RANGE_LIMITED[0], RANGE_LIMITED[2]))]),
    JUDGED,
)


# -- gp-sec41-area-ratio (Sec. 4.1; model only) ----------------------------------------------------
AREA_SAMPLES = 400_000
#: two-sided normal quantiles; the model's interval is the estimate +/- 1.96 standard errors
Z = {0.90: 1.645, 0.95: 1.96, 0.99: 2.576, 0.999: 3.291}


def gp_area_ratio(frame=None, *, samples=AREA_SAMPLES, level=0.95, seed=2):
    """Sec. 4.1: 2/pi inside the ``level`` interval of a uniform sample of ``samples``
    matrices on the PSD section (model only)."""
    estimate, low, high = model.dominant_fraction_sample(2, samples, seed=seed)
    factor = Z[level] / Z[0.95]
    if factor != 1.0:
        low, high = estimate - factor * (estimate - low), estimate + factor * (high - estimate)
    return (f"sampled dominant share of the PSD section {estimate:.5f}, {100 * level:g}% interval [{low:.5f}, {high:.5f}]",
            bool(low <= 2 / math.pi <= high))


AREA_SENSITIVITY = sweep(
    gp_area_ratio,
    ("sample size", "samples", [("100k", 100_000), ("400k", AREA_SAMPLES), ("1.6M", 1_600_000)]),
    ("interval level", "level", [("90%", 0.90), ("95%", 0.95), ("99%", 0.99)]),
    ("random seed", "seed", [("0", 0), ("1", 1), ("2", 2), ("3", 3)]),
)


# -- the region (Sec. 4.2, Fig. 10; Sec. 4.3, eq. 19) -------------------------------------------------
def _region(frame, grid=None):
    """The region rows judged: ``grid``'s, or by default planar-fine's when the run has them
    (else the other planar grid's)."""
    rows = _rows(frame, "accommodation_region", "planar-*" if grid is None else grid, smoother=None)
    return rows.sort_values("instance", key=lambda s: s.map(lambda n: n != "planar-fine"), kind="stable")


def _grids(frame):
    """The grid alternatives this run has, the default's pick marked."""
    rows = _region(frame)
    names = list(dict.fromkeys(rows["instance"]))
    return [(f"{name} grid", name, index == 0) for index, name in enumerate(names)]


GRID = ("LP grid judged", "grid", _grids)


def gp_parallelogram(frame, *, between_min=0.99, mismatch_max=0.01, grid=None):
    """Fig. 10: at least ``between_min`` of the region between the side cylinders' axes, at
    most ``mismatch_max`` of the parallelogram's grid points classified otherwise."""
    rows = _region(frame, grid)
    if not _has(rows, "region_between_side_axes", "parallelogram_mismatch"):
        return None
    r = rows.iloc[0]
    return (f"{r['instance']}: {100 * r['metric_region_between_side_axes']:.1f}% of the region between the side axes; "
            f"{100 * r['metric_parallelogram_mismatch']:.2f}% of the parallelogram mismatched",
            bool(r["metric_region_between_side_axes"] >= between_min and r["metric_parallelogram_mismatch"] <= mismatch_max))


PARALLELOGRAM_SENSITIVITY = sweep(
    gp_parallelogram,
    ("share of the region between the side axes", "between_min", [("95%", 0.95), ("99%", 0.99), ("99.9%", 0.999)]),
    ("share of the parallelogram mismatched", "mismatch_max", [("0.5%", 0.005), ("1%", 0.01), ("2%", 0.02)]),
    GRID,
)


EQ19_GAMMA = 8.0  # printed: 0 <= gamma <= 8 (eq. 19)


def gp_eq19_family(frame, *, gamma_tol=1e-3, mismatch_max=0.01, grid=None):
    """Eq. 19: the largest gamma for which every LP region point stays dominant is 8 within
    ``gamma_tol``; the closed form and the LP region differ on at most ``mismatch_max`` of
    the region's points."""
    rows = _region(frame, grid)
    if not _has(rows, "family_lp_mismatch", "region_points", "family_gamma_max"):
        return None
    r = rows.iloc[0]
    share = r["metric_family_lp_mismatch"] / r["metric_region_points"]
    gamma_max = r["metric_family_gamma_max"]
    return (f"{r['instance']}: every region point dominant for gamma in (0, {gamma_max:.6g}] and no further; "
            f"{int(r['metric_family_lp_mismatch'])} of {int(r['metric_region_points'])} region points differ between "
            f"the eq. 19 family (gamma <= {r['metric_family_gamma_high']:g}) and the LP region",
            bool(abs(gamma_max - EQ19_GAMMA) <= gamma_tol and share <= mismatch_max))


EQ19_SENSITIVITY = sweep(
    gp_eq19_family,
    ("distance of the sharp gamma from the printed 8", "gamma_tol", [("1e-4", 1e-4), ("1e-3", 1e-3), ("1e-2", 1e-2)]),
    ("share of region points where family and LP differ", "mismatch_max",
     [("none", 0.0), ("0.5%", 0.005), ("1%", 0.01), ("2%", 0.02)]),
    GRID,
)


GP = "Goswami and Peshkin (1999)"

INVERSE_CLAIMS: list[Claim] = [
    Claim("gp-eq20-implementable", f"{GP}, Sec. 4.3, eqs. 18-20",
          "A_t = diag(3, 1, 6) at (0.1, 0.6) gives a dominant, implementable A_j",
          "A_j of eq. 20; its smallest eq. 2 damper 1.79 - 1.08 - 0.65 = 0.06",
          "best answer's relative error at most 1e-6, its damper within 0.015 of 0.06 (three entries of eq. 20 "
          "printed to 0.01)", gp_eq20_implementable, scope="paper", sensitivity=EQ20_SENSITIVITY),
    Claim("gp-sec22-basis-count", f"{GP}, Sec. 2.2",
          "An n x n dominant matrix needs only n(n+1)/2 basis matrices (eqs. 11-13)", "n(n+1)/2: 3, 6, 10, 15, 21",
          f"on {BASIS_SAMPLES} seeded random dominant matrices per n = 2..6, eqs. 11-13 use exactly n(n+1)/2, all "
          "coefficients >= -1e-12 relative, reconstruction within 1e-12 relative (model only)", gp_basis_count,
          scope="paper", sensitivity=BASIS_SENSITIVITY),
    Claim("gp-sec5-range-limited", f"{GP}, Sec. 5",
          "Range-limited dampers implement only a part of the dominant cone",
          "qualitative (eq. 20 needs dampers up to 2 x 3.18 = 6.36, eq. 3, Fig. 11)",
          "for a_max = 2, 6.35, 6.36: the suite's LP largest s within 1e-6 relative of a_max / (largest eq. 2-3 "
          "damper); best relative error <= 1e-6 where s > 1, >= 1e-5 where s < 1; every damper <= a_max (1e-6 relative)",
          gp_range_limited, scope="paper", sensitivity=RANGE_SENSITIVITY),
    Claim("gp-sec41-area-ratio", f"{GP}, Sec. 4.1",
          "On a + c = sqrt(2) the PSD ellipse has area pi/sqrt(2) and the dominant quadrilateral sqrt(2)",
          "ratio 2/pi = 0.63662", "2/pi inside the 95% interval of a uniform sample of the section (model only)",
          gp_area_ratio, scope="paper", sensitivity=AREA_SENSITIVITY),
]

REGION_CLAIMS: list[Claim] = [
    Claim("gp-fig10-parallelogram", f"{GP}, Sec. 4.2, Fig. 10",
          "The centre-of-accommodation region is the parallelogram of the side cylinders' axes and two lines "
          "parallel to the middle cylinder", "shape only",
          ">= 99% of the region between the side axes; <= 1% of the parallelogram of the side axes and the lines "
          "through r_3 and b_1 parallel to the middle axis (sin 60 either side: the geometry, not the region) "
          "mismatched", gp_parallelogram, scope="paper", sensitivity=PARALLELOGRAM_SENSITIVITY),
    Claim("gp-eq19-family", f"{GP}, Sec. 4.3, eq. 19",
          "The region is that of A_t = beta diag(3, 1, gamma), 0 <= gamma <= 8", "gamma in [0, 8]",
          "the largest gamma for which every LP region point is dominant on (0, gamma] (closed form per point) "
          "within 1e-3 of 8; closed form (gamma <= 8) and LP region differ on at most 1% of the region's points",
          gp_eq19_family, scope="paper", sensitivity=EQ19_SENSITIVITY),
]
