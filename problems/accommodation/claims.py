"""The claims of Goswami and Peshkin that the suite checks: the nearest implementable
accommodation and the centre-of-accommodation region."""

from __future__ import annotations

import math

import numpy as np

from ocsuite.benchmarks.claims import fmt as _g
from ocsuite.benchmarks.claims import has_metrics as _has
from ocsuite.benchmarks.claims import rows_of as _rows
from ocsuite.problems.accommodation import model
from ocsuite.problems.base import Claim
from ocsuite.problems.cache import cached


def gp_eq20_implementable(frame):
    rows = _rows(frame, "inverse_accommodation", "paper-eq20")
    if not _has(rows, "relative_error", "dominance_margin"):
        return None
    best = rows.loc[rows["metric_relative_error"].idxmin()]
    error, margin = best["metric_relative_error"], best["metric_dominance_margin"]
    return (f"relative error {_g(error)} ({best['backend']}; at most {_g(rows['metric_relative_error'].max())} over "
            f"{len(rows)} successful rows); smallest damper value (eq. 2) {_g(margin)}",
            bool(error <= 1e-6 and abs(margin - 0.06) <= 0.015))


BASIS_SAMPLES = 200  # seeded random dominant matrices per n


def random_dominant(n: int, count: int, seed: int) -> np.ndarray:
    """(count, n, n) dominant matrices with every off-diagonal entry non-zero and every
    margin of Definition 2 positive: the generic case of Sec. 2.2."""
    rng = np.random.default_rng(seed)
    off = np.triu(rng.standard_normal((count, n, n)), 1)
    off = off + off.transpose(0, 2, 1)
    diagonal = np.abs(off).sum(axis=2) + rng.exponential(size=(count, n))
    return off + diagonal[:, :, None] * np.eye(n)


def gp_basis_count(frame):
    """Sec. 2.2: eqs. 11-13 write a generic dominant n x n matrix with exactly n(n+1)/2 of
    the n^2 basis matrices (model only)."""
    return basis_count_check(BASIS_SAMPLES)


@cached  # 1000 decompositions, the same for every report
def basis_count_check(samples: int) -> tuple[str, bool]:
    """:func:`gp_basis_count`'s verdict over ``samples`` seeded matrices per n = 2..6."""
    ranges, worst_error, negative, total = [], 0.0, 0.0, 0
    for n in range(2, 7):
        basis = model.dominant_basis(n)
        counts = []
        for A in random_dominant(n, samples, seed=n):
            alpha = np.asarray(model.basis_coefficients(A), dtype=float)
            scale = float(np.abs(A).max())
            counts.append(int(np.sum(alpha > 1e-12 * scale)))
            negative = min(negative, float(alpha.min()) / scale)
            worst_error = max(worst_error, float(np.abs(np.tensordot(alpha, basis, axes=1) - A).max()) / scale)
        ranges.append((n, min(counts), max(counts)))
        total += len(counts)
    exact = all(low == high == n * (n + 1) // 2 for n, low, high in ranges)
    used = ", ".join(f"{low}" if low == high else f"{low}-{high}" for _, low, high in ranges)
    return (f"basis matrices used for n = 2..6: {used} (n(n+1)/2 = 3, 6, 10, 15, 21) over {total} random dominant "
            f"matrices; largest reconstruction error {_g(worst_error)} relative, smallest coefficient {_g(negative)}",
            bool(exact and worst_error <= 1e-12 and negative >= -1e-12))


RANGE_LIMITED = ("paper-eq20-range-limited", "paper-eq20-range-limited-outside", "paper-eq20-range-limited-inside")


def gp_range_limited(frame):
    """Sec. 5: with dampers <= a_max the largest implementable scale of eq. 20's target is
    a_max over its largest eq. 2-3 damper; the residual is zero below it, positive above."""
    parts, apart, ok, sides = [], 0.0, True, set()
    for name in RANGE_LIMITED:
        rows = _rows(frame, "inverse_accommodation", name)
        if not _has(rows, "relative_error", "damper_max", "damper_upper_bound", "scale_limit", "scale_limit_closed_form"):
            return None
        s, closed = rows["metric_scale_limit"], rows["metric_scale_limit_closed_form"]
        a_max, best = float(rows["metric_damper_upper_bound"].iloc[0]), float(rows["metric_relative_error"].min())
        apart = max(apart, float((s / closed - 1.0).abs().fillna(math.inf).max()))  # nan: no limit measured
        inside = bool(closed.iloc[0] > 1.0)
        sides.add(inside)
        ok &= bool((best <= 1e-6) if inside else (best >= 1e-5))
        ok &= bool(rows["metric_damper_max"].max() <= a_max + 1e-6 * max(1.0, a_max))
        parts.append(f"a_max {_g(a_max)}: s = {s.iloc[0]:.7g} (closed form {closed.iloc[0]:.7g}), best relative error {_g(best)}")
    return (f"{'; '.join(parts)}; LP and closed form at most {_g(apart)} apart (relative)",
            bool(ok and apart <= 1e-6 and sides == {True, False}))


def _region(frame):
    rows = _rows(frame, "accommodation_region", "planar-*", smoother=None)
    return rows.sort_values("instance", key=lambda s: s.map(lambda n: n != "planar-fine"), kind="stable")


def gp_parallelogram(frame):
    rows = _region(frame)
    if not _has(rows, "region_between_side_axes", "parallelogram_mismatch"):
        return None
    r = rows.iloc[0]
    return (f"{r['instance']}: {100 * r['metric_region_between_side_axes']:.1f}% of the region between the side axes; "
            f"{100 * r['metric_parallelogram_mismatch']:.2f}% of the parallelogram mismatched",
            bool(r["metric_region_between_side_axes"] >= 0.99 and r["metric_parallelogram_mismatch"] <= 0.01))


def gp_eq19_family(frame):
    rows = _region(frame)
    if not _has(rows, "family_lp_mismatch", "region_points", "family_gamma_max"):
        return None
    r = rows.iloc[0]
    share = r["metric_family_lp_mismatch"] / r["metric_region_points"]
    gamma_max = r["metric_family_gamma_max"]
    return (f"{r['instance']}: every region point dominant for gamma in (0, {gamma_max:.6g}] and no further; "
            f"{int(r['metric_family_lp_mismatch'])} of {int(r['metric_region_points'])} region points differ between "
            f"the eq. 19 family (gamma <= {r['metric_family_gamma_high']:g}) and the LP region",
            bool(abs(gamma_max - 8.0) <= 1e-3 and share <= 0.01))


def gp_area_ratio(frame):
    estimate, low, high = model.dominant_fraction_sample(2, 400_000, seed=2)
    return (f"sampled dominant share of the PSD section {estimate:.5f}, 95% interval [{low:.5f}, {high:.5f}]",
            bool(low <= 2 / math.pi <= high))


GP = "Goswami and Peshkin (1999)"

INVERSE_CLAIMS: list[Claim] = [
    Claim("gp-eq20-implementable", f"{GP}, Sec. 4.3, eqs. 18-20",
          "A_t = diag(3, 1, 6) at (0.1, 0.6) gives a dominant, implementable A_j",
          "A_j of eq. 20; its smallest eq. 2 damper 1.79 - 1.08 - 0.65 = 0.06",
          "best answer's relative error at most 1e-6, its damper within 0.015 of 0.06", gp_eq20_implementable),
    Claim("gp-sec22-basis-count", f"{GP}, Sec. 2.2",
          "An n x n dominant matrix needs only n(n+1)/2 basis matrices (eqs. 11-13)", "n(n+1)/2: 3, 6, 10, 15, 21",
          f"on {BASIS_SAMPLES} seeded random dominant matrices per n = 2..6, eqs. 11-13 use exactly n(n+1)/2, all "
          "coefficients >= 0, reconstruction within 1e-12 relative (model only)", gp_basis_count),
    Claim("gp-sec5-range-limited", f"{GP}, Sec. 5",
          "Range-limited dampers implement only a part of the dominant cone",
          "qualitative (eq. 20 needs dampers up to 2 x 3.18 = 6.36, eq. 3, Fig. 11)",
          "for a_max = 2, 6.35, 6.36: the suite's LP largest s within 1e-6 relative of a_max / (largest eq. 2-3 "
          "damper); best relative error <= 1e-6 where s > 1, >= 1e-5 where s < 1; every damper <= a_max",
          gp_range_limited),
    Claim("gp-sec41-area-ratio", f"{GP}, Sec. 4.1",
          "On a + c = sqrt(2) the PSD ellipse has area pi/sqrt(2) and the dominant quadrilateral sqrt(2)",
          "ratio 2/pi = 0.63662", "2/pi inside the 95% interval of a uniform sample of the section (model only)",
          gp_area_ratio),
]

REGION_CLAIMS: list[Claim] = [
    Claim("gp-fig10-parallelogram", f"{GP}, Sec. 4.2, Fig. 10",
          "The centre-of-accommodation region is the parallelogram of the side cylinders' axes and two lines "
          "parallel to the middle cylinder", "shape only",
          ">= 99% of the region between the side axes; <= 1% of the parallelogram of the side axes and the lines "
          "through r_3 and b_1 parallel to the middle axis (sin 60 either side: the geometry, not the region) "
          "mismatched", gp_parallelogram),
    Claim("gp-eq19-family", f"{GP}, Sec. 4.3, eq. 19",
          "The region is that of A_t = beta diag(3, 1, gamma), 0 <= gamma <= 8", "gamma in [0, 8]",
          "the largest gamma for which every LP region point is dominant on (0, gamma] (closed form per point) "
          "within 1e-3 of 8; closed form (gamma <= 8) and LP region differ on at most 1% of the region's points",
          gp_eq19_family),
]
