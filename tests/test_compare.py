"""ocsuite compare: no regression against itself; exactly the slowed or wrong case otherwise."""

import pytest

from tests.conftest import run_cli

CASES = ["--instance", "centre-max-stiffness-*", "--backend", "casadi-ipopt,casadi-sqpmethod",
         "--smoother", "none", "--repeats", "3"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    made = {}
    for label, plugin in (("base", ""), ("slow", "tests.plugin_slow_ipopt"), ("wrong", "tests.plugin_wrong_ipopt")):
        proc = run_cli("run", *CASES, "--out", str(root / label), plugins=plugin)
        assert proc.returncode == 0, proc.stderr
        made[label] = root / label
    return made


def test_a_run_against_itself_has_no_regression(runs):
    proc = run_cli("compare", str(runs["base"]), str(runs["base"]))
    assert proc.returncode == 0, proc.stdout
    assert "## Regressions (0)" in proc.stdout and "4 cases matched" in proc.stdout


def test_a_slower_backend_is_reported_and_only_it(runs):
    proc = run_cli("compare", str(runs["base"]), str(runs["slow"]))
    assert proc.returncode == 1
    regressions = [line for line in proc.stdout.splitlines() if line.endswith("| yes |")]
    assert len(regressions) == 2  # both centre instances, ipopt only
    assert all("casadi-ipopt" in line and "| time |" in line and "rank test p" in line for line in regressions)
    # the same comparison passes when time is not a failing check
    relaxed = run_cli("compare", str(runs["base"]), str(runs["slow"]), "--fail-on", "success,objective,status,missing")
    assert relaxed.returncode == 0


def test_a_wrong_backend_loses_success(runs):
    proc = run_cli("compare", str(runs["base"]), str(runs["wrong"]), "--fail-on", "success,objective,status,missing")
    assert proc.returncode == 1
    regressions = [line for line in proc.stdout.splitlines() if line.endswith("| yes |")]
    assert regressions and all("casadi-ipopt" in line and "| success |" in line for line in regressions)
    assert len(regressions) == 2


def test_bad_compare_arguments(runs, tmp_path):
    proc = run_cli("compare", str(runs["base"]), str(tmp_path))
    assert proc.returncode == 2 and proc.stderr.startswith("ocsuite: error:") and len(proc.stderr.splitlines()) == 1
    proc = run_cli("compare", str(runs["base"]), str(runs["base"]), "--fail-on", "speed")
    assert proc.returncode == 2 and "--fail-on" in proc.stderr
