"""The conformance kit (``ocsuite.testing``): every registered problem passes it on its
bundled instance files, a broken problem or backend fails it with one line naming the
member, and a plugin's problem (the example distribution, examples/ocsuite-bryson-denham,
not installed here) is checked like a bundled one."""

import dataclasses
import sys

import numpy as np
import pytest

from ocsuite import registry
from ocsuite.backend import Backend, SolveResult
from ocsuite.formulation import QP, Verification
from ocsuite.problems import problems
from ocsuite.problems.base import Problem
from ocsuite.testing import ConformanceError, check_backend, check_problem, smoke_instance
from tests.conftest import REPO

EXAMPLE = REPO / "examples" / "ocsuite-bryson-denham"


def _coarse_region(problem):
    """The smoke grid of the region, 7 x 7 points instead of 31 x 31 (961 LPs)."""
    instance = smoke_instance(problem)
    data = {**instance.data, "grid": {"x": [-2.0, 2.0, 7], "y": [-2.5, 1.5, 7]},
            "closed_form_grid": {"x": [-2.0, 2.0, 21], "y": [-2.5, 1.5, 21]}}
    return [dataclasses.replace(instance, data=data)]


# the instances checked where the default selection (two per file and the smoke one) is slow
SELECTION = {"accommodation_region": _coarse_region, "slider_planning": lambda _: ["circle-36"]}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(problems()))
def test_every_registered_problem_passes(name):
    problem = problems()[name]
    check_problem(problem, instances=SELECTION[name](problem) if name in SELECTION else None)


@pytest.fixture(scope="module")
def example():
    """The example's problem module, imported from its folder as an uninstalled plugin's would be."""
    sys.path.insert(0, str(EXAMPLE))
    try:
        from ocsuite_bryson_denham import backend, problem
    finally:
        sys.path.remove(str(EXAMPLE))
    return problem, backend


def test_the_example_passes(example):
    """Uninstalled, its instance file is read with the example's own schema and expand."""
    module, _ = example
    check_problem(module.PROBLEM)


def _without(cls: type, member: str) -> type:
    """A Problem subclass with every member of ``cls`` but ``member``."""
    namespace = {k: v for k, v in vars(cls).items() if k != member and not k.startswith("_")}
    return type(f"Without{member.title()}", (Problem,), namespace)


def test_a_class_without_verify_names_the_abstract_method(example):
    module, _ = example
    broken = _without(module.BrysonDenham, "verify")
    with pytest.raises(TypeError):
        broken()  # what a plugin author meets when the object is made
    with pytest.raises(ConformanceError) as err:
        check_problem(broken)
    assert str(err.value) == ("problem bryson_denham: member verify: expected an implementation of the abstract method "
                              "Problem.verify (missing: verify; the class cannot be instantiated)")


def test_an_object_without_a_schema_names_the_member(example):
    module, _ = example
    with pytest.raises(ConformanceError) as err:
        check_problem(_without(module.BrysonDenham, "schema")())
    assert str(err.value) == "problem bryson_denham: member schema: expected the JSON schema of the problem's instance file (a dict), got nothing"


def test_a_formulation_of_an_undeclared_kind_is_named(example):
    module, _ = example

    class QPForNLP(module.BrysonDenham):
        def build(self, instance, formulation):
            if formulation == "shooting":  # declared {"nlp"}
                steps = instance.data["steps"]
                return QP(key="shooting", P=np.eye(steps), q=np.zeros(steps))
            return super().build(instance, formulation)

    with pytest.raises(ConformanceError) as err:
        check_problem(QPForNLP())
    assert str(err.value) == ("problem bryson_denham: build('ninth-N50', 'shooting'): formulation kind: built a 'qp' "
                              "formulation, but the problem declares ['nlp']")


def test_a_verify_that_accepts_a_wrong_answer_is_named(example):
    module, _ = example

    class AcceptsAnything(module.BrysonDenham):
        def verify(self, instance, formulation, x, data=None):
            check = super().verify(instance, formulation, x, data)
            return dataclasses.replace(check, verified=True)

    with pytest.raises(ConformanceError) as err:
        check_problem(AcceptsAnything())
    assert str(err.value) == ("problem bryson_denham: verify('ninth-N50', 'transcription'): a wrong answer (the known "
                              "answer shifted): expected verified=False, got True")


def test_a_verify_that_refuses_the_given_answer_is_named(example):
    module, _ = example
    answers = {"transcription": module.unconstrained_guess("transcription", 50)}  # breaks x <= l
    with pytest.raises(ConformanceError, match=r"^problem bryson_denham: verify\('ninth-N50', 'transcription'\): the given "
                                               r"answer: expected verified=True, got False \(objective 2\.0, primal residual 0\.1388"):
        check_problem(module.PROBLEM, answers=answers)


def test_a_missing_tolerances_table_is_named(example):
    module, _ = example

    class OtherKey(module.BrysonDenham):
        tolerances_key = "verification"

    with pytest.raises(ConformanceError) as err:
        check_problem(OtherKey())
    assert str(err.value) == ("problem bryson_denham: instance file bryson_denham.toml: tolerances_key: instance 'ninth-N50': "
                              "expected a 'verification' table of verification tolerances in its data (or tolerances_key = None)")


def test_a_verify_that_differs_between_calls_is_named(example):
    module, _ = example

    class Drifting(module.BrysonDenham):
        calls = 0

        def verify(self, instance, formulation, x, data=None):
            check = super().verify(instance, formulation, x, data)
            type(self).calls += 1
            return dataclasses.replace(check, objective=check.objective + 1e-9 * self.calls)

    with pytest.raises(ConformanceError, match=r"^problem bryson_denham: verify\('ninth-N50', 'transcription'\): "
                                               r"determinism: expected equal objective when verifying twice, got "):
        check_problem(Drifting())


def test_a_verification_that_cannot_cross_the_worker_boundary_is_named(example):
    module, _ = example

    class KeepsALambda(module.BrysonDenham):
        def verify(self, instance, formulation, x, data=None):
            check = super().verify(instance, formulation, x, data)
            return Verification(check.verified, check.objective, check.primal_residual, {**check.metrics, "f": lambda: 0})

    with pytest.raises(ConformanceError, match=r"^problem bryson_denham: verify\('ninth-N50', 'transcription'\): "
                                               r"Verification: expected it to survive a pickle round trip"):
        check_problem(KeepsALambda())


@pytest.mark.parametrize("name", ["casadi-ipopt", "casadi-fatrop"])
def test_bundled_backends_pass_on_the_example(example, name):
    module, _ = example
    check_backend(registry.backends()[name], problem=module.PROBLEM)


def test_a_bundled_backend_passes_on_a_registered_problem():
    check_backend(registry.backends()["qpsolvers-osqp"])  # inverse_accommodation's smoke QP


def test_the_example_backend_passes(example):
    module, backend = example
    check_backend(backend.BACKENDS[0], problem=module.PROBLEM)


class _SaysSolved:
    def solve(self, data):
        return SolveResult(x=np.asarray(data.x0, float), status="solved", backend_status="done")


class UnknownStatus(Backend):
    name = "unknown-status"
    kinds = ("nlp",)

    def build(self, formulation, settings):
        return _SaysSolved()


def test_a_backend_with_an_unknown_status_is_named(example):
    module, _ = example
    with pytest.raises(ConformanceError) as err:
        check_backend(UnknownStatus(), problem=module.PROBLEM)
    assert str(err.value) == ("backend unknown-status: solve: status 'solved' is not one of optimal, feasible, infeasible, "
                              "max_iter, time_limit, timeout, crashed, error, unavailable, skipped")


def test_a_backend_of_no_kind_of_the_problem_is_named(example):
    module, _ = example

    class QPOnly(UnknownStatus):
        name = "qp-only"
        kinds = ("qp",)

    with pytest.raises(ConformanceError) as err:
        check_backend(QPOnly(), problem=module.PROBLEM)
    assert str(err.value) == ("backend qp-only: kinds: expected a formulation of kinds ['qp'] in problem bryson_denham's "
                              "smoke instance, found none (pass problem=)")
