import numpy as np
import pytest

from ocsuite.problems.cable_robot.model import CableRobot
from ocsuite.problems.instances import load_instance_file
from tests.conftest import BUNDLED


@pytest.fixture(scope="module")
def robot():
    return CableRobot.from_paper()


def random_equilibria(robot, count, seed=0):
    """Random sliders with the end-effector at its own equilibrium, every spring stretched."""
    rng = np.random.default_rng(seed)
    found = []
    while len(found) < count:
        l = rng.uniform(60.0, 300.0, size=(3, 2))
        try:
            x = robot.forward(l, rng.uniform(-80, 80, 2))
        except RuntimeError:
            continue
        if np.all(robot.extensions(l, x) > 1.0) and np.all(np.abs(x) < 200):
            found.append((l, x))
    return found


def test_paper_geometry(robot):
    v = robot.vertices
    assert np.allclose(np.linalg.norm(v, axis=1), 508.0)
    # every side lies 254 mm from the centre
    for i in range(3):
        e = robot.side_directions[i]
        normal = np.array([e[1], -e[0]])
        assert abs(abs(v[i] @ normal) - 254.0) < 1e-9
    assert np.allclose(np.degrees(np.arctan2(v[:, 1], v[:, 0])) % 360, [210, 330, 90])


def test_instance_file_robot_is_the_paper_robot(robot):
    from_file = CableRobot.from_config(load_instance_file(BUNDLED)[0].data["robot"])
    assert from_file.side_distance == robot.side_distance
    assert from_file.slider_range == robot.slider_range
    assert from_file.max_extension == robot.max_extension
    assert np.array_equal(from_file.spring_rates, robot.spring_rates)
    assert np.array_equal(from_file.rest_lengths, robot.rest_lengths)


def test_pulley_and_extension_follow_eqs_3_4(robot):
    l = np.array([[100.0, 150.0], [120.0, 200.0], [80.0, 250.0]])
    x = np.array([10.0, -20.0])
    b = robot.pulleys(l)
    assert np.allclose(b[1], robot.vertices[1] + 200.0 * robot.side_directions[1])
    rho = l[:, 0] + l[:, 1] + np.linalg.norm(b - x, axis=1)
    assert np.allclose(robot.extensions(l, x), rho - robot.rest_lengths)
    assert np.allclose(robot.tensions(l, x), robot.spring_rates * (rho - robot.rest_lengths))


def test_stiffness_is_minus_the_force_jacobian(robot):
    h = 1e-4
    for l, x in random_equilibria(robot, 8):
        K = robot.stiffness(l, x)
        fd = np.column_stack([
            -(robot.net_force(l, x + h * e) - robot.net_force(l, x - h * e)) / (2 * h)
            for e in np.eye(2)
        ])
        assert np.allclose(K, fd, rtol=1e-6, atol=1e-9)
        assert np.allclose(K, K.T)


def test_stiffness_away_from_equilibrium_too(robot):
    rng = np.random.default_rng(3)
    h = 1e-4
    for _ in range(5):
        l = rng.uniform(40, 320, (3, 2))
        x = rng.uniform(-100, 100, 2)
        fd = np.column_stack([-(robot.net_force(l, x + h * e) - robot.net_force(l, x - h * e)) / (2 * h) for e in np.eye(2)])
        assert np.allclose(robot.stiffness(l, x), fd, rtol=1e-6, atol=1e-9)


def test_forward_returns_an_equilibrium(robot):
    for l, _ in random_equilibria(robot, 6, seed=1):
        x = robot.forward(l, [0.0, 0.0])
        assert np.linalg.norm(robot.net_force(l, x)) < 1e-9


def test_forward_with_external_force_moves_by_the_stiffness(robot):
    l, x0 = random_equilibria(robot, 1, seed=2)[0]
    w = np.array([0.01, -0.005])
    x = robot.forward(l, x0, w=w)
    assert np.linalg.norm(robot.net_force(l, x, w)) < 1e-9
    # small load: displacement ~ K^-1 w
    assert np.allclose(x - x0, np.linalg.solve(robot.stiffness(l, x0), w), rtol=0.05)


def test_forward_reports_failure_to_converge(robot):
    l, _ = random_equilibria(robot, 1, seed=4)[0]
    with pytest.raises(RuntimeError, match="no equilibrium"):
        robot.forward(l, [150.0, 150.0], max_iter=1)


@pytest.mark.parametrize("call, name", [
    (lambda r: r.pulleys(np.zeros((2, 2))), "l"),
    (lambda r: r.stiffness(np.full((3, 2), np.nan), [0, 0]), "l"),
    (lambda r: r.extensions(np.full((3, 2), 100.0), [0, 0, 0]), "x_e"),
    (lambda r: r.net_force(np.full((3, 2), 100.0), [0, 0], w="a"), "w"),
])
def test_bad_arrays_name_the_argument(robot, call, name):
    with pytest.raises(ValueError, match=rf"^{name}:"):
        call(robot)


def test_bad_robot_parameters():
    with pytest.raises(ValueError, match="slider_range"):
        CableRobot(254.0, [700, 700, 690], [0.04, 0.05, 0.08], (320.0, 40.0), 100.0)
    with pytest.raises(ValueError, match="spring_rates"):
        CableRobot(254.0, [700, 700, 690], [0.04, -0.05, 0.08], (40.0, 320.0), 100.0)
