"""Uno (unopy) as the uno-ipopt and uno-filtersqp backends: known optima, the Lagrangian's sign
convention, parameters, the status mapping, time and iteration limits, cold repeats, SIGINT
during a solve, and one bundled case through the command line."""

import json
import os
import subprocess
import sys
import textwrap

import casadi as ca
import numpy as np
import pandas as pd
import pytest
import unopy

from ocsuite import registry
from ocsuite.formulation import NLP, NLPData, NLPSequence, SequenceData
from ocsuite.solvers import uno_nlp
from tests.conftest import REPO, run_cli

PRESETS = ["uno-ipopt", "uno-filtersqp"]
HS071_OPTIMUM = 17.0140173  # Hock and Schittkowski's problem 71, as published


def _hs071() -> NLP:
    x = ca.SX.sym("x", 4)
    return NLP(key="hs071", x=x, p=ca.SX.sym("p", 0), f=x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2],
               g=ca.vertcat(x[0] * x[1] * x[2] * x[3], ca.sumsqr(x)), lbx=np.ones(4), ubx=5 * np.ones(4),
               lbg=np.array([25.0, 40.0]), ubg=np.array([np.inf, 40.0]))


HS071_START = NLPData(p=np.zeros(0), x0=np.array([1.0, 5.0, 5.0, 1.0]))


def _values(nlp: NLP, x: np.ndarray, p=()) -> tuple[float, np.ndarray]:
    f = ca.Function("fg", [nlp.x, nlp.p], [nlp.f, nlp.g])
    value, g = f(x, np.asarray(p, float))
    return float(value), np.asarray(g, float).reshape(-1)


@pytest.mark.parametrize("settings", ["default", "high_accuracy"])
@pytest.mark.parametrize("name", PRESETS)
def test_each_preset_reaches_the_published_optimum_of_hs071(name, settings):
    nlp = _hs071()
    result = registry.get_backend(name).build(nlp, settings).solve(HS071_START)
    assert result.status == "optimal" and result.backend_status == "SUCCESS/FEASIBLE_KKT_POINT", result.message
    objective, g = _values(nlp, result.x)
    # the published optimum has 8 digits
    assert objective == pytest.approx(HS071_OPTIMUM, abs=2e-7)
    # Uno's barrier method relaxes bounds by 1e-8 max(1, |bound|) (25: 2.5e-7), capped at 1e-10 in
    # high_accuracy; the SQP method keeps them
    slack = 3e-7 if settings == "default" else 1e-9
    assert np.all(result.x >= 1 - slack) and np.all(result.x <= 5 + slack)
    assert g[0] >= 25 - slack and g[1] == pytest.approx(40, abs=slack)
    assert 0 < result.iterations < 50 and 0 < result.backend_time_s < 5.0 and result.message == ""


def test_the_hessian_follows_casadis_sign_convention(monkeypatch):
    """The model declares Uno's MULTIPLIER_POSITIVE (L = sigma f + lambda^T g, CasADi's): the
    multipliers Uno hands the Hessian callback at HS071's solution are CasADi Ipopt's lam_g, and
    the callback's matrix is the Hessian of sigma f + lambda^T g. Built for the other sign, Uno
    converged in 66 (ipopt preset) and 59 (filtersqp) iterations instead of 8 and 5."""
    nlp = _hs071()
    reference = ca.nlpsol("ref", "ipopt", {"x": nlp.x, "f": nlp.f, "g": nlp.g},
                          {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "ipopt.tol": 1e-12})
    lam_g = np.asarray(reference(x0=HS071_START.x0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg)["lam_g"]).reshape(-1)
    assert lam_g[0] < -0.5 and lam_g[1] > 0.1  # the signs of CasADi's convention at this solution

    seen = []
    real = uno_nlp.UnoSolver._evaluate_hessian

    def recording(self, x, sigma, lam, out):
        seen.append((float(sigma), np.array(lam)))
        real(self, x, sigma, lam, out)

    monkeypatch.setattr(uno_nlp.UnoSolver, "_evaluate_hessian", recording)
    for name, most in (("uno-ipopt", 12), ("uno-filtersqp", 8)):
        seen.clear()
        result = registry.get_backend(name).build(nlp, "default").solve(HS071_START)
        assert result.status == "optimal" and result.iterations <= most, (name, result.iterations)
        sigma, lam = seen[-1]
        assert sigma == 1.0 and np.allclose(lam, lam_g, atol=1e-4), (name, lam, lam_g)

    # the callback's values against a finite difference of the Lagrangian's gradient
    built = registry.get_backend("uno-ipopt").build(nlp, "default")
    rng = np.random.default_rng(1)
    x, sigma, lam = rng.uniform(1, 5, 4), 0.7, np.array([-0.4, 1.3])
    out = np.zeros(built._hessian.out.size)
    built._evaluate_hessian(x, sigma, lam, out)
    gradient = ca.Function("dl", [nlp.x], [ca.gradient(sigma * nlp.f + ca.dot(lam, nlp.g), nlp.x)])
    h = 1e-6
    numeric = np.column_stack([(np.asarray(gradient(x + h * e)) - np.asarray(gradient(x - h * e))).reshape(-1) / (2 * h)
                               for e in np.eye(4)])
    hessian_rows, hessian_columns = ca.tril(ca.hessian(sigma * nlp.f + ca.dot(lam, nlp.g), nlp.x)[0]).sparsity().get_triplet()
    assert len(hessian_rows) == out.size
    assert np.allclose(out, numeric[hessian_rows, hessian_columns], atol=1e-6)
    assert all(r >= c for r, c in zip(hessian_rows, hessian_columns))  # Uno is told LOWER_TRIANGLE


@pytest.mark.parametrize("name", PRESETS)
def test_the_parameters_of_each_solve_are_honoured(name):
    """One build, four instances: each solve gets its own p (the constraint's bound is a parameter
    through g = x0 + x1 - p2 <= 0)."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 3)
    nlp = NLP(key="projection", x=x, p=p, f=ca.sumsqr(x - p[:2]), g=x[0] + x[1] - p[2], lbx=np.zeros(2),
              ubx=np.full(2, np.inf), lbg=np.array([-np.inf]), ubg=np.array([0.0]))
    built = registry.get_backend(name).build(nlp, "default")
    for target in ([1.0, 2.0, 2.0], [0.2, 0.3, 1.0], [2.0, 0.5, 1.0], [3.0, -1.0, 1.5]):
        result = built.solve(NLPData(p=np.array(target), x0=np.zeros(2)))
        a, b, c = target
        if a + b <= c:  # inside: the target itself (clipped at x >= 0 where needed)
            expected = np.maximum([a, b], 0)
        else:  # onto the line x0 + x1 = c, then onto x >= 0
            shift = (a + b - c) / 2
            expected = np.array([a - shift, b - shift])
            if expected.min() < 0:
                expected = np.where(expected < 0, 0.0, c)
        assert result.status == "optimal", result.message
        assert np.allclose(result.x, expected, atol=1e-6), (target, result.x, expected)


@pytest.mark.parametrize("name", PRESETS)
def test_an_infeasible_problem_is_infeasible(name):
    """|x|^2 <= 1 and x0 + x1 >= 3 have no common point: Uno stops at the point of least
    violation, (1, 1)/sqrt(2), with INFEASIBLE_STATIONARY_POINT."""
    x = ca.SX.sym("x", 2)
    nlp = NLP(key="infeasible", x=x, p=ca.SX.sym("p", 0), f=ca.sumsqr(x), g=ca.vertcat(ca.sumsqr(x), x[0] + x[1]),
              lbx=-10 * np.ones(2), ubx=10 * np.ones(2), lbg=np.array([-np.inf, 3.0]), ubg=np.array([1.0, np.inf]))
    result = registry.get_backend(name).build(nlp, "default").solve(NLPData(p=np.zeros(0), x0=np.zeros(2)))
    assert result.status == "infeasible" and result.backend_status == "SUCCESS/INFEASIBLE_STATIONARY_POINT"
    assert np.allclose(result.x, np.full(2, np.sqrt(0.5)), atol=1e-5)
    assert result.message.startswith(f"{name}: SUCCESS (INFEASIBLE_STATIONARY_POINT) after ")


@pytest.mark.parametrize("optimization,solution,status", [
    (unopy.SUCCESS, unopy.FEASIBLE_KKT_POINT, "optimal"),
    (unopy.SUCCESS, unopy.FEASIBLE_FJ_POINT, "feasible"),
    (unopy.SUCCESS, unopy.FEASIBLE_SMALL_STEP, "feasible"),
    (unopy.SUCCESS, unopy.INFEASIBLE_STATIONARY_POINT, "infeasible"),
    (unopy.SUCCESS, unopy.INFEASIBLE_SMALL_STEP, "infeasible"),
    (unopy.SUCCESS, unopy.DIVERGING_ITERATE, "error"),
    (unopy.SUCCESS, unopy.UNBOUNDED_OBJECTIVE, "error"),
    (unopy.ITERATION_LIMIT, unopy.NOT_OPTIMAL, "max_iter"),
    (unopy.ITERATION_LIMIT, unopy.FEASIBLE_KKT_POINT, "max_iter"),
    (unopy.TIME_LIMIT, unopy.NOT_OPTIMAL, "time_limit"),
    (unopy.EVALUATION_ERROR, unopy.NOT_OPTIMAL, "error"),
    (unopy.ALGORITHMIC_ERROR, unopy.NOT_OPTIMAL, "error"),
    (unopy.USER_INTERRUPTION, unopy.NOT_OPTIMAL, "error"),
])
def test_unos_statuses_map_onto_ocsuites(optimization, solution, status):
    assert uno_nlp.status_of(unopy.OptimizationStatus(optimization), unopy.SolutionStatus(solution)) == status


def test_every_status_unopy_has_is_mapped():
    assert set(unopy.OptimizationStatus.__members__) == {"SUCCESS", *uno_nlp._OPTIMIZATION_STATUSES}
    assert set(unopy.SolutionStatus.__members__) == set(uno_nlp._SOLUTION_STATUSES)


@pytest.mark.parametrize("name", PRESETS)
def test_a_solve_stops_at_its_time_limit(name):
    """Uno tests its wall clock after each iteration: with a limit of 1 ns it stops after the first."""
    built = registry.get_backend(name).build(_hs071(), "default", time_limit_s=1e-9)
    assert built.options["time_limit"] == 1e-9
    result = built.solve(HS071_START)
    assert result.status == "time_limit" and result.backend_status == "TIME_LIMIT/NOT_OPTIMAL"
    assert result.iterations == 1 and "time limit" in result.message
    assert "time_limit" not in registry.get_backend(name).build(_hs071(), "default").options
    assert set(uno_nlp.TIME_LIMIT_OPTIONS) == set(uno_nlp.PROFILES["default"].options)


@pytest.mark.parametrize("name", PRESETS)
def test_a_formulations_options_reach_uno(name):
    nlp = _hs071()
    key = registry.get_backend(name).options_key
    limited = NLP(**{**nlp.__dict__, "solver_options": {key: {"max_iterations": 3}}})
    result = registry.get_backend(name).build(limited, "high_accuracy").solve(HS071_START)
    assert result.status == "max_iter" and result.iterations == 3 and "ITERATION_LIMIT" in result.message


@pytest.mark.parametrize("name,default_error,tight_error", [("uno-ipopt", 1e-9, 1e-9), ("uno-filtersqp", 1e-10, 1e-12)])
def test_high_accuracy_reaches_a_more_accurate_answer(name, default_error, tight_error):
    """HS071's solution against Ipopt's at tol 1e-14 on the unrelaxed bounds: the preset's own
    tolerances leave an error of 7.7e-9 (ipopt) and 6.6e-10 (filtersqp) in x; high_accuracy's
    1.4e-10 and 1.8e-15."""
    nlp = _hs071()
    reference = ca.nlpsol("ref", "ipopt", {"x": nlp.x, "f": nlp.f, "g": nlp.g},
                          {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "ipopt.tol": 1e-14,
                           "ipopt.bound_relax_factor": 0.0})
    exact = np.asarray(reference(x0=HS071_START.x0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg)["x"]).reshape(-1)
    loose, tight = (registry.get_backend(name).build(nlp, s).solve(HS071_START) for s in ("default", "high_accuracy"))
    assert np.abs(loose.x - exact).max() > default_error
    assert np.abs(tight.x - exact).max() <= tight_error


def test_the_profiles_are_judged_as_casadis_ipopt_and_tighten_what_it_tightens():
    casadi_ipopt = registry.get_backend("casadi-ipopt")
    for name in PRESETS:
        backend = registry.get_backend(name)
        for settings in ("default", "high_accuracy"):
            assert backend.tolerance_scale(settings) == casadi_ipopt.tolerance_scale(settings)
        assert backend.options("default") == {}  # the preset as Uno sets it
        tight = backend.options("high_accuracy")
        assert tight["primal_tolerance"] == tight["dual_tolerance"] == casadi_ipopt.options("high_accuracy")["ipopt.tol"]
        assert tight["tight_unscaled_primal_infeasibility_tolerance"] == casadi_ipopt.options("high_accuracy")["ipopt.constr_viol_tol"]


def test_the_barrier_methods_bound_relaxation_is_capped_at_high_accuracy():
    """min -x s.t. x <= 320: Uno's barrier method relaxes the bound by 1e-8 max(1, |320|) and does
    not project back, so the default answer is 3.2e-6 beyond it; high_accuracy caps the
    relaxation at 1e-10 (constraint_violation_tolerance, as Ipopt's constr_viol_tol)."""
    x = ca.SX.sym("x")
    nlp = NLP(key="bound", x=x, p=ca.SX.sym("p", 0), f=-x, g=ca.SX(0, 1), lbx=np.zeros(1), ubx=np.array([320.0]),
              lbg=np.zeros(0), ubg=np.zeros(0))
    start = NLPData(p=np.zeros(0), x0=np.ones(1))
    backend = registry.get_backend("uno-ipopt")
    loose, tight = (backend.build(nlp, s).solve(start) for s in ("default", "high_accuracy"))
    assert loose.status == tight.status == "optimal"
    assert 1e-6 < loose.x[0] - 320 <= 3.2e-6 + 1e-12
    assert tight.x[0] - 320 <= 1e-10 and tight.x[0] == pytest.approx(320, abs=1e-8)


@pytest.mark.parametrize("name", PRESETS)
def test_repeats_start_cold(name):
    """Two solves of one built solver take the same iterations to the same answer."""
    built = registry.get_backend(name).build(_hs071(), "default")
    first, second = built.solve(HS071_START), built.solve(HS071_START)
    assert first.iterations == second.iterations and np.array_equal(first.x, second.x)
    assert not registry.get_backend(name).warm_start


@pytest.mark.parametrize("name", PRESETS)
def test_a_problem_without_constraints_and_a_sequence(name):
    """The bounded Rosenbrock function (no g), alone and as a two-step sequence with the bounds
    of the second step replaced by the step's data."""
    x = ca.SX.sym("x", 2)
    nlp = NLP(key="rosenbrock", x=x, p=ca.SX.sym("p", 0), f=100 * (x[1] - x[0] ** 2) ** 2 + (1 - x[0]) ** 2,
              g=ca.SX(0, 1), lbx=-5 * np.ones(2), ubx=5 * np.ones(2), lbg=np.zeros(0), ubg=np.zeros(0))
    result = registry.get_backend(name).build(nlp, "default").solve(NLPData(p=np.zeros(0), x0=np.array([-1.2, 1.0])))
    assert result.status == "optimal" and np.allclose(result.x, [1.0, 1.0], atol=1e-5)

    steps = [NLPData(p=np.zeros(0), x0=np.array([-1.2, 1.0])),
             NLPData(p=np.zeros(0), x0=np.array([0.0, 0.0]), lbx=np.array([-5.0, -5.0]), ubx=np.array([0.5, 5.0])),
             NLPData(p=np.zeros(0), x0=np.array([-1.2, 1.0])),
             NLPData(p=np.zeros(0), x0=np.array([2.0, 4.0]), lbx=np.array([1.5, -5.0]), ubx=np.array([5.0, 5.0]))]
    data = SequenceData(count=len(steps), step=lambda k, _answers: steps[k])
    sequence = registry.get_backend(name).build(NLPSequence(key="s", nlp=nlp), "default").solve(data)
    assert sequence.status == "optimal" and sequence.iterations > 0
    # on a bound of x0 the minimiser is (x0, x0^2); the third step is back on the formulation's bounds
    expected = [[1.0, 1.0], [0.5, 0.25], [1.0, 1.0], [1.5, 2.25]]
    assert np.allclose(sequence.x.reshape(-1, 2), expected, atol=1e-5), sequence.x


def test_filtersqp_declines_what_its_dense_qps_cannot_take():
    x = ca.SX.sym("x", uno_nlp.FILTERSQP_MAX_VARIABLES + 1)
    nlp = NLP(key="large", x=x, p=ca.SX.sym("p", 0), f=ca.sumsqr(x), g=ca.SX(0, 1), lbx=-np.ones(x.numel()),
              ubx=np.ones(x.numel()), lbg=np.zeros(0), ubg=np.zeros(0))
    reason = registry.get_backend("uno-filtersqp").skip(nlp)
    assert reason is not None and reason.startswith("uno-filtersqp: 1001 variables")
    assert registry.get_backend("uno-ipopt").skip(nlp) is None


_SIGINT_SCRIPT = textwrap.dedent("""
    import os, signal, subprocess, sys, threading, time
    import casadi as ca, numpy as np
    from ocsuite.formulation import NLP, NLPData
    from ocsuite.solvers import uno_nlp
    calls = []
    if sys.argv[1] == "ignored":
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    else:
        signal.signal(signal.SIGINT, lambda signum, frame: calls.append(len(evaluations)))
    evaluations = []
    real = uno_nlp.UnoSolver._evaluate_objective
    uno_nlp.UnoSolver._evaluate_objective = lambda self, x: evaluations.append(time.sleep(0.01)) or real(self, x)
    x = ca.SX.sym("x", 2)
    nlp = NLP(key="r", x=x, p=ca.SX.sym("p", 0), f=100 * (x[1] - x[0] ** 2) ** 2 + (1 - x[0]) ** 2, g=ca.SX(0, 1),
              lbx=-10 * np.ones(2), ubx=10 * np.ones(2), lbg=np.zeros(0), ubg=np.zeros(0))
    built = uno_nlp.BACKENDS[0].build(nlp, "default")
    if sys.argv[2] == "two-threads":  # a thread with SIGINT unblocked, as an unpinned BLAS pool's
        threading.Thread(target=time.sleep, args=(5,), daemon=True).start()
    subprocess.Popen(["sh", "-c", f"sleep 0.1; kill -INT {os.getpid()}"])
    result = built.solve(NLPData(p=np.zeros(0), x0=np.array([-1.2, 1.0])))
    # the handler ran once Uno was done: no evaluation came after it
    print(result.status, result.iterations, len(calls), all(n == len(evaluations) for n in calls))
""")


@pytest.mark.parametrize("disposition,threads,status,calls", [
    ("ignored", "one-thread", "optimal", "0"), ("handled", "one-thread", "optimal", "1"),
    ("handled", "two-threads", "error", "1")])
def test_a_sigint_during_a_solve_is_the_processs_not_unos(disposition, threads, status, calls):
    """Uno sets its own SIGINT handler for the length of a solve; in a process whose one thread
    solves (a worker: BLAS pools pinned) a SIGINT then neither stops the solve nor is lost: a
    worker ignores it, a handler (``--in-process``'s) runs once the solve is done. Where another
    thread takes it, Uno stops (USER_INTERRUPTION) and the handler still runs, after the solve."""
    env = {**os.environ, "PYTHONPATH": str(REPO), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1"}
    proc = subprocess.run([sys.executable, "-c", _SIGINT_SCRIPT, disposition, threads], env=env, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    got_status, iterations, got_calls, after = proc.stdout.split()
    assert (got_status, got_calls, after) == (status, calls, "True")
    if status == "optimal":
        assert int(iterations) > 10  # the solve ran for over 0.1 s and was not cut short


@pytest.mark.slow
def test_a_bundled_case_end_to_end_through_the_command_line(tmp_path):
    """Both presets on the max-stiffness point of eq. 10, as a run: verified rows, Uno's own
    iteration counts and times, and unopy's version in run.json."""
    out = tmp_path / "run"
    proc = run_cli("run", "--problem-file", "stiffness_shaping.toml", "--instance", "centre-max-stiffness-full",
                   "--backend", "uno-ipopt,uno-filtersqp", "--smoother", "none", "--settings", "default,high_accuracy",
                   "--out", str(out), timeout=300)
    assert proc.returncode == 0, proc.stderr
    frame = pd.read_parquet(out / "results.parquet")
    assert set(zip(frame["backend"], frame["settings"])) == {(b, s) for b in PRESETS for s in ("default", "high_accuracy")}
    assert frame["verified"].all() and frame["success"].all() and (frame["status"] == "optimal").all()
    assert (frame["iterations"] > 0).all() and (frame["backend_solve_time_s"] > 0).all()
    assert (frame["backend_solve_time_s"] <= frame["solve_time_s"]).all()
    assert set(frame.loc[frame["settings"] == "high_accuracy", "tolerance_scale"]) == {1e-3}
    run = json.loads((out / "run.json").read_text())
    assert run["packages"]["unopy"] == unopy_version()
    assert set(run["providers"]["backends"]) == set(PRESETS)
    assert all(v.startswith("ocsuite ") for v in run["providers"]["backends"].values())


def unopy_version() -> str:
    from importlib.metadata import version

    return version("unopy")
