"""The papers' claims that the suite checks: the paper's value, the suite's value, a verdict.

Each claim names where the paper makes it, states it, gives the printed value, and
computes the suite's value from a run's rows (or from the model where the claim is a
property of the model alone, such as a cone's volume fraction). A claim whose rows the
run does not have is ``not run``. The verdicts are the comparison rule written beside
each claim; nothing here is tuned to make a claim hold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fnmatch import fnmatchcase
from typing import Callable

import pandas as pd

from benchmarks import document


@dataclass(frozen=True)
class Claim:
    key: str
    paper: str       # which paper and where
    statement: str
    paper_value: str
    rule: str        # when the suite's value counts as reproducing it
    check: Callable[[pd.DataFrame], tuple[str, bool] | None]  # None: no rows for it in this run


def _rows(frame: pd.DataFrame, problem: str, instance: str, *, formulations: tuple[str, ...] = (),
          backend: str | None = None, smoother: str = "none", successful: bool = True) -> pd.DataFrame:
    """Rows of one problem whose instance matches the glob ``instance`` (successful ones by default)."""
    rows = frame[(frame["problem"] == problem) & frame["instance"].map(lambda name: fnmatchcase(name, instance)).astype(bool)]
    if smoother is not None:
        rows = rows[rows["smoother"] == smoother]
    if formulations:
        rows = rows[rows["formulation"].isin(formulations)]
    if backend is not None:
        rows = rows[rows["backend"] == backend]
    return rows[rows["success"]] if successful else rows


def _has(rows: pd.DataFrame, *metrics: str) -> bool:
    return len(rows) > 0 and all(f"metric_{m}" in rows and rows[f"metric_{m}"].notna().any() for m in metrics)


def _g(value: float) -> str:
    return f"{value:.4g}"


ISOTROPIC = ("smooth", "eq8")


def zhou_tension_rounder(frame):
    rows = _rows(frame, "stiffness_shaping", "centre-isotropic-tension-only", formulations=ISOTROPIC)
    if not _has(rows, "kappa", "initial_kappa"):
        return None
    best, initial = rows["metric_kappa"].min(), rows["metric_initial_kappa"].iloc[0]
    return f"kappa {_g(best)} against {_g(initial)} initially", bool(best < initial and best >= 1.05)


def zhou_full_isotropic(frame):
    rows = _rows(frame, "stiffness_shaping", "centre-isotropic-full", formulations=ISOTROPIC)
    if not _has(rows, "kappa"):
        return None
    return (f"kappa {rows['metric_kappa'].min():.6f} (median over {len(rows)} rows {rows['metric_kappa'].median():.6f})",
            bool(rows["metric_kappa"].min() <= 1.01))


def zhou_reconfiguration_beats_tension(frame):
    full = _rows(frame, "stiffness_shaping", "centre-isotropic-full", formulations=ISOTROPIC)
    tension = _rows(frame, "stiffness_shaping", "centre-isotropic-tension-only", formulations=ISOTROPIC)
    if not (_has(full, "kappa", "initial_kappa") and _has(tension, "kappa")):
        return None
    initial = full["metric_initial_kappa"].iloc[0]
    ratio = (initial - full["metric_kappa"].min()) / (initial - tension["metric_kappa"].min())
    return f"kappa reduced {_g(ratio)} times as much", bool(ratio > 1)


def zhou_isotropy_traded(frame):
    stiff = _rows(frame, "stiffness_shaping", "centre-max-stiffness-full", formulations=("eq10",))
    iso = _rows(frame, "stiffness_shaping", "centre-isotropic-full", formulations=ISOTROPIC)
    if not (_has(stiff, "max_stiffness_index", "kappa") and _has(iso, "max_stiffness_index")):
        return None
    best = stiff.loc[stiff["metric_max_stiffness_index"].idxmax()]
    index_iso = iso["metric_max_stiffness_index"].max()
    return (f"eq. 10 {_g(best['metric_max_stiffness_index'])} at kappa {_g(best['metric_kappa'])}, against "
            f"{_g(index_iso)} for the isotropic optimum",
            bool(best["metric_max_stiffness_index"] > index_iso and best["metric_kappa"] > 1.01))


def zhou_redundancy_wider(frame):
    full = _rows(frame, "stiffness_shaping", "centre-max-stiffness-full", formulations=("eq10",))
    tension = _rows(frame, "stiffness_shaping", "centre-max-stiffness-tension-only", formulations=("eq10",))
    if not (_has(full, "max_stiffness_index") and _has(tension, "max_stiffness_index")):
        return None
    a, b = full["metric_max_stiffness_index"].max(), tension["metric_max_stiffness_index"].max()
    return f"eq. 10 {_g(a)} with every slider, {_g(b)} with tensions only ({100 * (a / b - 1):+.1f}%)", bool(a > 1.01 * b)


def zhou_directional_point(frame):
    every = _rows(frame, "stiffness_shaping", "directional-*", formulations=("squared", "eq9"), successful=False)
    rows = every[every["success"]]
    if every.empty or not _has(rows, "axis_error_deg"):
        return None
    missing = sorted(set(every["instance"]) - set(rows["instance"]))
    worst = rows.groupby("instance")["metric_axis_error_deg"].min().max()
    text = f"axis error at most {_g(worst)} deg over {rows['instance'].nunique()} instances (best row each)"
    if missing:
        text += f"; no successful row for {', '.join(missing)}"
    return text, bool(not missing and worst <= 0.1)


def zhou_line_perpendicular(frame):
    rows = _rows(frame, "slider_planning", "line-directional", formulations=("raw", "rate-limited"))
    if not _has(rows, "mean_axis_error_deg"):
        return None
    per = rows.groupby("formulation")["metric_mean_axis_error_deg"].min()
    return ("mean axis error " + ", ".join(f"{f} {_g(v)} deg" for f, v in per.items()),
            bool(len(per) == 2 and per.max() <= 1.0))


def zhou_raw_jerky(frame):
    rows = _rows(frame, "slider_planning", "circle-360", formulations=("raw",))
    if not _has(rows, "largest_step_mm", "step_limit_mm"):
        return None
    step = rows["metric_largest_step_mm"].min()
    return (f"largest step {_g(step)} mm (smallest over {len(rows)} rows) against the {_g(rows['metric_step_limit_mm'].iloc[0])} mm a "
            "rate-limited step may take", bool((rows["metric_largest_step_mm"] > rows["metric_step_limit_mm"]).all()))


def zhou_rate_limited(frame):
    limited = _rows(frame, "slider_planning", "circle-360", formulations=("rate-limited",))
    raw = _rows(frame, "slider_planning", "circle-360", formulations=("raw",))
    if not (_has(limited, "largest_step_mm", "total_variation_mm") and _has(raw, "total_variation_mm")):
        return None
    within = (limited["metric_largest_step_mm"] <= limited["metric_step_limit_mm"] + 1e-5).all()
    tv, tv_raw = limited["metric_total_variation_mm"].median(), raw["metric_total_variation_mm"].median()
    return (f"largest step {_g(limited['metric_largest_step_mm'].max())} mm (limit {_g(limited['metric_step_limit_mm'].iloc[0])}); "
            f"total variation {_g(tv)} mm against {_g(tv_raw)} raw", bool(within and tv < tv_raw))


def zhou_optimality_sacrificed(frame):
    rows = _rows(frame, "slider_planning", "circle-360", formulations=("rate-limited", "transcription"))
    if not _has(rows, "loss_vs_raw_pct"):
        return None
    loss = rows["metric_loss_vs_raw_pct"].dropna()
    return (f"loss of mean eq. 10 against raw {_g(loss.min())}% to {_g(loss.max())}% over {len(loss)} rows",
            bool((loss >= -1e-9).all()))


def zhou_acceleration_addable(frame):
    every = _rows(frame, "slider_planning", "circle-360-accel", formulations=("rate-limited",), successful=False)
    if every.empty:
        return None
    ok = every[every["success"]]
    if "metric_failed_points" in every:
        failed = every["metric_failed_points"].dropna()
        text = f"{len(ok)} of {len(every)} rows successful; failed points per row {_g(failed.min())} to {_g(failed.max())}"
    else:
        text = f"{len(ok)} of {len(every)} rows successful"
    good = ok[(ok.get("metric_failed_points", 0) == 0) & (ok.get("metric_acceleration_limit_ratio", 0) <= 1 + 1e-6)]
    return text, bool(len(good))


def zhou_joint_filter_deviates(frame):
    ruckig = _rows(frame, "slider_planning", "circle-360", formulations=("raw",), smoother="ruckig")
    toppra = _rows(frame, "slider_planning", "circle-360", formulations=("rate-limited",), smoother="toppra")
    if not (_has(ruckig, "path_deviation_max_mm") and _has(toppra, "path_deviation_max_mm")):
        return None
    a, b = ruckig["metric_path_deviation_max_mm"].min(), toppra["metric_path_deviation_max_mm"].max()
    return (f"end-effector off the path by at least {_g(a)} mm with Ruckig through the raw joint waypoints; at most "
            f"{_g(b)} mm retiming the rate-limited path with TOPP-RA", bool(a > 1.0 and b < 0.1))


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
    from problems.accommodation import dominant_fraction_sample

    estimate, low, high = dominant_fraction_sample(2, 400_000, seed=2)
    return (f"sampled dominant share of the PSD section {estimate:.5f}, 95% interval [{low:.5f}, {high:.5f}]",
            bool(low <= 2 / math.pi <= high))


def _impulse(frame, instance, backend):
    return _rows(frame, "impulse_scheduling", instance, backend=backend, successful=False).query("verified")


def vd_limit_cycle(frame):
    rows = _impulse(frame, "paper-step", "pid-impulse")
    if not _has(rows, "limit_cycle_pp", "d1"):
        return None
    ratio = (rows["metric_limit_cycle_pp"] / rows["metric_d1"]).median()
    return f"peak to peak {_g(ratio)} d1 (largest minus smallest over the last third)", bool(0.75 <= ratio <= 1.33)


def vd_increment(frame):
    rows = _impulse(frame, "paper-step", None)
    if not _has(rows, "d1", "d2", "dead_zone", "switching_bound"):
        return None
    r = rows.iloc[0]
    d1, d2 = r["metric_d1"], r["metric_d2"]
    return (f"d1 {_g(d1)}, d2 {_g(d2)}: d2 - d1 = {_g(d2 - d1)}; switching bound {_g(r['metric_switching_bound'])}, "
            f"dead zone {_g(r['metric_dead_zone'])}",
            bool(d2 - d1 < d1 and r["metric_switching_bound"] < d1 / 2 and r["metric_switching_bound"] > r["metric_dead_zone"]))


def vd_steady_state(frame):
    rows = _impulse(frame, "paper-step", "limit-cycle-offset")
    if not _has(rows, "final_error", "dead_zone"):
        return None
    ratio = (rows["metric_final_error"] / (0.5 * rows["metric_dead_zone"])).median()
    return (f"final |e| {_g(rows['metric_final_error'].median())} = {_g(ratio)} x dead zone/2", bool(ratio <= 1.0))


def vd_factor_4(frame):
    rows = _impulse(frame, "paper-step", "limit-cycle-offset")
    if not _has(rows, "improvement_vs_pid_impulse"):
        return None
    factor = rows["metric_improvement_vs_pid_impulse"].median()
    return f"tail error {_g(factor)} times smaller than pid-impulse's", bool(2 <= factor <= 8)


def vd_reactivation(frame):
    rows = _rows(frame, "impulse_scheduling", "*step*", backend="limit-cycle-offset", successful=False).query("verified")
    if not _has(rows, "reactivations", "in_dead_zone"):
        return None
    again = rows[(rows["metric_reactivations"] >= 1) & rows["metric_in_dead_zone"].astype(bool)]
    return (f"{again['instance'].nunique()} of {rows['instance'].nunique()} step instances re-activate and end in the dead zone",
            bool(len(again)))


ZHOU, GP, VD = "Zhou et al. (000)", "Goswami and Peshkin (001)", "van Duin et al. (002)"
CLAIMS: list[Claim] = [
    Claim("zhou-fig4-tension-rounder", f"{ZHOU}, Sec. III-C, Fig. 4",
          "Tensions alone (l_i1) make the ellipse rounder than the initial configuration, but not round",
          "qualitative", "kappa below the initial kappa and at least 1.05", zhou_tension_rounder),
    Claim("zhou-fig5-full-isotropic", f"{ZHOU}, Sec. III-C, Fig. 5",
          "With the base sliders l_i2 free too, the ellipse becomes close to a circle (isotropic)",
          "kappa close to 1", "kappa at most 1.01", zhou_full_isotropic),
    Claim("zhou-sec3c-reconfiguration", f"{ZHOU}, Sec. III-C",
          "Base reconfiguration shapes stiffness more than internal force regulation only",
          "qualitative", "kappa reduction with every slider over that with tensions only > 1",
          zhou_reconfiguration_beats_tension),
    Claim("zhou-sec3e-isotropy-traded", f"{ZHOU}, Sec. III-E, eq. 10",
          "Strict isotropy is sacrificed for higher stiffness", "qualitative",
          "eq. 10 optimum above the isotropic optimum's eq. 10, at kappa > 1.01", zhou_isotropy_traded),
    Claim("zhou-sec5-redundancy-wider", f"{ZHOU}, Sec. V",
          "Kinematic redundancy gives a wider range of stiffness than internal tensions alone", "qualitative",
          "eq. 10 optimum with every slider > 1.01 x with tensions only", zhou_redundancy_wider),
    Claim("zhou-sec3d-directional", f"{ZHOU}, Sec. III-D, eq. 9",
          "The major axis can be turned perpendicular to a given direction u", "|v^T u| = 0",
          "every directional instance solved, axis error at most 0.1 deg", zhou_directional_point),
    Claim("zhou-fig6-line-perpendicular", f"{ZHOU}, Sec. III-D, Fig. 6",
          "Along a line of travel the ellipse is aligned perpendicular to the line", "qualitative",
          "mean axis error at most 1 deg, raw and rate-limited", zhou_line_perpendicular),
    Claim("zhou-fig7-raw-jerky", f"{ZHOU}, Sec. IV, Fig. 7",
          "Per-point optima give a jerky slider trajectory", "qualitative",
          "every raw row steps further than the rate limit allows (circle-360)", zhou_raw_jerky),
    Claim("zhou-fig8-rate-limited", f"{ZHOU}, Sec. IV-A, eq. 11, Fig. 8",
          "Rate limits in the optimisation give a smooth, implementable trajectory", "V_max not printed",
          "largest step within V_max dt, total variation below raw's (circle-360)", zhou_rate_limited),
    Claim("zhou-sec4a-optimality-sacrificed", f"{ZHOU}, Sec. IV-A",
          "The physical limits sacrifice optimality (the result is locally optimal)", "qualitative (loss >= 0)",
          "loss of mean eq. 10 against raw >= 0 on every rate-limited and transcription row", zhou_optimality_sacrificed),
    Claim("zhou-sec4a-acceleration", f"{ZHOU}, Sec. IV-A",
          "Acceleration constraints may be added for more smoothness", "qualitative",
          "some circle-360-accel row successful with no failed point", zhou_acceleration_addable),
    Claim("zhou-sec4a-joint-filter", f"{ZHOU}, Sec. IV-A",
          "Filtering in joint space may give unexpected task-space motion (limits belong in the optimisation)",
          "qualitative",
          "every Ruckig-filtered raw row > 1 mm off the path; every TOPP-RA-retimed rate-limited row < 0.1 mm",
          zhou_joint_filter_deviates),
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
    Claim("gp-fig10-parallelogram", f"{GP}, Sec. 4.2, Fig. 10",
          "The centre-of-accommodation region is the parallelogram of the side cylinders' axes and two lines "
          "parallel to the middle cylinder", "shape only",
          ">= 99% of the region between the side axes, <= 1% of the parallelogram mismatched", gp_parallelogram),
    Claim("gp-eq19-family", f"{GP}, Sec. 4.3, eq. 19",
          "The region is that of A_t = beta diag(3, 1, gamma), 0 <= gamma <= 8", "gamma in [0, 8]",
          "closed form and LP region differ on at most 1% of the region's points", gp_eq19_family),
    Claim("gp-sec41-area-ratio", f"{GP}, Sec. 4.1",
          "On a + c = sqrt(2) the PSD ellipse has area pi/sqrt(2) and the dominant quadrilateral sqrt(2)",
          "ratio 2/pi = 0.63662", "2/pi inside the 95% interval of a uniform sample of the section (model only)",
          gp_area_ratio),
    Claim("vd-fig7-limit-cycle", f"{VD}, Sec. 3.1, Fig. 7",
          "PID + impulse limit-cycles with a peak-to-peak oscillation equal to d1", "d1",
          "peak to peak within [0.75, 1.33] d1", vd_limit_cycle),
    Claim("vd-sec32-increment", f"{VD}, Sec. 3.2, eqs. 10-11",
          "Successive pulse displacements differ by less than d1 (d2 - d1 < d1), so a switching bound between "
          "the dead zone and d1/2 exists", "d2 - d1 < d1",
          "d2 - d1 < d1 and dead zone < switching bound < d1/2", vd_increment),
    Claim("vd-eq12-steady-state", f"{VD}, Sec. 3.3, eq. 12",
          "With the limit-cycle offset the steady-state error is at most half the dead zone", "|e| <= dead zone/2",
          "final |e| at most dead zone/2 on paper-step", vd_steady_state),
    Claim("vd-sec34-factor-4", f"{VD}, Sec. 3.4",
          "The limit-cycle offset improves accuracy by a factor of 4", "4",
          "tail-error ratio to pid-impulse within [2, 8] (pulse height and gains are not printed)", vd_factor_4),
    Claim("vd-fig9-reactivation", f"{VD}, Sec. 3.4, Fig. 9",
          "The friction's elasticity moves the mass out of the dead zone and the controller re-activates, then settles",
          "qualitative", "some step instance re-activates and ends in the dead zone", vd_reactivation),
]


def claims_table(frame: pd.DataFrame) -> document.Table:
    rows = []
    for claim in CLAIMS:
        result = claim.check(frame)
        if result is None:
            suite_value, verdict = "-", "not run"
        else:
            suite_value, reproduced = result
            verdict = "yes" if reproduced else "no"
        rows.append([claim.key, claim.paper, claim.statement, claim.paper_value, suite_value, claim.rule, verdict])
    return document.table("claims", ["claim", "paper", "statement", "paper value", "suite value", "rule", "reproduced"], rows)
