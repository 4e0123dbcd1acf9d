"""The claims of Zhou et al. that the suite checks: stiffness shaping (Sections III, V) and
slider planning (Section IV)."""

from __future__ import annotations


import numpy as np

from ocsuite.benchmarks.claims import fmt as _g
from ocsuite.benchmarks.claims import has_metrics as _has
from ocsuite.benchmarks.claims import rows_of as _rows
from ocsuite.problems.base import Claim
from ocsuite.problems.cable_robot.report import directional_map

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


def zhou_directional_map(frame):
    pairs = directional_map(frame)
    if pairs is None:
        return None
    reached = int(pairs["reached"].sum())
    centre = pairs[(pairs["x"] == 0) & (pairs["y"] == 0)]
    missed = centre[~centre["reached"]]
    worst = pairs.sort_values("axis_error_deg", ascending=False, na_position="first").head(3)
    text = (f"{reached} of {len(pairs)} (point, u) pairs reached ({100 * reached / len(pairs):.0f}%); at the centre "
            f"{int(centre['reached'].sum())} of {len(centre)}")
    if len(missed):
        text += " (not u = " + ", ".join(f"{u:g}" for u in missed["u"]) + " deg)"
    if reached < len(pairs):
        text += "; worst: " + ", ".join(f"{_g(r.axis_error_deg)} deg at u = {r.u:g}, ({r.x:g}, {r.y:g})"
                                        for r in worst.itertuples())
    return text, bool(reached == len(pairs))


def _axis_arc(angles: np.ndarray) -> tuple[float, float]:
    """The arc (start, end) deg, end possibly past 180, that holds every angle: the
    complement of the widest empty gap on the 180 deg circle."""
    a = np.sort(np.asarray(angles) % 180.0)
    gaps = np.diff(np.concatenate([a, [a[0] + 180.0]]))
    k = int(np.argmax(gaps))
    start = a[(k + 1) % len(a)]
    return float(start), float(start + 180.0 - gaps[k])


def unreachable_directions() -> str:
    """The cause the suite measures for the directional misses (model only): over sampled
    feasible configurations the pairs of the map that no configuration reaches."""
    from ocsuite.problems.cable_robot import stiffness_shaping as ss
    from ocsuite.problems.instances import bundled_file, load_instance_file

    instances = load_instance_file(bundled_file("directional_map.toml"))
    robot = ss.robot_of(instances[0])
    samples, far = {}, []
    for inst in instances:
        point = tuple(inst.data["point_mm"])
        if point not in samples:
            samples[point] = ss.sampled_configurations(robot, point, inst.data["external_force_N"],
                                                       inst.data["extension_margin_mm"])[1]
        error = ss.sampled_axis_error(samples[point], inst.data["direction_deg"])
        if error > 1.0:
            far.append((point, inst.data["direction_deg"], error))
    if not far:
        return ""
    start, end = _axis_arc(samples[(0.0, 0.0)])
    centre = [(u, e) for p, u, e in far if p == (0.0, 0.0)]
    text = (f"measured on the model, independent of the solvers: over sampled feasible configurations (every l_i2 on "
            f"a 10 mm grid, eq. 1's tensions along their feasible line) {len(far)} of the map's {len(instances)} pairs "
            f"have no configuration within 1 deg of perpendicular, at {len({p for p, _, _ in far})} of its "
            f"{len(samples)} points; at the centre the major axis stays within [{start:.0f}, {end:.0f}] deg")
    if centre:
        text += (", so u = " + ", ".join(f"{u:g}" for u, _ in centre) + " deg stay "
                 f"{min(e for _, e in centre):.1f} to {max(e for _, e in centre):.1f} deg off")
    return text


def zhou_line_perpendicular(frame):
    rows = _rows(frame, "slider_planning", "line-directional", formulations=("raw", "rate-limited"))
    if not _has(rows, "mean_axis_error_deg", "initial_axis_error_deg", "aligned_from_s", "duration_s"):
        return None
    initial = rows["metric_initial_axis_error_deg"].min()
    parts, turned = [], []
    for formulation, group in rows.groupby("formulation"):
        best = group.loc[group["metric_aligned_from_s"].fillna(float("inf")).idxmin()]
        aligned = best["metric_aligned_from_s"]
        parts.append(f"{formulation} within 1 deg from {_g(aligned)} s of {_g(best['metric_duration_s'])} s "
                     f"(mean axis error {_g(best['metric_mean_axis_error_deg'])} deg)")
        turned.append(bool(aligned <= 0.5 * best["metric_duration_s"]))
    return (f"initial axis error {_g(initial)} deg; " + "; ".join(parts),
            bool(initial >= 10.0 and len(turned) == 2 and all(turned)))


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


ZHOU = "Zhou et al., stiffness modulation of mobile cable robots"

STIFFNESS_CLAIMS: list[Claim] = [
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
          "every (point, u) pair of directional-map (a 3 x 3 grid of +/-60 mm about the centre, u every 15 deg) "
          "reached: axis error at most 0.1 deg at kappa >= 1.01 in its best successful row",
          zhou_directional_map, cause=unreachable_directions),
]

PLANNING_CLAIMS: list[Claim] = [
    Claim("zhou-fig6-line-perpendicular", f"{ZHOU}, Sec. III-D, Fig. 6",
          "Along a line of travel the ellipse, not perpendicular at the start, gets aligned perpendicular to the line",
          "qualitative",
          "starting at least 10 deg off (line-directional's initial sliders), raw and rate-limited (from the initial "
          "sliders) within 1 deg of perpendicular from half the line or earlier to its end",
          zhou_line_perpendicular),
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
]
