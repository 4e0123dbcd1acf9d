"""Goswami and Peshkin (1999): the accommodation model, the nearest-implementable QP, the region and the cones."""

import math

import numpy as np
import pytest

from ocsuite import registry
from ocsuite.benchmarks.cli import main
from ocsuite.problems.accommodation import model as ac
from ocsuite.problems.accommodation import region as ar
from ocsuite.problems.accommodation import inverse_problem as ia
from ocsuite.problems.instances import bundled_file, load_instance_file

EQ20 = np.array([[1.79, 1.08, 0.65], [1.08, 5.53, -3.18], [0.65, -3.18, 4.01]])


def test_eq20_follows_from_eq18_to_the_printed_digits():
    J = ac.planar_wrist_jacobian(0.1, 0.6)
    A_j = ac.inverse_accommodation(np.diag([3.0, 1.0, 6.0]), J)
    assert np.array_equal(np.round(A_j, 2), EQ20)
    # the printed entries of eq. 18 (0.867, 0.433) give the same digits
    printed = np.array([[0.5, 0.867, -0.433], [-0.5, 0.867, -0.433], [0.5, 0.867, 0.433]]) @ ac.platform_from_task(0.1, 0.6)
    assert np.array_equal(np.round(printed @ np.diag([3.0, 1.0, 6.0]) @ printed.T, 2), EQ20)
    assert ac.is_dominant(A_j)
    assert np.allclose(ac.forward_accommodation(A_j, J), np.diag([3.0, 1.0, 6.0]))


@pytest.mark.parametrize("t_x, t_y, diag", [(0.1, 0.6, (3, 1, 6)), (-0.3, 0.2, (1, 2, 0.5)), (0.7, -1.1, (2, 2, 9))])
def test_eqs_21_to_23_match_eq_17(t_x, t_y, diag):
    Mx, My, Mt = ac.planar_family_matrices(t_x, t_y)
    direct = ac.inverse_accommodation(np.diag(diag), ac.planar_wrist_jacobian(t_x, t_y))
    assert np.allclose(diag[0] * Mx + diag[1] * My + diag[2] * Mt, direct, atol=1e-12)


def test_damper_values_of_the_eq20_network():
    A_j = ac.inverse_accommodation(np.diag([3.0, 1.0, 6.0]), ac.planar_wrist_jacobian(0.1, 0.6))
    a, a1, a2 = ac.damper_values(A_j)
    # eq. 2: a_i = A_ii - sum |A_im|; eq. 3: a_ik1 = |A_ik| - A_ik, a_ik2 = |A_ik| + A_ik
    assert np.allclose(a, [A_j[0, 0] - abs(A_j[0, 1]) - abs(A_j[0, 2]),
                           A_j[1, 1] - abs(A_j[0, 1]) - abs(A_j[1, 2]),
                           A_j[2, 2] - abs(A_j[0, 2]) - abs(A_j[1, 2])])
    assert np.round(a, 2).tolist() == [0.06, 1.27, 0.18]
    # positive couplings use the cross arms, the negative one the parallel arms (Fig. 11)
    assert np.round([a2[0, 1], a2[0, 2], a1[1, 2]], 2).tolist() == [2.16, 1.3, 6.36]
    assert a1[0, 1] == a1[0, 2] == a2[1, 2] == 0.0
    # n(2n - 1) = 15 dampers exist, at most n^2 = 9 are used, here 6
    assert np.count_nonzero(np.concatenate([a, a1[np.triu_indices(3, 1)], a2[np.triu_indices(3, 1)]]) > 1e-12) == 6


@pytest.mark.parametrize("n", [2, 3, 4, 6])
def test_basis_coefficients_reconstruct_random_dominant_matrices(n):
    rng = np.random.default_rng(n)
    basis = ac.dominant_basis(n)
    assert basis.shape == (n * n, n, n)
    assert all(ac.is_dominant(B) and np.linalg.matrix_rank(B) == 1 for B in basis)
    for _ in range(20):
        alpha = rng.exponential(size=n * n) * (rng.random(n * n) < 0.7)
        A = np.tensordot(alpha, basis, axes=1)
        assert ac.is_dominant(A)
        coefficients = ac.basis_coefficients(A)
        assert np.all(coefficients >= -1e-12)
        assert np.allclose(np.tensordot(coefficients, basis, axes=1), A, atol=1e-12)


def test_eq8_to_13_order_of_the_3x3_basis():
    basis = ac.dominant_basis(3)
    assert np.array_equal(basis[3], [[1, 1, 0], [1, 1, 0], [0, 0, 0]])  # A_4
    assert np.array_equal(basis[4], [[1, -1, 0], [-1, 1, 0], [0, 0, 0]])  # A_5
    assert np.array_equal(basis[8], [[0, 0, 0], [0, 1, -1], [0, -1, 1]])  # A_9
    A = np.array([[5.0, -1.0, 2.0], [-1.0, 4.0, 0.5], [2.0, 0.5, 3.0]])
    alpha = ac.basis_coefficients(A)  # eqs. 11-13
    assert alpha.tolist() == [2.0, 2.5, 0.5, 0.0, 1.0, 2.0, 0.0, 0.5, 0.0]


def test_non_dominant_matrices_are_reported():
    psd_not_dominant = np.array([[1.0, 0.9, 0.0], [0.9, 1.0, 0.9], [0.0, 0.9, 1.0]])
    assert np.all(np.linalg.eigvalsh(psd_not_dominant + 0.3 * np.eye(3)) > 0)
    assert not ac.is_dominant(psd_not_dominant)
    assert np.min(ac.basis_coefficients(psd_not_dominant)) < 0
    assert not ac.is_dominant(ac.inverse_accommodation(np.diag([3.0, 1.0, 12.0]), ac.planar_wrist_jacobian(0.1, 0.6)))
    # dominant implies paramount (Definition 1 is the weaker condition); the converse fails
    assert ac.is_paramount(EQ20)
    paramount = np.array([[3.0, 2.0, 2.0], [2.0, 3.0, 2.0], [2.0, 2.0, 3.0]])
    assert ac.is_paramount(paramount) and not ac.is_dominant(paramount)
    assert not ac.is_paramount(np.array([[1.0, 2.0], [2.0, 1.0]]))


@pytest.mark.parametrize("call, name", [
    (lambda: ac.is_dominant(np.ones((2, 3))), "A"),
    (lambda: ac.is_dominant([[1.0, 2.0], [0.0, 1.0]]), "A"),
    (lambda: ac.damper_values([[1.0, np.nan], [np.nan, 1.0]]), "A"),
    (lambda: ac.inverse_accommodation(np.eye(2), [[1.0, 2.0], [2.0, 4.0]]), "J"),
    (lambda: ac.forward_accommodation(np.eye(3), np.eye(2)), "J"),
])
def test_model_input_errors_name_the_argument(call, name):
    with pytest.raises(ValueError, match=rf"^{name}:"):
        call()


def test_stewart_wrist_is_nonsingular_and_its_dominant_images_are_psd():
    J = ac.stewart_wrist_jacobian()
    assert J.shape == (6, 6) and np.linalg.cond(J) < 100
    assert np.allclose(np.linalg.norm(J[:, :3], axis=1), 1.0)
    for B in ac.dominant_basis(6)[::7]:
        assert np.min(np.linalg.eigvalsh(ac.forward_accommodation(B, J))) > -1e-10


# -- the QP ------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def targets():
    return {inst.name: inst for inst in load_instance_file(bundled_file("inverse_accommodation.toml"))}


def qp_rows(instance, backends):
    rows = {}
    for name in backends:
        backend = registry.get_backend(name)
        if not backend.available():
            continue
        try:
            result = backend.build(ia.build(instance, "nearest"), "default").solve(None)
        except Exception:  # a backend refusing the problem is an error row in a run
            continue
        if result.x is None:
            continue
        check = ia.verify(instance, "nearest", result.x)
        rows[name] = (result, check)
    return rows


QP_BACKENDS = sorted(n for n, b in registry.backends().items() if set(b.kinds) & {"qp", "least-squares"})


def test_eq20_is_implementable_exactly_by_every_successful_backend(targets):
    rows = qp_rows(targets["paper-eq20"], QP_BACKENDS)
    good = {n: c for n, (r, c) in rows.items() if r.status == "optimal" and c.verified}
    assert {"scipy-lsq", "qpsolvers-daqp", "casadi-qpoases"} <= set(good)
    for name, check in good.items():
        assert check.metrics["relative_error"] < 1e-5, name
        assert check.metrics["recovered_error"] < 1e-9


@pytest.mark.parametrize("name", ["eq19-gamma-12", "random-n3/seed=200", "random-n6/seed=300",
                                  "random-n3-range-limited/seed=200", "paper-eq20-range-limited"])
def test_successful_backends_agree_on_the_optimal_residual(targets, name):
    rows = qp_rows(targets[name], QP_BACKENDS)
    good = [c.objective for r, c in rows.values() if r.status == "optimal" and c.verified]
    assert len(good) >= 3
    assert max(good) - min(good) <= 1e-4 * max(1.0, min(good))
    assert min(good) > 1e-3  # outside the implementable cone: a real residual


def test_kkt_check_catches_a_wrong_answer(targets):
    inst = targets["eq19-gamma-12"]
    result = registry.get_backend("scipy-lsq").build(ia.build(inst, "nearest"), "default").solve(None)
    good = ia.verify(inst, "nearest", result.x)
    assert good.verified
    perturbed = result.x + 0.01
    bad = ia.verify(inst, "nearest", perturbed)
    assert not bad.verified and bad.metrics["kkt_dual"] > 1e-6
    negative = result.x.copy()
    negative[0] = -0.1
    assert not ia.verify(inst, "nearest", negative).verified


def test_range_limits_hold_and_cost_residual(targets):
    limited = qp_rows(targets["paper-eq20-range-limited"], ["scipy-lsq"])["scipy-lsq"][1]
    assert limited.verified and limited.metrics["damper_max"] <= 2.0 + 1e-9
    assert limited.metrics["relative_error"] > 1e-3


@pytest.mark.parametrize("name, inside", [("paper-eq20-range-limited", False), ("paper-eq20-range-limited-outside", False),
                                           ("paper-eq20-range-limited-inside", True)])
def test_range_limited_scale_of_eq20(targets, name, inside):
    inst = targets[name]
    result = registry.get_backend("scipy-lsq").build(ia.build(inst, "nearest"), "default").solve(None)
    m = ia.verify(inst, "nearest", result.x).metrics
    # the largest arm of eq. 20's network (a_231 = 2 x 3.1788) fixes the largest scale
    assert m["scale_limit_closed_form"] == pytest.approx(inst.data["damper_upper_bound"] / 6.357691, rel=1e-6)
    assert m["scale_limit"] == pytest.approx(m["scale_limit_closed_form"], rel=1e-9)
    assert (m["scale_limit"] > 1.0) == inside
    assert (m["relative_error"] < 1e-9) == inside and (m["relative_error"] > 1e-4) == (not inside)
    assert "scale_limit" not in ia.verify(targets["paper-eq20"], "nearest", result.x).metrics


def test_damper_schedule_smoothed_with_ruckig(targets):
    inst = targets["peg-insertion-schedule"]
    result = registry.get_backend("scipy-lsq").build(ia.build(inst, "nearest"), "default").solve(None)
    check = ia.verify(inst, "nearest", result.x)
    assert check.verified and check.metrics["points"] == 41
    motion = ia.motion(inst, "nearest", result.x)
    trajectory = registry.get_smoother("ruckig").smooth(motion)
    scores = ia.score_motion(inst, "nearest", result.x, trajectory)
    assert scores["schedule_rate_ratio"] <= 1.0 + 1e-6
    assert np.allclose(trajectory.position[-1], motion.waypoints[-1], atol=1e-9)
    # with these valve limits the smoothed dampers stay close to the per-point optima
    assert scores["schedule_error_max"] <= 2.0 * check.metrics["relative_error"]
    assert np.isfinite(scores["schedule_error_rms"]) and scores["schedule_duration_s"] >= 2.0
    assert ia.motion(targets["paper-eq20"], "nearest", result.x[:9]) is None


# -- region and cones ----------------------------------------------------------------------------
@pytest.mark.slow
def test_region_is_the_parallelogram_of_fig_10():
    inst = load_instance_file(bundled_file("accommodation_region.toml"))[0]
    result = registry.get_backend("scipy-highs").build(ar.build(inst, "lp"), "default").solve(None)
    check = ar.verify(inst, "lp", result.x)
    m = check.metrics
    assert check.verified and m["region_points"] > 50
    assert m["region_between_side_axes"] == 1.0 and m["parallelogram_mismatch"] == 0.0
    assert m["family_lp_mismatch"] == 0
    # the lines parallel to the middle cylinder lie sin(60) on either side of its axis
    assert m["family_middle_line_low"] == pytest.approx(-math.sin(math.radians(60)), abs=0.02)
    assert m["family_middle_line_high"] == pytest.approx(math.sin(math.radians(60)), abs=0.02)
    assert (m["parallelogram_low"], m["parallelogram_high"]) == pytest.approx((-math.sin(math.radians(60)),
                                                                                math.sin(math.radians(60))))
    # eq. 19's upper end 8 is sharp: every region point is dominant up to gamma = 8, one barely further
    assert m["family_gamma_max"] == pytest.approx(8.0, abs=1e-3)
    # eq. 20's point is inside, and gamma = 12 at that point is not implementable
    assert ar.family_region(np.array([0.1]), np.array([0.6]))[0]
    assert not ar.family_region(np.array([0.1]), np.array([0.6]), gamma_range=(0.01, 12.0))[0]


@pytest.mark.slow
def test_cone_fraction_n2_is_two_over_pi_within_the_interval():
    estimate, low, high = ac.dominant_fraction_sample(2, 200_000, seed=1)
    assert low <= 2 / math.pi <= high and high - low < 0.01
    assert ac.dominant_fraction_exact(2) == pytest.approx(2 / math.pi)
    # the closed form against plain sampling for n = 3, and against importance sampling for n = 5
    _, low3, high3 = ac.dominant_fraction_sample(3, 200_000, seed=2)
    assert low3 <= ac.dominant_fraction_exact(3) <= high3
    _, low5, high5 = ac.dominant_fraction_sample(5, 200_000, seed=3, tilt=5)
    assert low5 <= ac.dominant_fraction_exact(5) <= high5


def test_quadrilateral_areas_of_figs_7_to_9():
    assert ac.task_quadrilateral_area(np.eye(2)) == pytest.approx(math.sqrt(2.0))
    areas = [ac.task_quadrilateral_area(ac.serial_2dof_task_from_joint(0.3, t)) for t in (1.5, 0.8, 0.3, 0.05)]
    assert all(a > b for a, b in zip(areas, areas[1:]))  # shrinking towards the singularity
    assert areas[-1] < 1e-3
    assert all(a <= math.sqrt(2.0) + 1e-9 for a in areas)


BAD = {
    "non-square": ('target_diagonal = [3.0, 1.0, 6.0]\n\n[[instance]]\nname = "eq19-gamma-12"',
                   'target = [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]\n\n[[instance]]\nname = "eq19-gamma-12"',
                   "instance[0].target: expected a square matrix"),
    "asymmetric": ('target_diagonal = [3.0, 1.0, 6.0]\n\n[[instance]]\nname = "eq19-gamma-12"',
                   'target = [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n\n[[instance]]\nname = "eq19-gamma-12"',
                   "instance[0].target: expected a symmetric matrix"),
    "non-finite": ("target_diagonal = [3.0, 1.0, 12.0]", "target_diagonal = [3.0, nan, 12.0]",
                   "instance[1].target_diagonal[1]: expected a finite number"),
    "singular jacobian": ("point = [0.2, 0.8]", "point = [0.2, 0.0]", "instance[3].point: expected a nonsingular wrist configuration"),
    "negative bound": ("damper_upper_bound = 2.0", "damper_upper_bound = -2.0", "instance[6].damper_upper_bound: expected a positive"),
}


@pytest.mark.parametrize("label", sorted(BAD))
def test_bad_accommodation_input(tmp_path, capsys, label):
    old, new, expected = BAD[label]
    text = (bundled_file("inverse_accommodation.toml")).read_text()
    assert old in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(old, new, 1))
    code = main(["run", "--problem-file", str(bad), "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert expected in err and str(bad) in err
    assert not (tmp_path / "run").exists()
