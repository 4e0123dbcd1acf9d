"""Trajectory-constrained slider planning (Zhou et al., Section IV): Figs. 7-8 claims."""

import dataclasses

import numpy as np
import pytest

from ocsuite import registry
from ocsuite.benchmarks.cli import main
from ocsuite.problems.cable_robot import slider_planning as sp
from ocsuite.problems.instances import bundled_file, load_instance_file

FILE = bundled_file("slider_planning.toml")


@pytest.fixture(scope="module")
def plans():
    return {inst.name: inst for inst in load_instance_file(FILE)}


def solve(instance, formulation, backend):
    built = registry.get_backend(backend).build(sp.build(instance, formulation), "default")
    result = built.solve(sp.data(instance, formulation))
    return result, sp.verify(instance, formulation, result.x)


@pytest.fixture(scope="module")
def circle(plans):
    """circle-360, every formulation solved with Ipopt."""
    inst = plans["circle-360"]
    return inst, {f: solve(inst, f, b) for f, b in (("raw", "casadi-ipopt"), ("rate-limited", "casadi-ipopt"),
                                                     ("transcription", "casadi-ipopt"))}


def test_circle_starts_at_minus_60_and_runs_counter_clockwise(plans):
    points, tangents, closed = sp.path_points(plans["circle-360"].data["path"], 360)
    assert closed and np.allclose(points[0], [-60.0, 0.0])
    assert np.allclose(np.linalg.norm(points, axis=1), 60.0)
    assert points[1][1] < 0  # from (-60, 0) counter-clockwise goes down first
    assert points[0][0] * points[1][1] - points[0][1] * points[1][0] > 0
    assert np.allclose(np.einsum("ij,ij->i", points, tangents), 0.0)
    assert sp.time_step(plans["circle-360"]) == pytest.approx(0.1)


@pytest.mark.slow
def test_raw_jumps_limited_formulations_keep_the_step_limit(circle):
    inst, results = circle
    limit = inst.data["limits"]["max_velocity_mm_s"] * sp.time_step(inst)
    raw = results["raw"][1]
    assert raw.verified and raw.metrics["failed_points"] == 0
    assert raw.metrics["largest_step_mm"] > 5 * limit
    for formulation in ("rate-limited", "transcription"):
        check = results[formulation][1]
        assert check.verified, formulation
        assert check.metrics["largest_step_mm"] <= limit + inst.data["tolerances"]["bounds_mm"]
        assert check.metrics["total_variation_mm"] < raw.metrics["total_variation_mm"]
    # the transcription also holds the acceleration limit on its waypoints
    assert results["transcription"][1].metrics["acceleration_limit_ratio"] <= 1.0 + 1e-6


@pytest.mark.slow
def test_rate_limits_cost_little_stiffness(circle):
    _, results = circle
    raw = results["raw"][1].metrics["mean_max_stiffness_index"]
    for formulation in ("rate-limited", "transcription"):
        assert results[formulation][1].metrics["mean_max_stiffness_index"] >= 0.95 * raw


@pytest.mark.slow
def test_toppra_keeps_limits_and_the_circle(circle):
    inst, results = circle
    result, _ = results["rate-limited"]
    motion = sp.motion(inst, "rate-limited", result.x)
    trajectory = registry.get_smoother("toppra").smooth(motion)
    scores = sp.score_motion(inst, "rate-limited", result.x, trajectory)
    assert scores["velocity_limit_ratio"] <= 1.01
    assert scores["acceleration_limit_ratio"] <= 1.01
    assert scores["path_deviation_max_mm"] <= 0.1
    assert scores["forward_failures"] == 0
    # the geometric path is kept: the samples pass through the first and last waypoints
    assert np.allclose(trajectory.position[0], motion.waypoints[0], atol=1e-6)
    assert np.allclose(trajectory.position[-1], motion.waypoints[-1], atol=1e-6)
    assert np.allclose(np.diff(trajectory.t)[:-1], 1.0 / inst.data["sample_rate_hz"])


@pytest.mark.slow
def test_ruckig_follows_the_waypoints_jerk_limited(circle):
    inst, results = circle
    result, _ = results["rate-limited"]
    motion = sp.motion(inst, "rate-limited", result.x)
    trajectory = registry.get_smoother("ruckig").smooth(motion)
    scores = sp.score_motion(inst, "rate-limited", result.x, trajectory)
    for name in ("velocity", "acceleration"):
        assert scores[f"{name}_limit_ratio"] <= 1.0 + 1e-6
    assert scores["jerk_limit_ratio"] <= 1.0 + 1e-3
    assert np.allclose(trajectory.position[-1], motion.waypoints[-1], atol=1e-6)
    assert np.isfinite(scores["path_deviation_max_mm"]) and scores["duration_s"] > 0


def test_fatrop_answer_checked_by_the_model(plans):
    inst = plans["circle-36"]
    result, check = solve(inst, "transcription", "casadi-fatrop")
    _, reference = solve(inst, "transcription", "casadi-ipopt")
    assert check.verified and result.status == "optimal"
    assert check.objective == pytest.approx(reference.objective, rel=1e-4)


def _stage_windows(inst):
    """Columns (start, end) of stage k's variables (x_k, u_k) and of x_{k+1}: 12 + 6 a stage."""
    count = inst.data["point_count"]
    return [(18 * k, 18 * k + 18 if k < count - 1 else 18 * k + 12) for k in range(count)]


def test_transcription_jacobian_is_a_staircase_in_stage_order(plans):
    """The structure fatrop and hpipm rely on: per stage, 12 gap-closing rows x_{k+1} -
    F(x_k, u_k) (coefficient +1 on x_{k+1}, nothing of a later stage), then 5 path rows on
    x_k alone; no row reaches back to an earlier stage (nothing closes the circle)."""
    import casadi as ca

    inst = plans["circle-36"]
    nlp = sp.build(inst, "transcription")
    jac = ca.Function("j", [nlp.x, nlp.p], [ca.jacobian(nlp.g, nlp.x)])
    J = np.asarray(jac(np.zeros(nlp.x.numel()), sp.data(inst, "transcription").p))
    sparsity = ca.jacobian(nlp.g, nlp.x).sparsity()
    rows = [set() for _ in range(sparsity.size1())]
    for r, c in zip(*sparsity.get_triplet()):
        rows[r].add(c)
    windows, r = _stage_windows(inst), 0
    for k, (start, end) in enumerate(windows):
        if k < len(windows) - 1:
            for i in range(12):  # gap-closing: x_k, u_k and exactly one entry of x_{k+1}
                assert min(rows[r]) >= start and max(rows[r]) == end + i and J[r, end + i] == 1.0
                r += 1
        for _ in range(5):  # equilibrium (2), extensions (3): stage k's sliders only
            assert rows[r] and min(rows[r]) >= start and max(rows[r]) < start + 6
            r += 1
    assert r == sparsity.size1() and nlp.kind == "ocp"


@pytest.mark.skipif(not registry.get_backend("casadi-fatrop").available(), reason="fatrop not in this CasADi")
def test_fatrop_detects_one_stage_per_path_point(plans):
    from ocsuite.solvers.casadi_nlp import PROFILES, CasadiSolver

    inst = plans["circle-36"]
    options = {**PROFILES["default"].options["fatrop"], "fatrop.max_iter": 1}
    built = CasadiSolver("fatrop", "fatrop", sp.build(inst, "transcription"), options)
    built.solve(sp.data(inst, "transcription"))
    stats = built.solver.stats()
    assert stats["N"] == 35
    assert list(stats["nx"]) == [12] * 36 and list(stats["nu"]) == [6] * 35 + [0]
    assert list(stats["ng"]) == [5] * 36


@pytest.mark.slow
def test_unreachable_points_are_counted_not_fatal(plans):
    base = plans["circle-36"]
    wide = dataclasses.replace(base, data={**base.data, "path": {**base.data["path"], "radius_mm": 200.0}})
    result, check = solve(wide, "raw", "casadi-ipopt")
    assert result.status == "infeasible"
    assert 0 < check.metrics["failed_points"] < 36
    assert not check.verified


def test_loss_against_raw_is_derived_from_the_rows():
    import pandas as pd

    frame = pd.DataFrame({
        "problem": ["slider_planning"] * 3, "instance": ["c"] * 3,
        "formulation": ["raw", "raw", "rate-limited"], "verified": [True, True, True],
        "metric_mean_max_stiffness_index": [0.9, 1.0, 0.97],
    })
    out = sp.derive(frame)
    assert out["metric_loss_vs_raw_pct"].tolist() == pytest.approx([10.0, 0.0, 3.0])


GOOD = FILE.read_text()


@pytest.mark.parametrize("change, expected", [
    (("max_velocity_mm_s = 50.0", "max_velocity_mm_s = 0.0"), "limits.max_velocity_mm_s: expected a value > 0"),
    (("max_jerk_mm_s3 = 2500.0", "max_jerk_mm_s3 = -1.0"), "limits.max_jerk_mm_s3: expected a value > 0"),
    (("point_count = 36\n", "point_count = 0\n"), "instance[2].point_count: expected a value >= 2, got 0"),
    (("radius_mm = 60.0", "radius_mm = 300.0"), "the path leaves the workspace"),
    (("duration_s = 8.0", "duration_s = nan"), "instance[3].duration_s: expected a finite number"),
    (('formulations = ["rate-limited"]', 'formulations = ["smooth"]'), "instance[1].formulations[0]: expected one of"),
])
def test_bad_planning_data_is_refused(tmp_path, capsys, change, expected):
    bad = tmp_path / "bad.toml"
    bad.write_text(GOOD.replace(*change))
    code = main(["run", "--problem-file", str(bad), "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert expected in err and str(bad) in err
    assert not (tmp_path / "run").exists()


def test_the_braking_limit_stops_in_time():
    """v = a (sqrt(1 + 2 D / a) - 1) solves v^2 / (2 a) + v = D, and braking by a a step from
    it stops within D (the discrete braking distance is below v^2 / (2 a))."""
    a = 0.25
    for room in (0.0, 0.1, 3.0, 40.0):
        v = float(sp.braking_step(room, a))
        assert v * v / (2 * a) + v == pytest.approx(room)
        travelled, speed = v, v
        while speed > 0:
            speed -= a
            travelled += max(speed, 0.0)
        assert travelled <= room + 1e-12


def test_acceleration_limited_circle_has_no_failed_point(plans):
    """With the braking limit the greedy sequence never meets an empty box: every point of
    circle-360-accel is solved and verified, within the step and acceleration bounds."""
    result, check = solve(plans["circle-360-accel"], "rate-limited", "casadi-sqpmethod")
    assert result.status == "optimal" and check.verified
    assert check.metrics["failed_points"] == 0
    assert check.metrics["acceleration_violation"] <= 1e-9 and check.metrics["step_violation_mm"] <= 1e-9


def test_the_line_starts_misaligned_and_the_path_turns_it(plans):
    """Fig. 6: the initial sliders hold the line's start with the major axis 30 deg off the
    perpendicular; raw turns it at once, rate-limited (from the initial sliders) within V_max dt a step."""
    inst = plans["line-directional"]
    robot = sp.robot_of(inst)
    start = np.asarray(inst.data["initial_sliders_mm"], dtype=float)
    assert np.linalg.norm(robot.net_force(start, [-80.0, 0.0])) < 0.01
    _, raw = solve(inst, "raw", "casadi-ipopt")
    result, limited = solve(inst, "rate-limited", "casadi-ipopt")
    for check in (raw, limited):
        assert check.verified and check.metrics["initial_axis_error_deg"] == pytest.approx(30.0, abs=0.1)
    assert raw.metrics["aligned_from_s"] == 0.0 and raw.metrics["mean_axis_error_deg"] < 1e-3
    first = result.x[:6]
    assert np.max(np.abs(first - start.reshape(-1))) <= limited.metrics["step_limit_mm"] + 1e-6
    assert limited.metrics["largest_step_mm"] <= limited.metrics["step_limit_mm"] + 1e-5
    assert 0.0 < limited.metrics["aligned_from_s"] <= 4.0
    errors = [sp.single.stiffness_metrics(K, np.array([1.0, 0.0]))["axis_error_deg"]
              for K in (robot.stiffness(l.reshape(3, 2), p) for l, p in
                        zip(limited.artifacts["sliders"], limited.artifacts["points"]))]
    assert errors[0] > 20.0 and max(errors[int(limited.metrics["aligned_from_s"] / 0.1):]) <= 1.0


def test_rate_limit_from_initial_is_refused_with_the_transcription(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(GOOD.replace('formulations = ["raw", "rate-limited"]\n', ""))
    code = main(["run", "--problem-file", str(bad), "--out", str(tmp_path / "run")])
    assert code == 2 and "instance[3].rate_limit_from_initial: only for the sequences" in capsys.readouterr().err
