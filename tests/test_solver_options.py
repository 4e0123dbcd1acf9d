"""Problem-specific solver options: declared by the formulation (``solver_options``), merged
over the family's profile by the backend (the formulation's win), never written into a
family's table; the bundled problems hand every solver the options it had before they moved."""

import casadi as ca
import numpy as np
import pytest

from ocsuite import registry
from ocsuite.backend import SETTINGS, merge_options
from ocsuite.formulation import NLP, NLPSequence, FormulationError, check_formulation
from ocsuite.problems import get_problem
from ocsuite.problems.instances import load_instance_file

QUIET_SQP = {"error_on_fail": False, "print_header": False, "print_iteration": False, "print_status": False,
             "print_time": False, "record_time": True}
# what nlpsol received for these cases while the options were still written in the families' tables
BEFORE = {
    ("slider_planning", "circle-36", "transcription", "casadi-fatrop", "high_accuracy"):
        {"error_on_fail": False, "fatrop.mu_linear_decrease_factor": 0.1, "fatrop.print_level": 0, "fatrop.tol": 1e-08,
         "print_time": False, "record_time": True, "structure_detection": "auto"},
    ("slider_planning", "circle-36", "transcription", "casadi-sqpmethod-hpipm", "default"):
        {**QUIET_SQP, "convexify_strategy": "eigen-clip", "max_iter": 500, "qpsol": "hpipm",
         "qpsol_options": {"error_on_fail": False}, "tol_du": 1e-08, "tol_pr": 1e-08},
    ("stiffness_shaping", "centre-max-stiffness-full", "eq10", "casadi-sqpmethod", "default"):
        {**QUIET_SQP, "convexify_strategy": "eigen-clip", "max_iter": 200, "min_step_size": 0.0, "qpsol": "qpoases",
         "qpsol_options": {"error_on_fail": False, "printLevel": "none"}, "tol_du": 1e-08, "tol_pr": 1e-08},
    ("slider_planning", "circle-36", "rate-limited", "casadi-sqpmethod", "high_accuracy"):
        {**QUIET_SQP, "convexify_strategy": "eigen-clip", "max_iter": 500, "min_step_size": 0.0, "qpsol": "qpoases",
         "qpsol_options": {"error_on_fail": False, "printLevel": "none"}, "tol_du": 1e-11, "tol_pr": 1e-11},
}


@pytest.mark.parametrize("key", list(BEFORE), ids=["|".join(k) for k in BEFORE])
def test_the_bundled_formulations_hand_nlpsol_the_options_they_had(key, monkeypatch):
    problem_name, instance_name, formulation, backend_name, settings = key
    backend = registry.get_backend(backend_name)
    if not backend.available():
        pytest.skip(f"{backend_name} not in this CasADi")
    problem = get_problem(problem_name)
    instance = next(i for f in problem.instance_files for i in load_instance_file(problem.package_dir / f)
                    if i.name == instance_name)
    received = []
    real = ca.nlpsol
    monkeypatch.setattr(ca, "nlpsol", lambda name, plugin, nlp, opts: received.append(opts) or real(name, plugin, nlp, opts))
    backend.build(problem.build(instance, formulation), settings)
    assert {k: v for k, v in received[-1].items() if k != "equality"} == BEFORE[key]


def test_no_family_table_holds_the_options_the_problems_declare():
    for backend in registry.backends().values():
        for settings in SETTINGS:
            options = backend.options(settings)
            assert "convexify_strategy" not in options and "fatrop.mu_linear_decrease_factor" not in options, backend.name


def _nlp(**solver_options) -> NLP:
    x = ca.SX.sym("x", 2)
    return NLP(key="q", x=x, p=ca.SX.sym("p", 0), f=ca.sumsqr(x), g=ca.SX(0, 1), lbx=-np.ones(2), ubx=np.ones(2),
               lbg=np.zeros(0), ubg=np.zeros(0), solver_options=solver_options)


def test_a_formulations_options_win_and_nested_ones_merge_key_by_key():
    nlp = _nlp(sqpmethod={"max_iter": 7, "qpsol_options": {"enableRegularisation": True}}, ipopt={"ipopt.max_iter": 3})
    sqp = registry.get_backend("casadi-sqpmethod")
    options = sqp.options_for(nlp, "high_accuracy")
    assert options["max_iter"] == 7 and options["tol_pr"] == sqp.options("high_accuracy")["tol_pr"]
    assert options["qpsol_options"] == {"printLevel": "none", "error_on_fail": False, "enableRegularisation": True}
    assert registry.get_backend("casadi-ipopt").options_for(nlp, "default")["ipopt.max_iter"] == 3
    # another solver's entry, and a sequence's NLP, reach only their own solver
    assert registry.get_backend("casadi-qrsqp").options_for(nlp, "default") == registry.get_backend("casadi-qrsqp").options("default")
    assert registry.get_backend("casadi-ipopt").options_for(NLPSequence(key="s", nlp=nlp), "default")["ipopt.max_iter"] == 3
    assert sqp.options("high_accuracy")["qpsol_options"] == {"printLevel": "none", "error_on_fail": False}  # the table untouched


def test_the_declared_options_reach_the_solver():
    result = registry.get_backend("casadi-ipopt").build(_nlp(ipopt={"ipopt.max_iter": 0}), "default").solve(
        type("Data", (), {"x0": np.ones(2), "p": np.zeros(0), "lbx": None, "ubx": None})())
    assert result.status == "max_iter" and result.iterations == 0


def test_merge_options_replaces_what_is_not_a_dict_on_both_sides():
    assert merge_options({"a": {"b": 1}, "c": 1}, {"a": 2, "c": {"d": 1}}) == {"a": 2, "c": {"d": 1}}


def test_malformed_solver_options_are_refused_when_built():
    with pytest.raises(FormulationError, match="solver_options"):
        check_formulation(_nlp(ipopt=3))
    check_formulation(_nlp(ipopt={"ipopt.max_iter": 3}))
