"""Discovery by entry points: an external paper package (tests/example_problem) adds a
problem through the ``ocsuite.problems`` group, is listed and runs, without any change
to ocsuite; the bundled problems and backends are found the same way."""

import json
import os
import subprocess
import sys

import pandas as pd
import pytest

from tests.conftest import REPO

EXAMPLE = REPO / "tests" / "example_problem"


@pytest.fixture(scope="module")
def example_path(tmp_path_factory):
    """A directory on the path holding the example distribution's metadata, as pip leaves it."""
    site = tmp_path_factory.mktemp("site")
    info = site / "ocsuite_example-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: ocsuite-example\nVersion: 0.1.0\n")
    (info / "entry_points.txt").write_text("[ocsuite.problems]\nnearest_point = ocsuite_example:PROBLEM\n")
    return os.pathsep.join([str(site), str(EXAMPLE)])


def _cli(path: str, *args: str, cwd=None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": path, "OCSUITE_PLUGINS": ""}
    return subprocess.run([sys.executable, "-m", "ocsuite", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)


def test_the_example_package_is_listed_and_runs(example_path, tmp_path):
    listed = _cli(example_path, "list", cwd=tmp_path)
    assert listed.returncode == 0, listed.stderr
    assert "nearest_point.toml: 2 instances" in listed.stdout and "nearest_point  outside  [disc]" in listed.stdout
    suite = tmp_path / "suite.toml"
    suite.write_text('name = "example"\n[[entry]]\nproblem_file = "nearest_point.toml"\n'
                     'backends = ["casadi-ipopt", "scipy-slsqp"]\n')
    proc = _cli(example_path, "run", "--suite", str(suite), "--out", str(tmp_path / "run"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    frame = pd.read_parquet(tmp_path / "run" / "results.parquet")
    assert set(frame["problem"]) == {"nearest_point"} and len(frame) == 4
    assert frame["success"].all() and (frame["metric_error_to_closed_form"] < 1e-6).all()
    sources = json.loads((tmp_path / "run" / "cases.json").read_text())["sources"]
    assert list(sources) == ["ocsuite_example/nearest_point.toml"] and sources[list(sources)[0]]["path"] == ""


def test_without_the_package_the_problem_is_unknown(tmp_path):
    proc = _cli("", "run", "--problem-file", str(EXAMPLE / "ocsuite_example" / "nearest_point.toml"),
                "--out", str(tmp_path / "run"), cwd=tmp_path)
    assert proc.returncode == 2 and "problem: expected one of" in proc.stderr and "nearest_point" in proc.stderr
    assert not (tmp_path / "run").exists()


def test_bundled_problems_and_backends_come_from_entry_points():
    from importlib.metadata import entry_points

    from ocsuite import solvers
    from ocsuite.problems import problem_names

    names = {p.name for p in entry_points(group="ocsuite.problems")}
    assert {"stiffness_shaping", "slider_planning", "inverse_accommodation", "accommodation_region",
            "impulse_scheduling"} <= names <= set(problem_names()) | {"nearest_point"}
    families = {p.name for p in entry_points(group="ocsuite.backends")}
    assert {"casadi-nlp", "scipy-nlp", "qp", "impulse-controllers"} <= families
    assert {"casadi-ipopt", "osqp", "pid-impulse"} <= set(solvers.backends())
