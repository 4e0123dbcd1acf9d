"""The claims of Goswami and Peshkin that the suite checks: the nearest implementable
accommodation and the centre-of-accommodation region."""

from __future__ import annotations

import math

from ocsuite.benchmarks.claims import fmt as _g
from ocsuite.benchmarks.claims import has_metrics as _has
from ocsuite.benchmarks.claims import rows_of as _rows
from ocsuite.problems.base import Claim

def gp_eq20_implementable(frame):
    rows = _rows(frame, "inverse_accommodation", "paper-eq20")
    if not _has(rows, "relative_error", "dominance_margin"):
        return None
    best = rows.loc[rows["metric_relative_error"].idxmin()]
    error, margin = best["metric_relative_error"], best["metric_dominance_margin"]
    return (f"relative error {_g(error)} ({best['backend']}; at most {_g(rows['metric_relative_error'].max())} over "
            f"{len(rows)} successful rows); smallest damper value (eq. 2) {_g(margin)}",
            bool(error <= 1e-6 and abs(margin - 0.06) <= 0.015))


def gp_basis_count(frame):
    rows = _rows(frame, "inverse_accommodation", "paper-eq20")
    if not _has(rows, "dampers_used"):
        return None
    used = rows.groupby("backend")["metric_dampers_used"].min()
    return (f"fewest basis matrices used {int(used.min())} ({', '.join(sorted(used[used == used.min()].index))}); "
            f"{int((used > 6).sum())} of {len(used)} backends use more (the coefficients are not unique)",
            bool(used.min() <= 6))


def gp_range_limited(frame):
    limited = _rows(frame, "inverse_accommodation", "paper-eq20-range-limited")
    free = _rows(frame, "inverse_accommodation", "paper-eq20")
    if not (_has(limited, "residual_norm", "damper_max") and _has(free, "residual_norm")):
        return None
    r_limited, r_free = limited["metric_residual_norm"].min(), free["metric_residual_norm"].min()
    return (f"residual {_g(r_limited)} with every damper at most {_g(limited['metric_damper_max'].max())}, "
            f"against {_g(r_free)} unlimited",
            bool(r_limited > 1e-3 and r_free <= 1e-6 and limited["metric_damper_max"].max() <= 2 + 1e-7))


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
    if not _has(rows, "family_lp_mismatch", "region_points"):
        return None
    r = rows.iloc[0]
    share = r["metric_family_lp_mismatch"] / r["metric_region_points"]
    return (f"{r['instance']}: {int(r['metric_family_lp_mismatch'])} of {int(r['metric_region_points'])} region points "
            f"differ between the eq. 19 family and the LP region", bool(share <= 0.01))


def gp_area_ratio(frame):
    from ocsuite.problems.accommodation.model import dominant_fraction_sample

    estimate, low, high = dominant_fraction_sample(2, 400_000, seed=2)
    return (f"sampled dominant share of the PSD section {estimate:.5f}, 95% interval [{low:.5f}, {high:.5f}]",
            bool(low <= 2 / math.pi <= high))


GP = "Goswami and Peshkin (001)"

INVERSE_CLAIMS: list[Claim] = [
    Claim("gp-eq20-implementable", f"{GP}, Sec. 4.3, eqs. 18-20",
          "A_t = diag(3, 1, 6) at (0.1, 0.6) gives a dominant, implementable A_j",
          "A_j of eq. 20; its smallest eq. 2 damper 1.79 - 1.08 - 0.65 = 0.06",
          "best answer's relative error at most 1e-6, its damper within 0.015 of 0.06", gp_eq20_implementable),
    Claim("gp-sec22-basis-count", f"{GP}, Sec. 2.2",
          "An n x n dominant matrix needs only n(n+1)/2 basis matrices", "6 for n = 3",
          "some backend's answer uses at most 6", gp_basis_count),
    Claim("gp-sec5-range-limited", f"{GP}, Sec. 5",
          "Range-limited dampers implement only a part of the dominant cone", "qualitative",
          "best residual > 1e-3 with dampers <= 2, best residual <= 1e-6 without the limit", gp_range_limited),
    Claim("gp-sec41-area-ratio", f"{GP}, Sec. 4.1",
          "On a + c = sqrt(2) the PSD ellipse has area pi/sqrt(2) and the dominant quadrilateral sqrt(2)",
          "ratio 2/pi = 0.63662", "2/pi inside the 95% interval of a uniform sample of the section (model only)",
          gp_area_ratio),
]

REGION_CLAIMS: list[Claim] = [
    Claim("gp-fig10-parallelogram", f"{GP}, Sec. 4.2, Fig. 10",
          "The centre-of-accommodation region is the parallelogram of the side cylinders' axes and two lines "
          "parallel to the middle cylinder", "shape only",
          ">= 99% of the region between the side axes, <= 1% of the parallelogram mismatched", gp_parallelogram),
    Claim("gp-eq19-family", f"{GP}, Sec. 4.3, eq. 19",
          "The region is that of A_t = beta diag(3, 1, gamma), 0 <= gamma <= 8", "gamma in [0, 8]",
          "closed form and LP region differ on at most 1% of the region's points", gp_eq19_family),
]
