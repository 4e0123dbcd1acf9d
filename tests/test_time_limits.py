"""Time limits: the worker hands each solver a limit below the case's timeout, every family
maps it onto its solvers' own limits, and a solve that stops there is a time_limit row, not
a killed worker."""

import json

import numpy as np
import pytest

from ocsuite import registry
from ocsuite.backend import Backend, NLPBackend, SequenceSolver, SolveResult
from ocsuite.benchmarks.running import worker
from ocsuite.benchmarks.running.records import Case
from ocsuite.formulation import QP, LPBatch, SequenceData
from ocsuite.problems import get_problem
from ocsuite.solvers import casadi_nlp, qp, scipy_nlp
from tests import plugin_backends
from tests.conftest import BUNDLED, run_cli

PLUGINS = "tests.plugin_backends"


@pytest.mark.slow
def test_a_solve_that_would_run_for_minutes_stops_at_its_own_time_limit(tmp_path):
    """test-endless-ipopt iterates for minutes unless stopped; with a 4 s timeout the worker
    gives Ipopt max_wall_time = 0.45 (4 s - setup), Ipopt stops itself, and the rows say
    time_limit (the worker was never killed: no timeout row); the other backend's cases of
    the run are solved as usual."""
    out = tmp_path / "run"
    proc = run_cli("run", "--problem-file", str(BUNDLED), "--instance", "centre-max-stiffness-full",
                   "--backend", "test-endless-ipopt,casadi-ipopt", "--smoother", "none", "--repeats", "2",
                   "--timeout", "4", "--out", str(out), plugins=PLUGINS, timeout=120)
    assert proc.returncode == 0, proc.stderr
    rows = [json.loads(line) for line in (out / "rows.jsonl").read_text().splitlines()]
    endless = [r for r in rows if r["backend"] == "test-endless-ipopt"]
    assert [r["status"] for r in endless] == ["time_limit", "time_limit"]
    assert {r["backend_status"] for r in endless} == {"Maximum_WallTime_Exceeded"}
    assert all(r["iterations"] > 100 and "time limit" in r["message"] for r in endless)
    # the setup and the one solve at the limit fit in the first repeat's 4 s
    assert 1.0 < endless[0]["wall_time_s"] < 4.0
    assert "killed" not in (out / "run.log").read_text()
    assert {r["status"] for r in rows if r["backend"] == "casadi-ipopt"} == {"optimal"}


def _case(backend: str, timeout_s: float = 10.0, executor: str | None = "local", repeat: int = 0, **fields) -> Case:
    values = dict(case_id=f"stiffness_shaping|centre-max-stiffness-full|eq10|{backend}|default|none|{repeat}",
                  suite="t", problem="stiffness_shaping", instance="centre-max-stiffness-full",
                  source="cable_robot/stiffness_shaping.toml", formulation="eq10", backend=backend, settings="default",
                  smoother="none", repeat=repeat, seed=0, timeout_s=timeout_s, formulation_version="v", executor=executor)
    return Case(**{**values, **fields})


def test_the_worker_gives_each_solve_under_half_of_what_the_setup_leaves():
    assert worker.solve_time_limit(_case("casadi-ipopt", timeout_s=60.0), 4.0) == pytest.approx(0.45 * 56.0)
    assert worker.solve_time_limit(_case("casadi-ipopt", timeout_s=2.0), 5.0) == worker.MIN_TIME_LIMIT_S
    assert worker.solve_time_limit(_case("casadi-ipopt", executor="in-process"), 0.0) is None


def test_the_worker_builds_with_the_limit_and_keeps_to_the_old_build_signature(monkeypatch, instances):
    """A backend gets time_limit_s from the worker; one whose build predates the argument is
    still built, without it."""
    seen = {}

    class Recording(Backend):
        name, kinds = "test-limit-recording", ("nlp",)

        def build(self, formulation, settings, time_limit_s=None):
            seen["limit"] = time_limit_s
            return casadi_nlp.CasadiNLPBackend("ipopt").build(formulation, settings, time_limit_s)

    class OldSignature(Backend):
        name, kinds = "test-old-signature", ("nlp",)

        def build(self, formulation, settings):
            seen["old"] = True
            return casadi_nlp.CasadiNLPBackend("ipopt").build(formulation, settings)

    backends = {**registry.backends(), "test-limit-recording": Recording(), "test-old-signature": OldSignature()}
    monkeypatch.setattr(registry, "backends", lambda: backends)
    instance = instances["centre-max-stiffness-full"]
    row = worker.run_case(_case("test-limit-recording", timeout_s=20.0), instance, worker.Cache())
    assert row.status == "optimal" and 0.45 * 19.0 < seen["limit"] <= 0.45 * 20.0
    row = worker.run_case(_case("test-old-signature"), instance, worker.Cache())
    assert row.status == "optimal" and seen["old"]


def test_ipopt_gets_max_wall_time_and_its_stop_is_time_limit(instances):
    ss = get_problem("stiffness_shaping")
    instance = instances["centre-max-stiffness-full"]
    built = plugin_backends.EndlessIpoptBackend().build(ss.build(instance, "eq10"), "default", 0.3)
    data = ss.data(instance, "eq10")
    assert built._opts["ipopt.max_wall_time"] == 0.3
    result = built.solve(data)
    assert result.status == "time_limit" and result.backend_status == "Maximum_WallTime_Exceeded"
    assert 0.3 <= result.backend_time_s < 1.0


@pytest.mark.parametrize("text,status", [("Maximum_WallTime_Exceeded", "time_limit"), ("Maximum_CpuTime_Exceeded", "time_limit"),
                                         ("Maximum_Iterations_Exceeded", "max_iter"), ("Infeasible_Problem_Detected", "infeasible")])
def test_casadi_status_texts(text, status):
    assert casadi_nlp.status_of({"return_status": text, "success": False}) == status


def test_each_casadi_plugin_gets_its_own_time_option_and_none_is_invented():
    assert casadi_nlp.time_limit_options("ipopt", 2.0) == {"ipopt.max_wall_time": 2.0}
    assert casadi_nlp.time_limit_options("bonmin", 2.0) == {"bonmin.time_limit": 2.0, "bonmin.max_wall_time": 2.0}
    for key in ("fatrop", "sqpmethod", "qrsqp", "sqpmethod-hpipm"):
        assert casadi_nlp.time_limit_options(key, 2.0) == {}
    assert casadi_nlp.time_limit_options("ipopt", None) == {}
    assert set(casadi_nlp.TIME_LIMIT_OPTIONS) == set(casadi_nlp.PROFILES["default"].options)


def _hard_qp(n: int = 400) -> QP:
    rng = np.random.default_rng(0)
    m = rng.standard_normal((n, n))
    return QP(key="hard", P=m @ m.T + np.eye(n), q=rng.standard_normal(n), G=rng.standard_normal((n // 2, n)),
              h=np.ones(n // 2), lb=-np.ones(n), ub=np.ones(n))


@pytest.mark.filterwarnings("ignore::UserWarning")  # qpsolvers warns of every status but solved
@pytest.mark.parametrize("solver", ["clarabel", "daqp", "highs", "osqp", "qpalm", "scs"])
def test_qpsolvers_solvers_stop_at_their_time_limit(solver):
    """A dense QP of 400 variables that each solves in 0.1 to 5 s, stopped after 0.1 ms; the
    solvers whose status text qpsolvers keeps say so in it (DAQP and HiGHS keep none)."""
    backend = registry.get_backend(f"qpsolvers-{solver}")
    if not backend.available():
        pytest.skip(f"{solver} not installed")
    assert backend.build(_hard_qp(20), "default", time_limit_s=5.0).solve(None).status == "optimal"
    built = backend.build(_hard_qp(), "default", time_limit_s=1e-4)
    assert built.options[qp.TIME_LIMIT_OPTIONS[solver]] == 1e-4
    result = built.solve(None)
    assert result.status == "time_limit"
    assert solver in ("daqp", "highs") or "time" in result.backend_status.lower()


def test_a_qpsolvers_solver_without_a_time_limit_gets_no_option():
    built = registry.get_backend("qpsolvers-proxqp").build(_hard_qp(20), "default", time_limit_s=5.0)
    assert "time_limit" not in built.options and built.solve(None).status == "optimal"


def test_osqp_stops_at_its_time_limit():
    problem = _hard_qp()
    result = registry.get_backend("osqp").build(problem, "default", time_limit_s=1e-4).solve(None)
    assert result.status == "time_limit" and "time limit" in result.backend_status


def test_highs_lps_share_the_time_limit():
    rng = np.random.default_rng(1)
    lps = [{"c": rng.standard_normal(400), "A_ub": rng.standard_normal((300, 400)), "b_ub": np.ones(300),
            "bounds": (-1, 1)} for _ in range(3)]
    backend = registry.get_backend("scipy-highs")
    assert backend.build(LPBatch(key="lps", problems=lps), "default").solve(None).status == "optimal"
    result = backend.build(LPBatch(key="lps", problems=lps), "default", time_limit_s=1e-4).solve(None)
    assert result.status == "time_limit" and np.isnan(result.x).any()


@pytest.mark.parametrize("method", ["slsqp", "trust-constr"])
def test_scipy_methods_stop_at_their_deadline(method, instances):
    ss = get_problem("stiffness_shaping")
    instance = instances["centre-max-stiffness-full"]
    backend = registry.get_backend(f"scipy-{method}")
    nlp, data = ss.build(instance, "eq10"), ss.data(instance, "eq10")
    assert backend.build(nlp, "default", time_limit_s=60.0).solve(data).status == "optimal"
    result = backend.build(nlp, "default", time_limit_s=0.0).solve(data)
    assert result.status == "time_limit" and "time limit" in result.message
    assert scipy_nlp.TIME_LIMIT_OPTIONS[method] == ()


class _Step:
    def __init__(self):
        self.calls = 0

    def solve(self, data):
        self.calls += 1
        return SolveResult(x=np.zeros(1), status="optimal", backend_status="ok", iterations=1)


class _Steps(NLPBackend):
    name = "test-steps"

    def build_nlp(self, nlp, settings, time_limit_s=None):
        self.limit = time_limit_s
        return _Step()


def test_a_sequence_shares_its_time_limit_between_its_steps():
    from types import SimpleNamespace

    backend = _Steps()
    sequence = backend.build(SimpleNamespace(kind="nlp-sequence", nlp=None), "default", time_limit_s=8.0)
    assert isinstance(sequence, SequenceSolver) and sequence.time_limit_s == 4.0 and backend.limit == 4.0
    steps = SequenceData(count=5, step=lambda _k, _answers: SimpleNamespace(x0=np.zeros(1)))
    assert sequence.solve(steps).status == "optimal" and sequence.inner.calls == 5
    spent = SequenceSolver(_Step(), time_limit_s=0.0)
    result = spent.solve(steps)
    assert result.status == "time_limit" and result.x is None and spent.inner.calls == 0


def test_an_nlp_backend_written_before_the_time_limit_is_still_built():
    class OldSteps(NLPBackend):
        name = "test-old-steps"

        def build_nlp(self, nlp, settings):
            return _Step()

    from types import SimpleNamespace

    assert isinstance(OldSteps().build(SimpleNamespace(kind="nlp"), "default", time_limit_s=3.0), _Step)
    sequence = OldSteps().build(SimpleNamespace(kind="nlp-sequence", nlp=None), "default", time_limit_s=3.0)
    assert sequence.time_limit_s == 1.5  # the sequence still keeps to its share


def test_a_controller_loop_stops_at_its_time_limit():
    from ocsuite.problems.friction.controllers import _Loop

    class Task:
        periods = 3

        def reset(self, reference):
            pass

    result = _Loop(Task(), rule=None, time_limit_s=0.0).solve(type("Data", (), {"reference": None})())
    assert result.status == "time_limit" and result.x is None
