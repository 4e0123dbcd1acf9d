"""What a run records about where it ran (run.json)."""

from __future__ import annotations

import datetime as _dt
import importlib.metadata
import os
import platform
import secrets
import subprocess
import sys
from pathlib import Path

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                    "BLIS_NUM_THREADS", "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")
PACKAGES = ("casadi", "scipy", "numpy", "osqp", "qpsolvers", "toppra", "ruckig", "pandas",
            "pyarrow", "matplotlib", "jsonschema", "tqdm", "clarabel", "daqp", "highspy",
            "piqp", "proxsuite", "quadprog", "scs", "ecos", "cvxopt", "qpalm", "numba", "dask",
            "distributed")


def pin_threads() -> dict:
    """Pin BLAS/OpenMP pools to one thread for every worker started after this call."""
    for name in THREAD_VARIABLES:
        os.environ[name] = "1"
    return {name: os.environ[name] for name in THREAD_VARIABLES}


def new_run_id() -> str:
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    return f"{stamp}-{secrets.token_hex(3)}"


SOURCE_DIR = Path(__file__).resolve().parent.parent


def _checkout() -> Path | None:
    """The ocsuite checkout: the source tree of this package, or, for an installed copy,
    the working directory when it is an ocsuite checkout."""
    for candidate in (SOURCE_DIR, Path.cwd()):
        pyproject = candidate / "pyproject.toml"
        if (candidate / ".git").exists() and pyproject.is_file() and 'name = "ocsuite"' in pyproject.read_text():
            return candidate
    return None


def _git(*args: str) -> str | None:
    checkout = _checkout()
    if checkout is None:
        return None
    try:
        out = subprocess.run(["git", *args], cwd=checkout, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def package_versions() -> dict:
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def describe(run_id: str, argv: list[str], suite: str, suite_hash: str, executor: str, workers: int) -> dict:
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain")
    from ocsuite import __version__

    return {
        "run_id": run_id,
        "ocsuite_version": __version__,
        "started_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "command": argv,
        "suite": suite,
        "suite_hash": suite_hash,
        "git_commit": commit,
        "git_dirty": bool(status) if status is not None else None,
        "python": sys.version.split()[0],
        "os": platform.platform(),
        "cpu_model": cpu_model(),
        "cores": os.cpu_count(),
        "threads": {name: os.environ.get(name) for name in THREAD_VARIABLES},
        "executor": executor,
        "workers": workers,
        "packages": package_versions(),
    }
