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

    from ocsuite import registry
    from ocsuite.problems import problem_names

    names = {p.name for p in entry_points(group="ocsuite.problems")}
    assert {"stiffness_shaping", "slider_planning", "inverse_accommodation", "accommodation_region",
            "impulse_scheduling"} <= names <= set(problem_names()) | {"nearest_point"}
    families = {p.name for p in entry_points(group="ocsuite.backends")}
    assert {"casadi-nlp", "scipy-nlp", "qp", "impulse-controllers"} <= families
    assert {"casadi-ipopt", "osqp", "pid-impulse"} <= set(registry.backends())


@pytest.fixture(scope="module")
def broken_path(tmp_path_factory):
    """A directory on the path with two third-party distributions whose entry points cannot be
    used: a problem whose module does not import, and a backend family that is not a list."""
    site = tmp_path_factory.mktemp("broken")
    for name, group, value in (("broken_problem", "ocsuite.problems", "no_such_module_xyz:PROBLEM"),
                               ("broken_backends", "ocsuite.backends", "json:dumps")):
        info = site / f"{name}-0.1.0.dist-info"
        info.mkdir()
        (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1.0\n")
        (info / "entry_points.txt").write_text(f"[{group}]\n{name} = {value}\n")
    return str(site)


def test_a_broken_plugin_is_listed_as_unavailable_and_the_rest_works(broken_path, tmp_path):
    listed = _cli(broken_path, "list", cwd=tmp_path)
    assert listed.returncode == 0, listed.stderr
    assert "broken_problem: unavailable (entry point ocsuite.problems:broken_problem (no_such_module_xyz:PROBLEM): " \
           "cannot load it (ModuleNotFoundError: No module named 'no_such_module_xyz'))" in listed.stdout
    assert "broken_backends: unavailable (entry point ocsuite.backends:broken_backends (json:dumps): expected a list of " \
           "Backend objects)" in listed.stdout
    assert "stiffness_shaping.toml" in listed.stdout and "casadi-ipopt" in listed.stdout  # the listing goes on
    out = tmp_path / "run"
    run = _cli(broken_path, "run", "--problem", "inverse_accommodation", "--instance", "paper-eq20", "--backend", "scipy-lsq",
               "--smoother", "none", "--out", str(out), cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    report = _cli(broken_path, "report", str(out), "--out", str(tmp_path / "report"), cwd=tmp_path)
    assert report.returncode == 0, report.stderr


def test_an_instance_file_of_a_broken_plugin_names_its_error(broken_path, tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text('problem = "broken_problem"\n[[instance]]\nname = "a"\n')
    proc = _cli(broken_path, "run", "--problem-file", str(path), "--out", str(tmp_path / "run"), cwd=tmp_path)
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1
    assert "problem: 'broken_problem' is unavailable: entry point ocsuite.problems:broken_problem" in proc.stderr
    assert not (tmp_path / "run").exists()
