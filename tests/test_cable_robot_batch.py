"""The batched kinetostatics and verification of the cable robot against the
sample-by-sample reference: the model's single-configuration methods, and the
previous per-point loops of the problems' verify / score_motion, kept here."""

import dataclasses
import math

import numpy as np
import pytest

from ocsuite import registry
from ocsuite.problems.cable_robot import slider_planning as sp
from ocsuite.problems.cable_robot import stiffness_shaping as ss
from ocsuite.problems.cable_robot.model import CableRobot
from ocsuite.problems.instances import bundled_file, load_instance_file
from tests.test_cable_robot import random_equilibria

RTOL = 1e-9  # what the batched paths must keep of the sample-by-sample ones
FORWARD_TOL = 1e-10  # CableRobot.forward's default |F| tolerance, N


@pytest.fixture(scope="module")
def robot():
    return CableRobot.from_paper()


def close(a, b, rtol=RTOL, atol=0.0):
    np.testing.assert_allclose(np.asarray(a, float), np.asarray(b, float), rtol=rtol, atol=atol)


def close_positions(a, b):
    """End-effector positions (M, 2), relative to the largest coordinate (they pass through 0)."""
    close(a, b, atol=RTOL * np.abs(b).max())


# -- the model ---------------------------------------------------------------------------------
def test_batched_kinetostatics_equal_the_single_configuration_methods(robot):
    rng = np.random.default_rng(11)
    l = rng.uniform(40.0, 320.0, (64, 3, 2))
    x = rng.uniform(-100.0, 100.0, (64, 2))
    w = np.array([0.02, -0.01])
    # the same operations elementwise: equal up to the last bits
    close(robot.net_force_batch(l, x, w), [robot.net_force(a, b, w) for a, b in zip(l, x)], rtol=1e-12, atol=1e-15)
    close(robot.extensions_batch(l, x), [robot.extensions(a, b) for a, b in zip(l, x)], rtol=1e-12)
    close(robot.stiffness_batch(l, x), [robot.stiffness(a, b) for a, b in zip(l, x)], rtol=1e-12, atol=1e-15)
    # a flat (M, 6) slider array is read row by row, like the motions' samples
    close(robot.stiffness_batch(l.reshape(-1, 6), x), robot.stiffness_batch(l, x), rtol=0.0)


def test_forward_batch_runs_the_iteration_of_forward(robot):
    found = random_equilibria(robot, 24, seed=5)
    l = np.array([c[0] for c in found])
    rng = np.random.default_rng(6)
    guesses = np.array([c[1] for c in found]) + rng.uniform(-20.0, 20.0, (len(found), 2))
    x, converged = robot.forward_batch(l, guesses)
    assert converged.all()
    reference = [robot.forward(a, g) for a, g in zip(l, guesses)]
    close_positions(x, reference)  # the same iterates from the same guess
    assert np.all(np.linalg.norm(robot.net_force_batch(l, x), axis=1) <= FORWARD_TOL)


def test_forward_batch_flags_what_forward_raises_on(robot):
    l, _ = random_equilibria(robot, 1, seed=4)[0]
    x, converged = robot.forward_batch(np.stack([l, l]), [[0.0, 0.0], [150.0, 150.0]], max_iter=1)
    with pytest.raises(RuntimeError):
        robot.forward(l, [150.0, 150.0], max_iter=1)
    assert not converged[1] and np.isnan(x[1]).all()


def test_forward_path_stops_where_the_continuation_stops(robot):
    """Each sample is within tol of its equilibrium either way, about 1e-9 mm here; the
    batch reproduces the continuation's own stopping points, also on a repeated last
    sample (Ruckig's final instant), where the continuation takes no step at all."""
    found = random_equilibria(robot, 2, seed=10)
    l = np.linspace(found[0][0], found[1][0], 60)
    l = np.concatenate([l, l[-1:] + 1e-12])
    reference, ok_ref = robot.forward_continued(l, found[0][1])
    x, converged = robot.forward_path(l, found[0][1])
    assert ok_ref.all() and converged.all()
    assert np.abs(robot.forward_batch(l, reference[0])[0] - reference).max() > 1e-10  # not the same from any guess
    close(x, reference, rtol=0.0, atol=1e-11)


def test_forward_path_falls_back_to_continuation_where_the_batch_fails(robot, monkeypatch):
    found = random_equilibria(robot, 2, seed=7)
    l = np.linspace(found[0][0], found[1][0], 40)
    reference, ok_ref = robot.forward_continued(l, found[0][1])
    original = CableRobot.forward_batch

    def fail_some(self, l, x_guess, *args):  # the batch "fails" on every third sample
        x, converged = original(self, l, x_guess, *args)
        if len(l) > 1:
            x[::3], converged[::3] = np.nan, False
        return x, converged

    monkeypatch.setattr(CableRobot, "forward_batch", fail_some)
    x, converged = robot.forward_path(l, found[0][1])
    assert ok_ref.all() and converged.all()
    close_positions(x, reference)


@pytest.mark.parametrize("call, name", [
    (lambda r: r.stiffness_batch(np.zeros((3, 2)), [0.0, 0.0]), "l"),
    (lambda r: r.net_force_batch(np.full((4, 3, 2), 100.0), np.zeros((3, 2))), "x_e"),
    (lambda r: r.forward_batch(np.full((4, 6), 100.0), [0.0, np.nan]), "x_guess"),
    (lambda r: r.forward_path(np.full((4, 6), 100.0), [0.0, 0.0, 0.0]), "x_start"),
])
def test_bad_batches_name_the_argument(robot, call, name):
    with pytest.raises(ValueError, match=rf"^{name}:"):
        call(robot)


def test_stiffness_metrics_batch_equals_the_single_matrix_metrics(robot):
    found = random_equilibria(robot, 32, seed=8)
    K = np.array([robot.stiffness(a, b) for a, b in found])
    angle = np.random.default_rng(9).uniform(0.0, 2.0 * math.pi, len(K))
    u = np.column_stack([np.cos(angle), np.sin(angle)])
    batch = ss.stiffness_metrics_batch(K, u)
    for name in batch:
        close(batch[name], [ss.stiffness_metrics(k, v)[name] for k, v in zip(K, u)], atol=1e-12)


# -- the problems, on real answers and smoothed motions ------------------------------------------
def previous_stiffness_score(instance, trajectory):
    """stiffness_shaping.score_motion as it was: forward continued from sample to sample."""
    robot = ss.robot_of(instance)
    w = instance.data["external_force_N"]
    guess = robot.forward(trajectory.position[0].reshape(3, 2), instance.data["point_mm"], w)
    positions = []
    for q in trajectory.position:
        guess = robot.forward(q.reshape(3, 2), guess, w)
        positions.append(guess)
    positions = np.asarray(positions)
    a, b = positions[0], positions[-1]
    seg = b - a
    s = np.clip(((positions - a) @ seg) / float(seg @ seg), 0.0, 1.0)
    drift = np.linalg.norm(positions - (a + s[:, None] * seg), axis=1)
    return positions, {"motion_duration_s": trajectory.duration, "motion_drift_mm": float(drift.max()),
                       "motion_forward_failures": 0}


def previous_planning_points(instance, formulation, x):
    """slider_planning.verify's per-point loop and waypoint deviation as they were."""
    d = instance.data
    robot = sp.robot_of(instance)
    l_path = sp.slider_path(instance, formulation, x)
    points, tangents, _ = sp.path_points(d["path"], d["point_count"])
    w = np.asarray(d["external_force_N"], dtype=float)
    lo, hi = robot.slider_range
    tol = d["tolerances"]
    residuals, index, axis_errors, stiffness, failed, positions = [], [], [], [], 0, []
    for l_flat, point, u in zip(l_path, points, tangents):
        l = l_flat.reshape(3, 2)
        eq = float(np.linalg.norm(robot.net_force(l, point, w)))
        bound = float(max(0.0, np.max(lo - l), np.max(l - hi)))
        delta = robot.extensions(l, point)
        ext = float(max(0.0, np.max(d["extension_margin_mm"] - delta), np.max(delta - robot.max_extension)))
        K = robot.stiffness(l, point)
        m = ss.stiffness_metrics(K, u)
        failed += not (eq <= tol["equilibrium_N"] and bound <= tol["bounds_mm"] and ext <= tol["bounds_mm"] and m["lambda_min"] > 0)
        residuals.append(max(eq, bound, ext))
        index.append(m["max_stiffness_index"])
        axis_errors.append(m["axis_error_deg"])
        stiffness.append([K[0, 0], K[0, 1], K[1, 1]])
        positions.append(robot.forward(l, point, w))
    deviation = sp.path_deviation(d["path"], np.asarray(positions))
    return {"failed_points": failed, "primal_residual": max(residuals), "mean_max_stiffness_index": float(np.mean(index)),
            "min_max_stiffness_index": float(np.min(index)), "mean_axis_error_deg": float(np.mean(axis_errors)),
            "stiffness": np.asarray(stiffness), "path_deviation_max_mm": float(np.max(deviation)),
            "path_deviation_rms_mm": float(np.sqrt(np.mean(deviation**2)))}


def previous_planning_positions(instance, trajectory):
    """slider_planning.score_motion's forward loop as it was."""
    d = instance.data
    robot = sp.robot_of(instance)
    guess = sp.path_points(d["path"], d["point_count"])[0][0]
    positions = []
    for q in trajectory.position:
        guess = robot.forward(q.reshape(3, 2), guess, d["external_force_N"])
        positions.append(guess)
    return np.asarray(positions)


def every(trajectory, k):
    return dataclasses.replace(trajectory, t=trajectory.t[::k], position=trajectory.position[::k],
                               velocity=trajectory.velocity[::k], acceleration=trajectory.acceleration[::k])


@pytest.mark.parametrize("name, formulation", [("centre-max-stiffness-full", "eq10"),
                                               ("directional-upper-left-u45", "squared")])
def test_stiffness_motion_scores_are_unchanged(instances, robot, name, formulation):
    inst = instances[name]
    result = registry.get_backend("casadi-ipopt").build(ss.build(inst, formulation), "default").solve(ss.data(inst, formulation))
    trajectory = registry.smoother_registry()["ruckig"].smooth(ss.motion(inst, formulation, result.x))
    positions, before = previous_stiffness_score(inst, trajectory)
    after = ss.score_motion(inst, formulation, result.x, trajectory)
    new, converged = robot.forward_path(trajectory.position, inst.data["point_mm"])
    assert converged.all()
    close_positions(new, positions)
    assert after["motion_forward_failures"] == before["motion_forward_failures"] == 0
    assert after["motion_duration_s"] == before["motion_duration_s"]
    close(after["motion_drift_mm"], before["motion_drift_mm"])


@pytest.fixture(scope="module")
def planning():
    plans = {inst.name: inst for inst in load_instance_file(bundled_file("slider_planning.toml"))}
    out = {}
    for name, formulation in (("circle-36", "rate-limited"), ("line-directional", "raw")):
        inst = plans[name]
        built = registry.get_backend("casadi-ipopt").build(sp.build(inst, formulation), "default")
        out[name] = inst, formulation, built.solve(sp.data(inst, formulation)).x
    return out


@pytest.mark.parametrize("name", ["circle-36", "line-directional"])
def test_planning_verification_metrics_are_unchanged(planning, name):
    inst, formulation, x = planning[name]
    before = previous_planning_points(inst, formulation, x)
    check = sp.verify(inst, formulation, x)
    assert check.metrics["failed_points"] == before["failed_points"]
    close(check.primal_residual, before["primal_residual"], rtol=1e-12)
    close(check.artifacts["stiffness"], before["stiffness"], rtol=1e-12)
    for key in ("mean_max_stiffness_index", "min_max_stiffness_index", "mean_axis_error_deg",
                "path_deviation_max_mm", "path_deviation_rms_mm"):
        close(check.metrics[key], before[key], rtol=1e-12, atol=1e-15)


@pytest.mark.slow
@pytest.mark.parametrize("smoother", ["ruckig", "toppra"])
def test_planning_motion_scores_are_unchanged(planning, robot, smoother):
    inst, formulation, x = planning["circle-36"]
    trajectory = every(registry.smoother_registry()[smoother].smooth(sp.motion(inst, formulation, x)), 4)
    positions = previous_planning_positions(inst, trajectory)
    scores = sp.score_motion(inst, formulation, x, trajectory)
    new, converged = robot.forward_path(trajectory.position, sp.path_points(inst.data["path"], inst.data["point_count"])[0][0])
    assert converged.all() and scores["forward_failures"] == 0
    close_positions(new, positions)
    deviation = sp.path_deviation(inst.data["path"], positions)
    close(scores["path_deviation_max_mm"], deviation.max())
    close(scores["path_deviation_rms_mm"], np.sqrt(np.mean(deviation**2)))
