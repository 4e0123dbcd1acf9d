"""The claims of Zhou et al. that the suite checks: stiffness shaping (Sections III, V) and
slider planning (Section IV).

Every check is ``check(frame, **thresholds)``: the keyword arguments are the thresholds
and readings the paper does not print, at the suite's defaults, so the claims table calls
``check(frame)`` and the sensitivity hook (:func:`sweep`) re-judges the same rows with one
keyword at a time set to an alternative. Nothing is re-solved.
"""

from __future__ import annotations

import inspect
import math

import numpy as np

from ocsuite.claims import fmt as _g
from ocsuite.claims import has_metrics as _has
from ocsuite.claims import rows_of as _rows
from ocsuite.claims import Claim, Sensitivity
from ocsuite.problems.cable_robot.report import MAP, REACHED_AXIS_ERROR_DEG, _name_values, directional_map
from ocsuite.problems.cable_robot.slider_planning import ALIGNED_DEG
from ocsuite.problems.cable_robot.stiffness_shaping import MIN_DIRECTIONAL_KAPPA

ISOTROPIC = ("smooth", "eq8")

# -- the thresholds the paper does not print (the suite's defaults) ---------------------------
NOT_ROUND_KAPPA = 1.05       # Fig. 4 "not round enough": kappa at least this
ROUND_KAPPA = 1.01           # Fig. 5 "close to a circle": kappa at most this
NOT_ISOTROPIC_KAPPA = 1.01   # Sec. III-E "strict isotropy is sacrificed": kappa above this
WIDER_FACTOR = 1.01          # Sec. V "wider range": eq. 10 optimum at least this factor higher
MISALIGNED_START_DEG = 10.0  # Fig. 6 "not perpendicular at the start": initial axis error at least this
ALIGNED_BY = 0.5             # Fig. 6: aligned (within ALIGNED_DEG) from this fraction of the line on
STEP_SLACK_MM = 1e-5         # eq. 11 step: within V_max dt plus the instance files' bounds_mm tolerance
ACCELERATION_SLACK = 1e-6    # Sec. IV-A: acceleration ratio within 1 plus this
FILTERED_OFF_MM = 1.0        # Sec. IV-A "unexpected task space movements": more than this off the path
RETIMED_ON_MM = 0.1          # ... and a retimed rate-limited path less than this off it
# Sec. IV-A "sacrificing the optimality": the loss of mean eq. 10 against raw
# (slider_planning.derive: 100 (1 - mean eq. 10 / the best verified raw row's), percent)
# must exceed what the verification tolerances alone could produce. A row counts as
# verified with every point's equilibrium within equilibrium_N = 1e-5 N and every slider
# and extension within bounds_mm = 1e-5 mm (slider_planning.toml). Over sampled feasible
# configurations near the eq. 10 optimum at points of the circle, eq. 10 changes by at most
# 0.0142 relative per mm of the six sliders together (L1 gradient), and cancelling a 1e-5 N
# residual moves an l_i1 by at most |P^+ r| / k_i; together at most 8.8e-5 % of a point's
# eq. 10 (so of the path's mean), i.e. 1.8e-4 % between two rows each at the edge of the
# tolerances (ipopt's tol 1e-8 on the O(1)-scaled objective adds about 1e-5 %). The floor is
# ten times that, 0.002 %; :func:`tolerance_loss_bound_pct` recomputes the bound and
# tests/test_cable_robot_claims.py keeps the floor at least ten times above it.
OPTIMALITY_FLOOR_PCT = 0.002


# -- sensitivity: one pattern for every claim -----------------------------------------------------
def sweep(check, *choices):
    """The sensitivity hook of ``check(frame, **keywords)``.

    Each choice is (what the paper leaves open, the check's keyword, [(label, value), ...])
    with the check's default among the values exactly once. The hook re-judges the frame
    once per alternative, every other keyword at its default. A check may answer None for
    the verdict where the rows cannot decide it under that alternative."""
    defaults = {name: p.default for name, p in inspect.signature(check).parameters.items()
                if p.kind is p.KEYWORD_ONLY}
    for choice, keyword, alternatives in choices:
        if keyword not in defaults:
            raise ValueError(f"{check.__name__}: {choice}: no keyword {keyword!r}")
        if sum(value == defaults[keyword] for _, value in alternatives) != 1:
            raise ValueError(f"{check.__name__}: {choice}: the default {defaults[keyword]!r} must be one alternative")

    def hook(frame) -> list[Sensitivity]:
        out = []
        for choice, keyword, alternatives in choices:
            for label, value in alternatives:
                result = check(frame, **{keyword: value})
                out.append(Sensitivity(choice, label, "no rows" if result is None else result[0],
                                       None if result is None or result[1] is None else bool(result[1]),
                                       default=value == defaults[keyword]))
        return out

    return hook


def _all(verdicts) -> bool | None:
    """Three-valued 'and': False if any is False, None if any is undecided, else True."""
    verdicts = list(verdicts)
    return False if False in verdicts else (None if None in verdicts else True)


# -- Section III: one point ------------------------------------------------------------------------
def zhou_tension_rounder(frame, *, not_round=NOT_ROUND_KAPPA, rounder_by=0.0):
    rows = _rows(frame, "stiffness_shaping", "centre-isotropic-tension-only", formulations=ISOTROPIC)
    if not _has(rows, "kappa", "initial_kappa"):
        return None
    best, initial = rows["metric_kappa"].min(), rows["metric_initial_kappa"].iloc[0]
    return (f"kappa {_g(best)} against {_g(initial)} initially",
            bool(best < initial * (1.0 - rounder_by) and best >= not_round))


def zhou_full_isotropic(frame, *, round_kappa=ROUND_KAPPA):
    rows = _rows(frame, "stiffness_shaping", "centre-isotropic-full", formulations=ISOTROPIC)
    if not _has(rows, "kappa"):
        return None
    return (f"kappa {rows['metric_kappa'].min():.6f} (median over {len(rows)} rows {rows['metric_kappa'].median():.6f})",
            bool(rows["metric_kappa"].min() <= round_kappa))


def zhou_reconfiguration_beats_tension(frame, *, more_by=1.0):
    full = _rows(frame, "stiffness_shaping", "centre-isotropic-full", formulations=ISOTROPIC)
    tension = _rows(frame, "stiffness_shaping", "centre-isotropic-tension-only", formulations=ISOTROPIC)
    if not (_has(full, "kappa", "initial_kappa") and _has(tension, "kappa")):
        return None
    initial = full["metric_initial_kappa"].iloc[0]
    ratio = (initial - full["metric_kappa"].min()) / (initial - tension["metric_kappa"].min())
    return f"kappa reduced {_g(ratio)} times as much", bool(ratio > more_by)


def zhou_isotropy_traded(frame, *, not_isotropic=NOT_ISOTROPIC_KAPPA, higher_by=1.0):
    stiff = _rows(frame, "stiffness_shaping", "centre-max-stiffness-full", formulations=("eq10",))
    iso = _rows(frame, "stiffness_shaping", "centre-isotropic-full", formulations=ISOTROPIC)
    if not (_has(stiff, "max_stiffness_index", "kappa") and _has(iso, "max_stiffness_index")):
        return None
    best = stiff.loc[stiff["metric_max_stiffness_index"].idxmax()]
    index_iso = iso["metric_max_stiffness_index"].max()
    return (f"eq. 10 {_g(best['metric_max_stiffness_index'])} at kappa {_g(best['metric_kappa'])}, against "
            f"{_g(index_iso)} for the isotropic optimum",
            bool(best["metric_max_stiffness_index"] > higher_by * index_iso and best["metric_kappa"] > not_isotropic))


def zhou_redundancy_wider(frame, *, factor=WIDER_FACTOR):
    full = _rows(frame, "stiffness_shaping", "centre-max-stiffness-full", formulations=("eq10",))
    tension = _rows(frame, "stiffness_shaping", "centre-max-stiffness-tension-only", formulations=("eq10",))
    if not (_has(full, "max_stiffness_index") and _has(tension, "max_stiffness_index")):
        return None
    a, b = full["metric_max_stiffness_index"].max(), tension["metric_max_stiffness_index"].max()
    return f"eq. 10 {_g(a)} with every slider, {_g(b)} with tensions only ({100 * (a / b - 1):+.1f}%)", bool(a > factor * b)


def map_pairs(frame, axis_error_deg=REACHED_AXIS_ERROR_DEG, min_kappa=MIN_DIRECTIONAL_KAPPA):
    """The eq. 9 map's (point, u) pairs (report.directional_map: the best row's axis error
    and kappa), ``reached`` re-judged: some successful row within ``axis_error_deg`` at
    kappa >= ``min_kappa``. At the defaults it is directional_map's own ``reached``."""
    pairs = directional_map(frame)
    if pairs is None:
        return None
    good = _rows(frame, "stiffness_shaping", f"{MAP}/*", formulations=("squared", "eq9"))
    if {"metric_axis_error_deg", "metric_kappa"} <= set(good.columns):
        good = good[(good["metric_axis_error_deg"] <= axis_error_deg) & (good["metric_kappa"] >= min_kappa)]
    else:
        good = good.iloc[0:0]
    reached = {tuple(_name_values(name)[k] for k in ("x", "y", "u")) for name in good["instance"]}
    pairs["reached"] = [(x, y, u) in reached for x, y, u in zip(pairs["x"], pairs["y"], pairs["u"])]
    return pairs


def zhou_directional_map(frame, *, axis_error_deg=REACHED_AXIS_ERROR_DEG, min_kappa=MIN_DIRECTIONAL_KAPPA):
    pairs = map_pairs(frame, axis_error_deg, min_kappa)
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
    # no model variant removes the cause here, so the note says what was measured, not "cause"
    text = (f"cause not established (no experiment removes it); measured on the model, independent of the solvers: over "
            f"sampled feasible configurations (every l_i2 on "
            f"a 10 mm grid, eq. 1's tensions along their feasible line) {len(far)} of the map's {len(instances)} pairs "
            f"have no configuration within 1 deg of perpendicular, at {len({p for p, _, _ in far})} of its "
            f"{len(samples)} points; at the centre the major axis stays within [{start:.0f}, {end:.0f}] deg")
    if centre:
        text += (", so u = " + ", ".join(f"{u:g}" for u, _ in centre) + " deg stay "
                 f"{min(e for _, e in centre):.1f} to {max(e for _, e in centre):.1f} deg off")
    return text


# -- Section IV: along a path ------------------------------------------------------------------------
def _turned(aligned: float, duration: float, by: float, band: float) -> bool | None:
    """Aligned within ``band`` from ``by`` of the line on, from the row's time for ALIGNED_DEG.

    The rows carry only the time from which every point is within ALIGNED_DEG. A wider band
    is reached no later (the points off it are among those off ALIGNED_DEG), so a "yes" at
    ALIGNED_DEG implies "yes"; a narrower one no earlier, so a "no" implies "no"; anything
    else the rows cannot decide (None)."""
    at_default = bool(aligned <= by * duration)  # NaN (off at the end) compares False
    if band == ALIGNED_DEG or (band > ALIGNED_DEG and at_default) or (band < ALIGNED_DEG and not at_default):
        return at_default
    return None


def zhou_line_perpendicular(frame, *, misaligned_start_deg=MISALIGNED_START_DEG, aligned_by=ALIGNED_BY,
                            band_deg=ALIGNED_DEG):
    rows = _rows(frame, "slider_planning", "line-directional", formulations=("raw", "rate-limited"))
    if not _has(rows, "mean_axis_error_deg", "initial_axis_error_deg", "aligned_from_s", "duration_s"):
        return None
    initial = rows["metric_initial_axis_error_deg"].min()
    parts, turned = [], []
    for formulation, group in rows.groupby("formulation"):
        best = group.loc[group["metric_aligned_from_s"].fillna(float("inf")).idxmin()]
        aligned = best["metric_aligned_from_s"]
        parts.append(f"{formulation} within {ALIGNED_DEG:g} deg from {_g(aligned)} s of {_g(best['metric_duration_s'])} s "
                     f"(mean axis error {_g(best['metric_mean_axis_error_deg'])} deg)")
        turned.append(_turned(aligned, best["metric_duration_s"], aligned_by, band_deg))
    text = f"initial axis error {_g(initial)} deg; " + "; ".join(parts)
    if band_deg != ALIGNED_DEG:
        text += f" (a {band_deg:g} deg band judged from the {ALIGNED_DEG:g} deg times where they decide it)"
    if not (initial >= misaligned_start_deg and len(turned) == 2):
        return text, False
    return text, _all(turned)


def zhou_raw_jerky(frame, *, v_max_scale=1.0):
    rows = _rows(frame, "slider_planning", "circle-360", formulations=("raw",))
    if not _has(rows, "largest_step_mm", "step_limit_mm"):
        return None
    step, limit = rows["metric_largest_step_mm"], v_max_scale * rows["metric_step_limit_mm"]
    return (f"largest step {_g(step.min())} mm (smallest over {len(rows)} rows) against the {_g(limit.iloc[0])} mm a "
            "rate-limited step may take", bool((step > limit).all()))


def zhou_rate_limited(frame, *, variation_ratio=1.0, within_acceleration=False):
    limited = _rows(frame, "slider_planning", "circle-360", formulations=("rate-limited",))
    raw = _rows(frame, "slider_planning", "circle-360", formulations=("raw",))
    if not (_has(limited, "largest_step_mm", "total_variation_mm") and _has(raw, "total_variation_mm")):
        return None
    within = (limited["metric_largest_step_mm"] <= limited["metric_step_limit_mm"] + STEP_SLACK_MM).all()
    tv, tv_raw = limited["metric_total_variation_mm"].median(), raw["metric_total_variation_mm"].median()
    text = (f"largest step {_g(limited['metric_largest_step_mm'].max())} mm (limit {_g(limited['metric_step_limit_mm'].iloc[0])}); "
            f"total variation {_g(tv)} mm against {_g(tv_raw)} raw")
    ok = bool(within and tv < variation_ratio * tv_raw)
    if within_acceleration:
        if "metric_acceleration_limit_ratio" not in limited or limited["metric_acceleration_limit_ratio"].isna().all():
            return text + "; no acceleration ratio", None
        ratio = limited["metric_acceleration_limit_ratio"].max()
        text += f"; waypoint acceleration up to {_g(ratio)} x A_max"
        ok = ok and bool(ratio <= 1.0 + ACCELERATION_SLACK)
    return text, ok


def tolerance_loss_bound_pct(equilibrium_N: float, bounds_mm: float, points: int = 12, keep: int = 30) -> float:
    """The largest change (percent) of one point's eq. 10 that answers passing the given
    verification tolerances can show over exact ones, over the ``keep`` best of the sampled
    feasible configurations (``stiffness_shaping.sampled_configurations``, 20 mm grid) at
    ``points`` points of the 60 mm circle: |grad eq. 10| (L1 over the six sliders, per mm)
    times ``bounds_mm``, plus the l_i1 moves (|P^+ r| / k_i) that cancel an ``equilibrium_N``
    residual r. Model only; the bound behind OPTIMALITY_FLOOR_PCT."""
    from ocsuite.problems.cable_robot import stiffness_shaping as ss
    from ocsuite.problems.cable_robot.model import CableRobot

    robot = CableRobot.from_paper()

    def index(l, p):
        lam = np.linalg.eigvalsh(robot.stiffness_batch(l, p))
        return lam[:, 0] ** 2 * lam[:, 1] ** 2 / (lam[:, 0] ** 2 + lam[:, 1] ** 2)

    worst, h = 0.0, 1e-5
    for angle in math.pi + 2.0 * math.pi * np.arange(points) / points:
        p = 60.0 * np.array([math.cos(angle), math.sin(angle)])
        configurations, _ = ss.sampled_configurations(robot, p, step_mm=20.0)
        values = index(configurations, p)
        best = np.argsort(values)[-keep:]
        l, value = configurations[best], values[best]
        grad = np.zeros((len(l), 3, 2))
        for i in range(3):
            for j in range(2):
                dl = np.zeros((3, 2))
                dl[i, j] = h
                grad[:, i, j] = np.abs(index(l + dl, p) - index(l - dl, p)) / (2.0 * h * value)
        _, ux, uy, _, _ = robot._cables_batch(l, np.broadcast_to(p, (len(l), 2)))
        per_newton = np.linalg.norm(np.linalg.pinv(np.stack([ux, uy], axis=1)), axis=2) / robot.spring_rates
        bound = grad.sum(axis=(1, 2)) * bounds_mm + np.sum(grad[:, :, 0] * per_newton, axis=1) * equilibrium_N
        worst = max(worst, float(bound.max()))
    return 100.0 * worst


def zhou_optimality_sacrificed(frame, *, floor_pct=OPTIMALITY_FLOOR_PCT, above_raw_spread=False):
    rows = _rows(frame, "slider_planning", "circle-360", formulations=("rate-limited", "transcription"))
    if not _has(rows, "loss_vs_raw_pct"):
        return None
    loss = rows["metric_loss_vs_raw_pct"].dropna()
    text = f"loss of mean eq. 10 against raw {_g(loss.min())}% to {_g(loss.max())}% over {len(loss)} rows"
    floor = floor_pct
    if above_raw_spread:
        raw = _rows(frame, "slider_planning", "circle-360", formulations=("raw",))
        if not _has(raw, "loss_vs_raw_pct"):
            return text + "; no raw losses", None
        spread = raw["metric_loss_vs_raw_pct"].max()
        text += f"; raw rows lose up to {_g(spread)}% against the best raw row"
        floor = max(floor, spread)
    return text, bool((loss > floor).all())


def zhou_acceleration_addable(frame, *, acceleration_slack=ACCELERATION_SLACK, smoother_than_velocity_only=False):
    every = _rows(frame, "slider_planning", "circle-360-accel", formulations=("rate-limited",), successful=False)
    if every.empty:
        return None
    ok = every[every["success"]]
    if "metric_failed_points" in every:
        failed = every["metric_failed_points"].dropna()
        text = f"{len(ok)} of {len(every)} rows successful; failed points per row {_g(failed.min())} to {_g(failed.max())}"
    else:
        text = f"{len(ok)} of {len(every)} rows successful"
    good = ok[(ok.get("metric_failed_points", 0) == 0)
              & (ok.get("metric_acceleration_limit_ratio", 0) <= 1 + acceleration_slack) & ok["success"]]
    if not smoother_than_velocity_only:
        return text, bool(len(good))
    plain = _rows(frame, "slider_planning", "circle-360", formulations=("rate-limited",))
    if not (_has(plain, "acceleration_limit_ratio") and _has(good, "acceleration_limit_ratio")):
        return text + "; no velocity-only rows to compare", None if len(good) else False
    a, b = good["metric_acceleration_limit_ratio"].min(), plain["metric_acceleration_limit_ratio"].min()
    return text + f"; peak acceleration {_g(a)} x A_max against {_g(b)} x with the velocity limit only", bool(a < b)


def zhou_joint_filter_deviates(frame, *, filtered_off_mm=FILTERED_OFF_MM, retimed_on_mm=RETIMED_ON_MM):
    ruckig = _rows(frame, "slider_planning", "circle-360", formulations=("raw",), smoother="ruckig")
    toppra = _rows(frame, "slider_planning", "circle-360", formulations=("rate-limited",), smoother="toppra")
    if not (_has(ruckig, "path_deviation_max_mm") and _has(toppra, "path_deviation_max_mm")):
        return None
    a, b = ruckig["metric_path_deviation_max_mm"].min(), toppra["metric_path_deviation_max_mm"].max()
    return (f"end-effector off the path by at least {_g(a)} mm with Ruckig through the raw joint waypoints; at most "
            f"{_g(b)} mm retiming the rate-limited path with TOPP-RA", bool(a > filtered_off_mm and b < retimed_on_mm))


# -- the claims -------------------------------------------------------------------------------------
ZHOU = "Zhou et al., stiffness modulation of mobile cable robots"

STIFFNESS_CLAIMS: list[Claim] = [
    Claim("zhou-fig4-tension-rounder", f"{ZHOU}, Sec. III-C, Fig. 4",
          "Tensions alone (l_i1) make the ellipse rounder than the initial configuration, but not round",
          "qualitative", f"kappa (eq. 8) below the initial kappa and at least {NOT_ROUND_KAPPA:g}", zhou_tension_rounder,
          scope="paper", sensitivity=sweep(
              zhou_tension_rounder,
              ("'not round enough' (kappa floor)", "not_round",
               [("kappa >= 1.02", 1.02), ("kappa >= 1.05", 1.05), ("kappa >= 1.1", 1.1), ("kappa >= 1.2", 1.2)]),
              ("'more round than the initial configuration'", "rounder_by",
               [("any kappa below the initial", 0.0), ("at least 1% below", 0.01), ("at least 5% below", 0.05)]))),
    Claim("zhou-fig5-full-isotropic", f"{ZHOU}, Sec. III-C, Fig. 5",
          "With the base sliders l_i2 free too, the ellipse becomes close to a circle (isotropic)",
          "kappa close to 1", f"kappa (eq. 8) at most {ROUND_KAPPA:g}", zhou_full_isotropic,
          scope="paper", sensitivity=sweep(
              zhou_full_isotropic,
              ("'close to a circle' (kappa ceiling)", "round_kappa",
               [("kappa <= 1.001", 1.001), ("kappa <= 1.01", 1.01), ("kappa <= 1.05", 1.05)]))),
    Claim("zhou-sec3c-reconfiguration", f"{ZHOU}, Sec. III-C",
          "Base reconfiguration shapes stiffness more than internal force regulation only",
          "qualitative", "kappa (eq. 8) reduction with every slider over that with tensions only > 1",
          zhou_reconfiguration_beats_tension, scope="paper", sensitivity=sweep(
              zhou_reconfiguration_beats_tension,
              ("'more significant' (reduction ratio)", "more_by",
               [("ratio > 1", 1.0), ("ratio > 1.5", 1.5), ("ratio > 2", 2.0)]))),
    Claim("zhou-sec3e-isotropy-traded", f"{ZHOU}, Sec. III-E, eq. 10",
          "Strict isotropy is sacrificed for higher stiffness", "qualitative",
          f"eq. 10 optimum above the isotropic optimum's eq. 10, at kappa > {NOT_ISOTROPIC_KAPPA:g}", zhou_isotropy_traded,
          scope="paper", sensitivity=sweep(
              zhou_isotropy_traded,
              ("'strict isotropy is sacrificed' (kappa floor)", "not_isotropic",
               [("kappa > 1.001", 1.001), ("kappa > 1.01", 1.01), ("kappa > 1.05", 1.05)]),
              ("'higher stiffness' (eq. 10 margin)", "higher_by",
               [("any eq. 10 gain", 1.0), ("eq. 10 at least 1% higher", 1.01), ("at least 10% higher", 1.1)]))),
    Claim("zhou-sec5-redundancy-wider", f"{ZHOU}, Sec. V",
          "Kinematic redundancy gives a wider range of stiffness than internal tensions alone", "qualitative",
          f"eq. 10 optimum with every slider > {WIDER_FACTOR:g} x with tensions only", zhou_redundancy_wider,
          scope="paper", sensitivity=sweep(
              zhou_redundancy_wider,
              ("'wider range' (eq. 10 factor)", "factor",
               [("> 1 x", 1.0), ("> 1.01 x", 1.01), ("> 1.05 x", 1.05), ("> 1.1 x", 1.1)]))),
    # The suite's extension: eq. 9 says the axis can be turned to a given u; Fig. 6 shows one
    # example (zhou-fig6-line-perpendicular). Every u on a grid of points is the suite's question.
    Claim("zhou-sec3d-directional", f"{ZHOU}, Sec. III-D, eq. 9",
          "Suite extension of eq. 9: the major axis can be turned perpendicular to every direction u at every "
          "point of a grid", "|v^T u| = 0",
          f"suite extension of eq. 9 (the paper shows one example, Fig. 6): every (point, u) pair of directional-map "
          f"(a 3 x 3 grid of +/-60 mm about the centre, u every 15 deg) reached: axis error at most "
          f"{REACHED_AXIS_ERROR_DEG:g} deg at kappa >= {MIN_DIRECTIONAL_KAPPA:g} in some successful row",
          zhou_directional_map, cause=unreachable_directions, scope="robustness", sensitivity=sweep(
              zhou_directional_map,
              ("'perpendicular' (axis-error tolerance)", "axis_error_deg",
               [("0.01 deg", 0.01), ("0.1 deg", 0.1), ("1 deg", 1.0)]),
              ("'a major axis' (kappa floor; verify refuses directional answers below 1.01, so looser is not judged)",
               "min_kappa", [("kappa >= 1.01", 1.01), ("kappa >= 1.05", 1.05), ("kappa >= 1.1", 1.1)]))),
]

PLANNING_CLAIMS: list[Claim] = [
    Claim("zhou-fig6-line-perpendicular", f"{ZHOU}, Sec. III-D, eq. 9, Fig. 6",
          "Along a line of travel the ellipse, not perpendicular at the start, gets aligned perpendicular to the line",
          "qualitative",
          f"starting at least {MISALIGNED_START_DEG:g} deg off (line-directional's initial sliders), raw and "
          f"rate-limited (from the initial sliders) within {ALIGNED_DEG:g} deg of perpendicular from half the line "
          "or earlier to its end",
          zhou_line_perpendicular, scope="paper", sensitivity=sweep(
              zhou_line_perpendicular,
              ("'not perpendicular at the start' (initial axis error)", "misaligned_start_deg",
               [(">= 5 deg", 5.0), (">= 10 deg", 10.0), (">= 45 deg", 45.0),
                (">= 80 deg (major axis along the travel, a reading of Fig. 6's start)", 80.0)]),
              ("'gets aligned' (from which part of the line on)", "aligned_by",
               [("from a quarter of the line", 0.25), ("from half the line", 0.5),
                ("from three quarters", 0.75), ("by the end", 1.0)]),
              ("'perpendicular' (alignment band)", "band_deg",
               [("0.5 deg", 0.5), ("1 deg", 1.0), ("2 deg", 2.0), ("5 deg", 5.0)]))),
    Claim("zhou-fig7-raw-jerky", f"{ZHOU}, Sec. IV, Fig. 7",
          "Per-point optima give a jerky slider trajectory", "qualitative",
          "every raw row steps further than the rate limit V_max dt allows (circle-360)", zhou_raw_jerky,
          scope="paper", sensitivity=sweep(
              zhou_raw_jerky,
              ("V_max (not printed; the step a slider may take)", "v_max_scale",
               [("0.5 x the instance file's", 0.5), ("the instance file's", 1.0), ("2 x", 2.0), ("4 x", 4.0)]))),
    Claim("zhou-fig8-rate-limited", f"{ZHOU}, Sec. IV-A, eq. 11, Fig. 8",
          "Rate limits in the optimisation give a smooth, implementable trajectory", "V_max not printed",
          "largest step within V_max dt (eq. 11), total variation below raw's (circle-360)", zhou_rate_limited,
          scope="paper", sensitivity=sweep(
              zhou_rate_limited,
              ("'smooth' (total variation against raw)", "variation_ratio",
               [("below raw's", 1.0), ("at least 10% below", 0.9), ("at most half", 0.5)]),
              ("'implementable' (which limits)", "within_acceleration",
               [("eq. 11's velocity limit", False), ("also the acceleration limit (A_max, not printed)", True)]))),
    Claim("zhou-sec4a-optimality-sacrificed", f"{ZHOU}, Sec. IV-A",
          "The physical limits sacrifice optimality (the result is locally optimal)",
          f"qualitative (loss > 0; the suite: > {OPTIMALITY_FLOOR_PCT:g}%)",
          f"loss of mean eq. 10 against raw above {OPTIMALITY_FLOOR_PCT:g}% on every rate-limited and transcription row (circle-360): "
          f"ten times the 2e-4% that the verification tolerances (1e-5 N, 1e-5 mm) could move it between two rows",
          zhou_optimality_sacrificed, scope="paper", sensitivity=sweep(
              zhou_optimality_sacrificed,
              ("'sacrificing the optimality' (loss floor, % of mean eq. 10)", "floor_pct",
               [("any positive loss", 0.0), ("the tolerance bound itself (0.0002%)", 0.0002),
                (f"ten times the bound ({OPTIMALITY_FLOOR_PCT:g}%)", OPTIMALITY_FLOOR_PCT),
                ("a hundred times the bound (0.02%)", 0.02)]),
              ("against the raw sequence's own local optima", "above_raw_spread",
               [("no", False), ("also above the largest loss of a raw row against the best raw row", True)]))),
    Claim("zhou-sec4a-acceleration", f"{ZHOU}, Sec. IV-A",
          "Acceleration constraints may be added for more smoothness", "qualitative",
          "some circle-360-accel row successful with no failed point and within A_max", zhou_acceleration_addable,
          scope="paper", sensitivity=sweep(
              zhou_acceleration_addable,
              ("acceleration ratio slack", "acceleration_slack", [("0", 0.0), ("1e-6", 1e-6), ("1e-3", 1e-3)]),
              ("'more smoothness'", "smoother_than_velocity_only",
               [("feasible with the limit", False),
                ("and a lower peak acceleration than circle-360's rate-limited rows", True)]))),
    # paper: the sentence and the circle are the paper's; Ruckig and TOPP-RA are the suite's
    # instruments for "filtering in joint space" and for retiming the optimised path
    Claim("zhou-sec4a-joint-filter", f"{ZHOU}, Sec. IV-A",
          "Filtering in joint space may give unexpected task-space motion (limits belong in the optimisation)",
          "qualitative",
          f"every Ruckig-filtered raw row > {FILTERED_OFF_MM:g} mm off the path; every TOPP-RA-retimed rate-limited "
          f"row < {RETIMED_ON_MM:g} mm",
          zhou_joint_filter_deviates, scope="paper", sensitivity=sweep(
              zhou_joint_filter_deviates,
              ("'unexpected task space movements' (path deviation)", "filtered_off_mm",
               [("> 0.5 mm", 0.5), ("> 1 mm", 1.0), ("> 2 mm", 2.0), ("> 5 mm", 5.0)]),
              ("'follows the path' (retimed deviation)", "retimed_on_mm",
               [("< 0.01 mm", 0.01), ("< 0.1 mm", 0.1), ("< 1 mm", 1.0)]))),
]
