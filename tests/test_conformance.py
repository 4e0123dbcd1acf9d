"""Conformance, in the spirit of Benchopt's generic benchmark tests: every registered
problem meets every installed backend whose kinds match one of its formulations; each
pair builds, solves the problem's smoke instance, is verified by the problem, and gives a
row that fits the row schema. A backend may fail to solve (a row says so); it may not
break the interface."""

import dataclasses

import jsonschema
import pytest

from ocsuite import registry
from ocsuite.benchmarks.running.records import ROW_SCHEMA, Case
from ocsuite.benchmarks.running.suite import case_id, formulation_version
from ocsuite.benchmarks.running.worker import Cache, run_case
from ocsuite.problems import problems
from ocsuite.problems.base import Problem
from ocsuite.problems.instances import bundled_files, load_instance_file


def _smoke_instance(problem: Problem):
    path = problem.package_dir / problem.instance_files[0]
    instances = load_instance_file(path)
    wanted = problem.smoke_instance or instances[0].name
    instance = next(i for i in instances if i.name == wanted)
    if "horizon_s" in instance.data and "controller" in instance.data:
        # a closed loop over five impulse periods: the interface is what is tested here, and
        # the integer-program schedules solve one program a period (about 0.6 s each)
        period = instance.data["controller"]["impulse_period_s"]
        instance = dataclasses.replace(instance, data={**instance.data, "horizon_s": 5 * period})
    if instance.data.get("point_count", 0) > 12 and "duration_s" in instance.data:
        # a path of 12 points at the same time step: a sequence of per-point NLPs, one a
        # point, costs a third of the 36-point circle's (trust-constr: 18 s there)
        step = instance.data["duration_s"] / instance.data["point_count"]
        instance = dataclasses.replace(instance, data={**instance.data, "point_count": 12, "duration_s": 12 * step})
    return instance


SLOW_PAIRS = {("accommodation_region", "scipy-highs"), ("slider_planning", "casadi-sqpmethod-hpipm"),
              ("impulse_scheduling", "optimal-schedule-cbc")}


def _pairs():
    for name, problem in problems().items():
        instance = _smoke_instance(problem)
        formulations = problem.formulations(instance)
        for backend_name, backend in sorted(registry.backends().items()):
            if not backend.available():
                continue
            formulation = next((f for f in formulations if problem.formulation_kinds(f) & set(backend.kinds)), None)
            if formulation is not None:
                # the slow ones (a sequence of dense or Python-loop NLP solves, the LP grid) are the full tier's only
                slow = (name, backend_name) in SLOW_PAIRS or (name == "slider_planning" and formulation == "raw")
                yield pytest.param(name, backend_name, formulation, id=f"{name}-{backend_name}-{formulation}",
                                   marks=[pytest.mark.slow] if slow else [])


@pytest.mark.parametrize("problem_name,backend_name,formulation", list(_pairs()))
def test_problem_meets_backend(problem_name, backend_name, formulation):
    problem = problems()[problem_name]
    assert isinstance(problem, Problem) and isinstance(problem.formulation_kinds(formulation), frozenset)
    instance = _smoke_instance(problem)
    assert instance.source in bundled_files()
    case = Case(case_id=case_id(problem_name, instance.name, formulation, backend_name, "default", "none", 0),
                suite="conformance", problem=problem_name, instance=instance.name, source=instance.source,
                formulation=formulation, backend=backend_name, settings="default", smoother="none", repeat=0,
                seed=0, timeout_s=60.0, formulation_version=formulation_version(instance, formulation))
    row = run_case(case, instance, Cache())
    record = row.to_record()
    jsonschema.validate(record, ROW_SCHEMA)
    assert row.status != "error" or row.message, "an error row says why"
    assert row.status not in ("unavailable", "skipped")
    if row.status in ("optimal", "feasible"):
        assert row.objective is not None and row.primal_residual is not None  # the problem verified it
    assert row.success == (row.status in ("optimal", "feasible") and row.verified)


def test_kinds_come_from_one_list():
    from ocsuite.formulation import FORMULATION_KINDS

    for problem in problems().values():
        instance = _smoke_instance(problem)
        for formulation in problem.formulations(instance):
            assert problem.formulation_kinds(formulation) <= FORMULATION_KINDS
    for backend in registry.backends().values():
        assert set(backend.kinds) <= FORMULATION_KINDS, backend.name
