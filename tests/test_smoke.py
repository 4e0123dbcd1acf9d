"""The smoke suite end to end through the command line, and its report."""

import pandas as pd
import pytest

from ocsuite.benchmarks.cli import main
from ocsuite.problems import problem_names
from ocsuite.backend import STATUSES
from tests.conftest import run_cli

pytestmark = pytest.mark.slow  # subprocess runs of whole suites or many cases: the full tier only


def test_smoke_suite_runs_and_reports(tmp_path):
    out = tmp_path / "smoke"
    proc = run_cli("run", "--suite", "smoke", "--jobs", "2", "--no-report", "--out", str(out))  # reported twice below
    assert proc.returncode == 0, proc.stderr
    frame = pd.read_parquet(out / "results.parquet")
    assert frame["status"].isin(STATUSES).all()
    assert set(frame["problem"]) == set(problem_names())
    assert frame["case_id"].is_unique
    # success is exactly "solver said solved" and "the model agreed"
    assert (frame["success"] == (frame["status"].isin(["optimal", "feasible"]) & frame["verified"])).all()
    iso = frame[(frame.instance == "centre-isotropic-full") & frame.success]
    assert (iso["metric_kappa"] <= 1.01).any()
    ruckig = frame[(frame.smoother == "ruckig") & frame.success]
    single = ruckig[ruckig.problem == "stiffness_shaping"]
    assert len(single) and single["metric_motion_duration_s"].gt(0).all()
    planned = frame[(frame.problem == "slider_planning") & frame.success]
    assert {"none", "ruckig", "toppra"} <= set(planned.smoother)
    assert planned.loc[planned.smoother != "none", "metric_duration_s"].gt(0).all()
    assert planned["artifact"].notna().all()
    assert frame.loc[frame.smoother == "none", "smooth_time_s"].eq(0).all()

    # once: that the same run gives byte-identical reports is tests/test_report.py's
    first = run_cli("report", str(out), "--out", str(tmp_path / "a"))
    assert first.returncode == 0, first.stderr
    text = (tmp_path / "a" / "report.md").read_text()
    assert "## stiffness_shaping" in text and "| casadi-ipopt | default |" in text
    assert "![circle-36: slider trajectories](slider_planning_circle-36_sliders.png)" in text
    assert (tmp_path / "a" / "slider_planning_circle-36_sliders.png").stat().st_size > 1000


def test_list_suites_and_the_examples_of_every_subcommand(capsys):
    assert main(["list", "--suites"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("bundled suites")
    suites = {line.split()[0]: line for line in lines[1:]}
    assert set(suites) == {"nightly", "paper", "scaling", "smoke"}
    assert " history " in suites["nightly"] and "history" not in suites["smoke"]
    assert "Every problem present, a few cases" in suites["smoke"]
    assert int(suites["smoke"].split()[1]) < int(suites["nightly"].split()[1])
    for command in ("list", "run", "report", "compare", "merge", "history"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        assert f"examples:\n  ocsuite {command}" in capsys.readouterr().out, command


def test_list_shows_backends_and_availability():
    proc = run_cli("list")
    assert proc.returncode == 0
    for name in ("casadi-ipopt", "casadi-sqpmethod", "casadi-qrsqp", "scipy-slsqp", "scipy-trust-constr", "ruckig"):
        assert name in proc.stdout
    assert "available" in proc.stdout and "centre-isotropic-full" in proc.stdout


def test_figure_file_names_are_safe_for_any_instance_name():
    from ocsuite.benchmarks.reporting.figures import safe_name

    assert safe_name("random-n3/seed=200") == "random-n3_seed_200"
    assert "/" not in safe_name("grid/x=-100,y=50")


def test_the_default_suite_uses_only_installed_backends():
    from ocsuite import registry
    from ocsuite.benchmarks.running.suite import DEFAULT_SUITE, Selection, plan_suite

    used = {case.backend for case in plan_suite(DEFAULT_SUITE, Selection()).cases}
    assert "qpsolvers-qpalm" in used
    assert [name for name in sorted(used) if not registry.get_backend(name).available()] == []


def test_list_says_how_to_install_a_missing_backend(capsys, monkeypatch):
    from ocsuite.benchmarks.cli import main
    from ocsuite.solvers.qp import QpsolversBackend

    monkeypatch.setattr(QpsolversBackend, "available", lambda self: self.solver != "qpalm")
    assert main(["list"]) == 0
    line = next(line for line in capsys.readouterr().out.splitlines() if "qpsolvers-qpalm" in line)
    assert line.endswith("not installed (pip install qpalm)")
