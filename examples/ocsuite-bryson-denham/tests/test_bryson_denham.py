"""The example's own tests: the conformance kit of ocsuite on its problem and backend, and
the answers against the closed form J* = 4/(9l) of Bryson and Ho (Section 3.11).
Run them with the distribution installed: python -m pytest -q examples/ocsuite-bryson-denham/tests"""

import numpy as np
import pytest

from ocsuite import registry
from ocsuite.problems import problems
from ocsuite.problems.instances import load_instance_file
from ocsuite.testing import ConformanceError, check_backend, check_problem
from ocsuite_bryson_denham.backend import BACKENDS
from ocsuite_bryson_denham.problem import PROBLEM, discretisation_bound, optimal_cost, unconstrained_guess

BACKEND = BACKENDS[0]


@pytest.fixture(scope="module")
def instances():
    return {i.name: i for i in load_instance_file(PROBLEM.package_dir / "bryson_denham.toml")}


def _answer(instance, formulation, settings="default"):
    result = BACKEND.build(PROBLEM.build(instance, formulation), settings).solve(PROBLEM.data(instance, formulation))
    assert result.status == "optimal", result.message
    return result.x


def test_the_entry_points_register_the_problem_and_the_backend():
    assert problems()["bryson_denham"] is PROBLEM
    assert registry.backends()["example-ipopt"] is BACKEND
    assert registry.provider("ocsuite.backends", "example-ipopt").startswith("ocsuite-bryson-denham ")


def test_the_problem_keeps_the_interface():
    check_problem(PROBLEM)  # the known answers from the first registered backend of each kind
    check_problem(PROBLEM, backend=BACKEND)


def test_the_backend_keeps_the_interface():
    check_backend(BACKEND, problem=PROBLEM)


@pytest.mark.parametrize("formulation", ["transcription", "shooting"])
@pytest.mark.parametrize("name", ["ninth-N50", "ninth-N200"])
def test_the_optimum_is_the_closed_form_within_the_discretisation_error(instances, name, formulation):
    instance = instances[name]
    check = PROBLEM.verify(instance, formulation, _answer(instance, formulation))
    l, steps = instance.data["l"], instance.data["steps"]
    assert check.verified and optimal_cost(l) == pytest.approx(4.0)
    # the leading term J* (h/(6l))^2 of the module's docstring, to within 5%
    leading = optimal_cost(l) * (1.0 / (6.0 * l * steps)) ** 2
    assert check.objective - optimal_cost(l) == pytest.approx(leading, rel=0.05)
    assert check.metrics["objective_error"] <= discretisation_bound(l, steps)


def test_both_formulations_give_the_same_controls(instances):
    instance = instances["ninth-N50"]
    stages = _answer(instance, "transcription")
    assert np.allclose(stages[2::3], _answer(instance, "shooting"), atol=1e-5)


def test_the_unconstrained_optimum_breaks_the_state_constraint(instances):
    """u = -2 (J = 2 < J*) meets the dynamics and the boundary conditions, not x <= l."""
    instance = instances["ninth-N50"]
    for formulation in ("transcription", "shooting"):
        check = PROBLEM.verify(instance, formulation, unconstrained_guess(formulation, 50))
        assert not check.verified and check.objective == pytest.approx(2.0)
        assert check.metrics["path_violation"] == pytest.approx(0.25 - 1.0 / 9.0)
        assert check.metrics["max_gap"] < 1e-12 and check.metrics["boundary_error"] < 1e-12


def test_an_answer_of_the_wrong_size_is_refused(instances):
    check = PROBLEM.verify(instances["ninth-N50"], "transcription", np.zeros(50))
    assert not check.verified and np.isnan(check.objective)


def test_a_backend_that_breaks_the_interface_is_named():
    class Unnamed(type(BACKEND)):
        name = ""

    with pytest.raises(ConformanceError, match=r"^backend Unnamed: member name: expected a non-empty string$"):
        check_backend(Unnamed(), problem=PROBLEM)
