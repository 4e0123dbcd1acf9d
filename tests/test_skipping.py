"""Cases that are not run: a dense method declines a large NLP (Backend.skip), and the
problem's known-timeouts table; either way every repeat is a skipped row saying why, and
no solver is built."""

import dataclasses

import casadi as ca
import numpy as np
import pytest

from ocsuite import registry
from ocsuite.benchmarks.running import known_timeouts
from ocsuite.benchmarks.running.records import Case
from ocsuite.benchmarks.running.worker import Cache, run_repeats
from ocsuite.errors import InputError
from ocsuite.formulation import NLP, NLPSequence
from ocsuite.problems import get_problem
from ocsuite.problems.base import Problem
from ocsuite.problems.instances import load_instance_file
from ocsuite.solvers.casadi_nlp import CasadiNLPBackend
from ocsuite.solvers.scipy_nlp import ScipyNLPBackend

DENSE = ("casadi-sqpmethod", "casadi-qrsqp", "scipy-slsqp", "scipy-trust-constr")


def _nlp(n: int) -> NLP:
    x = ca.SX.sym("x", n)
    return NLP(key=f"n={n}", x=x, p=ca.SX.sym("p", 0), f=ca.sumsqr(x), g=ca.SX(0, 1),
               lbx=-np.ones(n), ubx=np.ones(n), lbg=np.zeros(0), ubg=np.zeros(0))


@pytest.mark.parametrize("name", DENSE)
def test_dense_methods_decline_nlps_above_their_variable_count(name):
    backend = registry.get_backend(name)
    assert backend.max_variables == 1000
    assert backend.skip(_nlp(1000)) is None
    assert backend.skip(_nlp(1001)) == f"{name}: 1001 variables, above the 1000 a dense method is run on (its max_variables)"
    # a sequence is solved one step at a time: its step's size counts
    assert backend.skip(NLPSequence(key="s", nlp=_nlp(10))) is None


@pytest.mark.parametrize("name", ["casadi-ipopt", "casadi-bonmin", "casadi-fatrop", "casadi-sqpmethod-hpipm", "osqp"])
def test_sparse_methods_decline_nothing(name):
    assert registry.get_backend(name).skip(_nlp(5000)) is None


def _case(backend: str, instance: str, formulation: str, repeat: int, settings: str = "default",
          problem: str = "slider_planning", source: str = "cable_robot/slider_planning.toml") -> Case:
    return Case(case_id=f"{problem}|{instance}|{formulation}|{backend}|{settings}|none|{repeat}", suite="t",
                problem=problem, instance=instance, source=source, formulation=formulation, backend=backend,
                settings=settings, smoother="none", repeat=repeat, seed=0, timeout_s=60.0, formulation_version="v")


def _never_built(monkeypatch):
    def refuse(*_args, **_kwargs):
        raise AssertionError("a skipped case builds no solver")

    for cls in (CasadiNLPBackend, ScipyNLPBackend):
        monkeypatch.setattr(cls, "build_nlp", refuse)


def test_a_transcription_above_the_threshold_is_skipped_by_dense_sqp_in_every_repeat(monkeypatch):
    """The slider-planning transcription of 60 path points has 1074 variables; handed to
    casadi-sqpmethod, each of the three repeats is a skipped row naming the count, and no
    solver is built."""
    sp = get_problem("slider_planning")
    base = next(i for i in load_instance_file(sp.package_dir / "slider_planning.toml") if i.name == "circle-36")
    instance = dataclasses.replace(base, name="circle-60", data={**base.data, "point_count": 60, "duration_s": 60.0})
    assert sp.build(instance, "transcription").x.numel() == 1074
    _never_built(monkeypatch)
    delivered = []
    cases = [_case("casadi-sqpmethod", "circle-60", "transcription", k) for k in range(3)]
    rows = run_repeats(cases, instance, Cache(), deliver=delivered.append)
    assert [r.status for r in rows] == ["skipped"] * 3 and delivered == rows
    assert {r.message for r in rows} == {"casadi-sqpmethod: 1074 variables, above the 1000 a dense method is run on "
                                         "(its max_variables)"}
    assert not any(r.success for r in rows) and rows[0].build_time_s == 0.0


TABLE = '''
[[timeout]]
instances = ["centre-max-stiffness-*"]
backends = ["casadi-sqp*"]
settings = ["high_accuracy"]
reason = "runs past its timeout"
evidence = "measured for this test"
'''


@pytest.fixture
def timeouts_table(tmp_path, monkeypatch):
    path = tmp_path / "known_timeouts.toml"
    path.write_text(TABLE)
    problem = get_problem("stiffness_shaping")
    monkeypatch.setattr(type(problem), "known_timeouts_file", lambda _self: path)
    return path


@pytest.mark.usefixtures("timeouts_table")
def test_a_known_timeout_is_skipped_with_its_reason_and_others_run(monkeypatch, instances):
    instance = instances["centre-max-stiffness-full"]

    def case(backend, settings, repeat):
        return _case(backend, instance.name, "eq10", repeat, settings, "stiffness_shaping", "cable_robot/stiffness_shaping.toml")

    solved = run_repeats([case("casadi-sqpmethod", "default", 0)], instance, Cache())
    other = run_repeats([case("casadi-ipopt", "high_accuracy", 0)], instance, Cache())
    assert solved[0].status == "optimal" and other[0].status == "optimal"
    _never_built(monkeypatch)
    rows = run_repeats([case("casadi-sqpmethod", "high_accuracy", k) for k in range(2)], instance, Cache())
    assert [(r.status, r.message) for r in rows] == [("skipped", "known timeout: runs past its timeout")] * 2


def test_a_known_timeouts_file_is_validated_and_read_again_when_edited(timeouts_table):
    assert [e["reason"] for e in known_timeouts.read_known_timeouts(timeouts_table)] == ["runs past its timeout"]
    timeouts_table.write_text(TABLE.replace('evidence = "measured for this test"\n', ""))
    with pytest.raises(InputError, match="evidence"):
        known_timeouts.read_known_timeouts(timeouts_table)
    timeouts_table.write_text("")
    assert known_timeouts.read_known_timeouts(timeouts_table) == ()


def test_the_known_timeouts_hook_finds_the_file_beside_the_instance_files(tmp_path):
    class Package:
        package_dir = tmp_path

    assert Problem.known_timeouts_file(Package()) is None
    (tmp_path / "known_timeouts.toml").write_text(TABLE)
    assert Problem.known_timeouts_file(Package()) == tmp_path / "known_timeouts.toml"


def test_every_bundled_paper_package_has_a_valid_known_timeouts_table():
    from ocsuite.problems import problems

    for name in ("stiffness_shaping", "slider_planning", "inverse_accommodation", "accommodation_region",
                 "impulse_scheduling"):
        path = problems()[name].known_timeouts_file()
        assert path is not None and path.parent == problems()[name].package_dir, name
        assert isinstance(known_timeouts.read_known_timeouts(path), tuple)


def test_a_known_timeout_of_one_problem_spares_the_others_of_its_package(timeouts_table):
    timeouts_table.write_text(TABLE.replace("[[timeout]]\n", '[[timeout]]\nproblems = ["slider_planning"]\n'))
    problem = get_problem("stiffness_shaping")
    assert known_timeouts.known_timeout(problem, "centre-max-stiffness-full", "eq10", "casadi-sqpmethod", "high_accuracy") is None
    timeouts_table.write_text(TABLE)
    assert known_timeouts.known_timeout(problem, "centre-max-stiffness-full", "eq10", "casadi-sqpmethod",
                                        "high_accuracy") == "runs past its timeout"
