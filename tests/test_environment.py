"""run.json's environment: whether the installed versions are the pinned ones of constraints.txt."""

import importlib.metadata
import sys

from ocsuite.benchmarks.reporting import environment
from ocsuite.benchmarks.report import environment_table
from tests.conftest import REPO

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def test_a_constraints_file_that_disagrees_lists_the_differing_packages(tmp_path, monkeypatch):
    pandas = importlib.metadata.version("pandas")
    fake = tmp_path / "constraints.txt"
    fake.write_text(f"# a comment\nNumPy==0.0.1\npandas=={pandas}\nno_such_package_ocsuite==1.0\n")
    monkeypatch.setattr(environment, "constraints_path", lambda: fake)
    info = environment.describe("r1", ["ocsuite", "run"], "smoke", "0" * 64, "local", 1)
    assert info["pinned"] is False
    assert info["pin_differences"] == [
        {"package": "no-such-package-ocsuite", "pinned": "1.0", "installed": None},
        {"package": "numpy", "pinned": "0.0.1", "installed": importlib.metadata.version("numpy")},
    ]
    rows = dict(environment_table(info).frame.itertuples(index=False))
    assert rows["constraints.txt"] == "2 packages differ from the pins"
    assert rows["differs: numpy"] == f"{importlib.metadata.version('numpy')} (pinned 0.0.1)"
    assert rows["differs: no-such-package-ocsuite"] == "not installed (pinned 1.0)"
    # the same file with the installed versions: pinned, and the report says so
    fake.write_text(f"numpy=={importlib.metadata.version('numpy')}\npandas=={pandas}\n")
    info = environment.describe("r1", ["ocsuite", "run"], "smoke", "0" * 64, "local", 1)
    assert (info["pinned"], info["pin_differences"]) == (True, [])
    assert dict(environment_table(info).frame.itertuples(index=False))["constraints.txt"] == "every version as pinned"
    # no constraints file (an installed copy outside a checkout): not recorded, not reported
    monkeypatch.setattr(environment, "constraints_path", lambda: None)
    info = environment.describe("r1", ["ocsuite", "run"], "smoke", "0" * 64, "local", 1)
    assert info["pinned"] is None and "constraints.txt" not in dict(environment_table(info).frame.itertuples(index=False))


def test_the_committed_constraints_pin_every_dependency():
    pins = environment.read_constraints(REPO / environment.CONSTRAINTS)
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    required = [d for d in project["dependencies"] + project["optional-dependencies"]["test"] if "python_version" not in d]
    names = {environment._normalise(d.split("[")[0].split(">")[0].split("=")[0].strip()) for d in required}
    names |= {environment._normalise(n) for n in environment.PACKAGES}  # the solvers of qpsolvers' extras too
    assert names - set(pins) == set()
