"""The paper's single-point claims (Zhou et al., Figs. 3-6), checked through the suite's own path."""


import numpy as np
import pytest

from ocsuite import registry
from ocsuite.benchmarks.running.records import Case
from ocsuite.benchmarks.running.worker import Cache, run_case
from ocsuite.benchmarks.running.suite import case_id
from ocsuite.problems.cable_robot import stiffness_shaping as ss


def solve(instance, formulation, backend="casadi-ipopt", settings="default"):
    built = registry.get_backend(backend).build(ss.build(instance, formulation), settings)
    result = built.solve(ss.data(instance, formulation))
    return result, ss.verify(instance, formulation, result.x)


def test_full_redundancy_reaches_isotropy_tension_only_does_not(instances):
    _, full = solve(instances["centre-isotropic-full"], "smooth")
    _, tension = solve(instances["centre-isotropic-tension-only"], "smooth")
    assert full.verified and full.metrics["kappa"] <= 1.01
    assert tension.verified and tension.metrics["kappa"] > 1.2
    # internal tension alone still makes K rounder than the initial configuration (Fig. 4)
    assert tension.metrics["kappa"] < tension.metrics["initial_kappa"]


def test_eq8_and_smooth_formulations_agree_where_both_converge(instances):
    inst = instances["centre-isotropic-tension-only"]
    _, a = solve(inst, "smooth")
    _, b = solve(inst, "eq8")
    assert a.verified and b.verified  # both are checked by the model before they are compared
    assert abs(a.objective - b.objective) < 1e-6


@pytest.mark.parametrize("name", ["centre-max-stiffness-full", "centre-max-stiffness-tension-only"])
def test_max_stiffness_raises_eq10_over_the_initial_configuration(instances, name):
    _, check = solve(instances[name], "eq10")
    assert check.verified
    assert check.objective > 1.1 * check.metrics["initial_max_stiffness_index"]


def test_full_redundancy_beats_tension_only_on_eq10(instances):
    _, full = solve(instances["centre-max-stiffness-full"], "eq10")
    _, tension = solve(instances["centre-max-stiffness-tension-only"], "eq10")
    assert full.verified and tension.verified
    assert full.objective > tension.objective


@pytest.mark.parametrize("name", [
    "directional-centre-u0", "directional-right-u30", "directional-upper-left-u45", "directional-low-u135",
])
def test_directional_major_axis_within_two_degrees(instances, name):
    inst = instances[name]
    _, check = solve(inst, "squared")
    assert check.verified
    assert check.metrics["axis_error_deg"] <= 2.0
    # the major axis is perpendicular to u (eq. 9), measured independently of |v^T u|
    asked = (inst.data["direction_deg"] + 90.0) % 180.0
    gap = abs(check.metrics["major_axis_deg"] - asked) % 180.0
    assert min(gap, 180.0 - gap) <= 2.0


def test_verification_rejects_a_perturbed_answer(instances):
    inst = instances["centre-max-stiffness-full"]
    result, check = solve(inst, "eq10")
    assert check.verified and check.primal_residual < 1e-5
    nudged = result.x.copy()
    nudged[0] += 0.5  # half a millimetre on one slider breaks the equilibrium at x_e
    bad = ss.verify(inst, "eq10", nudged)
    assert not bad.verified
    assert bad.metrics["equilibrium_residual_N"] > 1e-3


def test_verification_flags_bound_violations(instances):
    inst = instances["centre-max-stiffness-full"]
    x = np.asarray(inst.data["initial_sliders_mm"], dtype=float).reshape(-1)
    x[1] = 10.0  # below the 40 mm slider range
    bad = ss.verify(inst, "eq10", x)
    assert not bad.verified and bad.metrics["bound_violation_mm"] == pytest.approx(30.0)


def test_one_built_solver_serves_the_whole_grid(instances, monkeypatch):
    grid = [inst for name, inst in instances.items() if name.startswith("grid-max-stiffness/")]
    assert len(grid) == 25
    builds = []
    backend = registry.get_backend("casadi-sqpmethod")
    original = type(backend).build
    monkeypatch.setattr(type(backend), "build", lambda self, f, s: builds.append(f.key) or original(self, f, s))
    cache = Cache()
    rows = []
    for inst in grid:
        case = Case(case_id=case_id("stiffness_shaping", inst.name, "eq10", backend.name, "default", "none", 0),
                    suite="test", problem=inst.problem, instance=inst.name, source=inst.source, formulation="eq10",
                    backend=backend.name, settings="default", smoother="none", repeat=0, seed=0, timeout_s=60.0,
                    formulation_version="test")
        rows.append(run_case(case, inst, cache))
    assert len(builds) == 1
    assert rows[0].build_time_s > 0 and all(r.build_time_s == 0 for r in rows[1:])
    assert sum(r.success for r in rows) >= 23
    # each point's answer is its own: the equilibrium holds at that point
    assert len({round(r.objective, 9) for r in rows if r.success}) > 20


def test_ruckig_transition_respects_limits_and_reports_drift(instances):
    inst = instances["centre-isotropic-full"]
    result, _ = solve(inst, "smooth")
    motion = ss.motion(inst, "smooth", result.x)
    trajectory = registry.get_smoother("ruckig").smooth(motion)
    assert np.allclose(trajectory.position[0], motion.start)
    assert np.allclose(trajectory.position[-1], motion.goal, atol=1e-6)
    assert np.max(np.abs(trajectory.velocity)) <= motion.max_velocity[0] * (1 + 1e-6)
    assert np.max(np.abs(trajectory.acceleration)) <= motion.max_acceleration[0] * (1 + 1e-6)
    # time-optimal: the largest slider move at full speed is a lower bound on the duration
    assert trajectory.duration >= np.max(np.abs(motion.goal - motion.start)) / motion.max_velocity[0]
    scores = ss.score_motion(inst, "smooth", result.x, trajectory)
    assert scores["motion_duration_s"] == trajectory.duration
    assert scores["motion_drift_mm"] > 0 and np.isfinite(scores["motion_drift_mm"])


def test_the_directional_map_expands_points_times_directions():
    from ocsuite.problems.instances import bundled_file, load_instance_file

    family = load_instance_file(bundled_file("directional_map.toml"))
    assert len(family) == 9 * 12
    names = {inst.name: inst for inst in family}
    centre = names["directional-map/x=0,y=0,u=105"]
    assert centre.data["point_mm"] == [0.0, 0.0] and centre.data["direction_deg"] == 105.0
    assert sorted({inst.data["direction_deg"] for inst in family}) == [15.0 * k for k in range(12)]


def test_initial_kappa_is_taken_at_the_asked_point(instances):
    centre = ss.initial_metrics(instances["centre-isotropic-full"])
    assert centre["kappa"] == pytest.approx(1.4585, abs=1e-4)
    assert centre["net_force_N"] < 0.01 and centre["slack_cables"] == 0  # l^0 rests at the centre
    corner = ss.initial_metrics(instances["grid-max-stiffness/x=100,y=100"])
    # held there, l^0 leaves cables slack and pulls the end-effector back with several newtons
    assert corner["slack_cables"] >= 1 and corner["net_force_N"] > 1.0
    grid = [ss.initial_metrics(i)["kappa"] for n, i in instances.items() if n.startswith("grid-max-stiffness/")]
    assert len({round(k, 6) for k in grid}) > 20


def test_held_stiffness_is_eq6_where_every_cable_is_taut_and_drops_slack_ones():
    from ocsuite.problems.cable_robot import CableRobot

    robot = CableRobot.from_paper()
    l0 = np.array([[200.0, 180.0], [192.9, 180.0], [169.2, 180.0]])
    assert np.allclose(robot.held_stiffness(l0, [0.0, 0.0]), robot.stiffness(l0, [0.0, 0.0]))
    point = np.array([100.0, 100.0])
    taut = robot.extensions(l0, point) > 0
    assert not taut.all()
    u = (robot.pulleys(l0) - point) / np.linalg.norm(robot.pulleys(l0) - point, axis=1, keepdims=True)
    d = np.linalg.norm(robot.pulleys(l0) - point, axis=1)
    f = robot.tensions(l0, point)
    expected = sum(robot.spring_rates[i] * np.outer(u[i], u[i]) + f[i] / d[i] * (np.eye(2) - np.outer(u[i], u[i]))
                   for i in np.flatnonzero(taut))
    assert np.allclose(robot.held_stiffness(l0, point), expected)


@pytest.mark.parametrize("point", [(0.0, 0.0), (60.0, 60.0)])
def test_sampled_configurations_are_feasible_and_their_axes_hold(instances, point):
    import dataclasses

    robot = ss.robot_of(instances["directional-centre-u0"])
    sliders, angles = ss.sampled_configurations(robot, point)
    assert len(sliders) > 1000
    base = instances["directional-centre-u0"]
    for j in np.linspace(0, len(sliders) - 1, 7).astype(int):
        u = (angles[j] - 90.0) % 180.0  # the direction this configuration is perpendicular to
        inst = dataclasses.replace(base, data={**base.data, "point_mm": list(point), "direction_deg": float(u)})
        check = ss.verify(inst, "squared", sliders[j].reshape(-1))
        assert check.verified and check.metrics["axis_error_deg"] < 1e-6


@pytest.mark.parametrize("change, expected", [
    (("directions_deg = [0.0, 165.0, 12]", "directions_deg = [0.0, 165.0, 12]\ndirection_deg = 30.0"),
     "expected exactly one of 'direction_deg' or 'directions_deg'"),
    (('objective = "directional"', 'objective = "isotropic"'), "directions_deg: only for the directional objective"),
])
def test_bad_direction_families_are_refused(tmp_path, capsys, change, expected):
    from ocsuite.benchmarks.cli import main
    from ocsuite.problems.instances import bundled_file

    bad = tmp_path / "bad.toml"
    bad.write_text(bundled_file("directional_map.toml").read_text().replace(*change))
    code = main(["run", "--problem-file", str(bad), "--out", str(tmp_path / "run")])
    assert code == 2 and expected in capsys.readouterr().err
