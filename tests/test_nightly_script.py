""".ci/nightly, the script the scheduled workflow calls: run, compare, report, exit status."""

import pytest
import json
import os
import subprocess
import sys

import pandas as pd

from tests.conftest import REPO
from tests.test_history import synthetic_history

pytestmark = pytest.mark.slow  # subprocess runs of whole suites or many cases: the full tier only

SCRIPT = REPO / ".ci" / "nightly"
# one instance and one backend of every problem: the script's steps, not the suite, are tested here
# (tests/test_smoke.py runs the whole smoke suite)
EVERY_PROBLEM = ["smoke", "--instance", "centre-max-stiffness-full,paper-eq20,planar-coarse,paper-step,circle-36",
                 "--backend", "casadi-ipopt,qpsolvers-daqp,scipy-highs,pid-impulse", "--smoother", "none"]
FEW = ["smoke", "--problem", "stiffness_shaping", "--instance", "centre-max-stiffness-*",
       "--backend", "casadi-ipopt", "--smoother", "none"]


def nightly(args, out, baseline="", fail_on="", plugins=""):
    env = {**os.environ, "OCSUITE_PYTHON": sys.executable, "OCSUITE_OUT": str(out), "OCSUITE_BASELINE": baseline,
           "OCSUITE_FAIL_ON": fail_on, "OCSUITE_PLUGINS": plugins, "PYTHONPATH": str(REPO)}
    return subprocess.run(["bash", str(SCRIPT), *args], env=env, capture_output=True, text=True, timeout=600)


def test_the_script_runs_a_suite_and_reports(tmp_path):
    out = tmp_path / "runs" / "smoke"
    out.parent.mkdir()
    synthetic_history(step=("mid", 7, 2.0)).to_csv(out.parent / "history.csv", index=False)  # the store's history
    proc = nightly(EVERY_PROBLEM, out)
    assert proc.returncode == 0, proc.stderr[-3000:]
    frame = pd.read_parquet(out / "results.parquet")
    assert len(frame) == len(json.loads((out / "cases.json").read_text())["cases"])
    assert set(frame["problem"]) == {"stiffness_shaping", "slider_planning", "inverse_accommodation",
                                     "accommodation_region", "impulse_scheduling"}
    assert (out / "report.html").is_file() and (out / "report.md").is_file()
    assert f"report: {out}/report.html" in proc.stdout
    # the summary names the steps of the history (no baseline: every one)
    summary = proc.stdout.split("history: ", 1)[1].splitlines()
    assert summary[0].endswith("20 runs of suite nightly; 1 change")
    assert summary[1].split()[2:4] == ["mid", "time"] and "run07  07cccccccc" in summary[1]


def test_the_script_fails_on_a_regression_and_only_then(tmp_path):
    base = tmp_path / "base"
    assert nightly(FEW, base).returncode == 0
    checks = "success,objective,status,missing"  # one repeat: times are not tested
    same = nightly(FEW, tmp_path / "same", baseline=str(base), fail_on=checks)
    assert same.returncode == 0, same.stdout + same.stderr[-2000:]
    assert "## Regressions (0)\n" in (tmp_path / "same" / "compare.md").read_text()
    assert "Comparison with base" in (tmp_path / "same" / "report.html").read_text()
    wrong = nightly(FEW, tmp_path / "wrong", baseline=str(base), fail_on=checks, plugins="tests.plugin_wrong_ipopt")
    assert wrong.returncode == 1, wrong.stdout + wrong.stderr[-2000:]
    compared = (tmp_path / "wrong" / "compare.md").read_text()
    assert "## Regressions (2)\n" in compared and compared.count("| success |") == 2
