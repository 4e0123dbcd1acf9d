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
    """The suite's own disk cache (``ocsuite.cache``): nothing read from the user's."""
    os.environ["OCSUITE_CACHE_DIR"] = str(tmp_path_factory.mktemp("cache"))


@pytest.fixture(scope="module")
def instances():
    from ocsuite.problems.instances import load_instance_file

    return {inst.name: inst for inst in load_instance_file(BUNDLED)}
