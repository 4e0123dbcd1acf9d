"""Discovery by entry points: an external distribution (the example,
examples/ocsuite-bryson-denham) adds a problem through the ``ocsuite.problems`` group and a
backend through ``ocsuite.backends``, is listed and runs, without any change to ocsuite; the
bundled problems and backends are found the same way."""

import json
import os
import subprocess
import sys
from importlib.metadata import PackageNotFoundError, distribution

import pandas as pd
import pytest

from ocsuite.problems.instances import read_toml
from tests.conftest import REPO

pytestmark = pytest.mark.slow  # subprocess runs of whole suites or many cases: the full tier only

EXAMPLE = REPO / "examples" / "ocsuite-bryson-denham"
EXAMPLE_FILE = EXAMPLE / "ocsuite_bryson_denham" / "bryson_denham.toml"


def _installed(name: str) -> bool:
    try:
        distribution(name)
    except PackageNotFoundError:
        return False
    return True


def _entry_points_txt() -> str:
    """The example's entry points (its pyproject.toml), as pip writes them into the metadata."""
    groups = read_toml(EXAMPLE / "pyproject.toml")["project"]["entry-points"]
    return "\n".join(f"[{group}]\n" + "".join(f"{name} = {value}\n" for name, value in points.items())
                     for group, points in groups.items())


@pytest.fixture(scope="module")
def example_path(tmp_path_factory):
    """A directory on the path holding the example distribution's metadata, as pip leaves it."""
    site = tmp_path_factory.mktemp("site")
    info = site / "ocsuite_bryson_denham-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: ocsuite-bryson-denham\nVersion: 0.1.0\n")
    (info / "entry_points.txt").write_text(_entry_points_txt())
    return os.pathsep.join([str(site), str(EXAMPLE)])


def _cli(path: str, *args: str, cwd=None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": path, "OCSUITE_PLUGINS": ""}
    return subprocess.run([sys.executable, "-m", "ocsuite", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)


def test_the_example_package_is_listed_and_runs(example_path, tmp_path):
    listed = _cli(example_path, "list", cwd=tmp_path)
    assert listed.returncode == 0, listed.stderr
    assert "bryson_denham.toml: 2 instances" in listed.stdout
    assert "bryson_denham  ninth-N200  [transcription,shooting]" in listed.stdout
    # the columns line up whatever the longest name and kind list
    line = next(x for x in listed.stdout.splitlines() if x.startswith("  example-ipopt "))
    other = next(x for x in listed.stdout.splitlines() if x.startswith("  casadi-fatrop "))
    assert line.split() == ["example-ipopt", "kinds=nlp,nlp-sequence,ocp", "available"]
    assert line.index("kinds=") == other.index("kinds=") and line.index("available") == other.index("available")
    suite = tmp_path / "suite.toml"
    suite.write_text('name = "example"\n[[entry]]\nproblem_file = "bryson_denham.toml"\n'
                     'backends = ["casadi-ipopt", "example-ipopt"]\n')
    proc = _cli(example_path, "run", "--suite", str(suite), "--out", str(tmp_path / "run"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    frame = pd.read_parquet(tmp_path / "run" / "results.parquet")
    assert set(frame["problem"]) == {"bryson_denham"} and set(frame["backend"]) == {"casadi-ipopt", "example-ipopt"}
    assert len(frame) == 8 and frame["success"].all()  # 2 instances, 2 formulations, 2 backends
    # J* = 4/(9l) = 4 at l = 1/9, within the problem's discretisation bound
    assert ((frame["objective"] - 4.0).abs() / 4.0 <= frame["metric_discretisation_bound"] + 1e-6).all()
    sources = json.loads((tmp_path / "run" / "cases.json").read_text())["sources"]
    assert list(sources) == ["ocsuite_bryson_denham/bryson_denham.toml"] and sources[list(sources)[0]]["path"] == ""


@pytest.mark.skipif(_installed("ocsuite-bryson-denham"), reason="the example distribution is installed here")
def test_without_the_package_the_problem_is_unknown(tmp_path):
    proc = _cli("", "run", "--problem-file", str(EXAMPLE_FILE), "--out", str(tmp_path / "run"), cwd=tmp_path)
    assert proc.returncode == 2 and "problem: expected one of" in proc.stderr and "bryson_denham" in proc.stderr
    assert not (tmp_path / "run").exists()


def test_bundled_problems_and_backends_come_from_entry_points():
    from importlib.metadata import entry_points

    from ocsuite import registry
    from ocsuite.problems import problem_names

    names = {p.name for p in entry_points(group="ocsuite.problems")}
    assert {"stiffness_shaping", "slider_planning", "inverse_accommodation", "accommodation_region",
            "impulse_scheduling"} <= names <= set(problem_names()) | {"bryson_denham"}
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
    assert "broken_problem: unavailable (entry point ocsuite.problems:broken_problem (no_such_module_xyz:PROBLEM) of " \
           "broken_problem 0.1.0: " \
           "cannot load it (ModuleNotFoundError: No module named 'no_such_module_xyz'))" in listed.stdout
    assert "broken_backends: unavailable (entry point ocsuite.backends:broken_backends (json:dumps) of broken_backends " \
           "0.1.0: expected a list of " \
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
