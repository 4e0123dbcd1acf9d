import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
BUNDLED = REPO / "problems" / "cable_robot" / "stiffness_shaping.toml"


def run_cli(*args: str, plugins: str = "", cwd: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run the ``ocsuite`` command line in a fresh interpreter."""
    env = {**os.environ, "PYTHONPATH": str(REPO), "OCSUITE_PLUGINS": plugins}
    return subprocess.run([sys.executable, "-m", "ocsuite", *args], cwd=cwd or REPO,
                          env=env, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(autouse=True, scope="session")
def _own_cache(tmp_path_factory):
    """The suite's own disk cache (``ocsuite.cache``): nothing read from the user's; one for
    all the pytest-xdist workers of a run (the cache writes atomically), so a figure or a
    model fact is computed once per test run, not once per worker."""
    base = tmp_path_factory.getbasetemp()
    root = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    (root / "ocsuite-cache").mkdir(exist_ok=True)
    os.environ["OCSUITE_CACHE_DIR"] = str(root / "ocsuite-cache")


def pytest_collection_modifyitems(items):
    """The files marked slow as a whole first: pytest-xdist hands out files in this order,
    so the long ones start at once and the short ones fill the gaps, not the other way round."""
    def whole_file_slow(item) -> bool:
        marks = getattr(item.module, "pytestmark", [])
        return any(mark.name == "slow" for mark in (marks if isinstance(marks, list) else [marks]))

    def cost(item) -> tuple:
        name = item.path.name
        return (name not in LONGEST, LONGEST.index(name) if name in LONGEST else 0, not whole_file_slow(item))

    items.sort(key=cost)


# the files that take longest (pytest --durations): first, one to a worker
LONGEST = ["test_report.py", "test_smoke.py", "test_committed_results.py"]


@pytest.fixture(scope="module")
def instances():
    from ocsuite.problems.instances import load_instance_file

    return {inst.name: inst for inst in load_instance_file(BUNDLED)}
