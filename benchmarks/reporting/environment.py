"""What a run records about where it ran (run.json)."""

from __future__ import annotations

import datetime as _dt
import functools
import importlib.metadata
import os
import platform
import re
import secrets
import subprocess
import sys
from pathlib import Path

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                    "BLIS_NUM_THREADS", "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")
PACKAGES = ("casadi", "scipy", "numpy", "osqp", "qpsolvers", "toppra", "ruckig", "pandas",
            "pyarrow", "matplotlib", "jsonschema", "tqdm", "clarabel", "daqp", "highspy",
            "piqp", "proxsuite", "quadprog", "scs", "ecos", "cvxopt", "qpalm", "numba", "dask",
            "distributed", "unopy")


def pin_threads() -> dict:
    """Pin BLAS/OpenMP pools to one thread for every worker started after this call."""
    for name in THREAD_VARIABLES:
        os.environ[name] = "1"
    return {name: os.environ[name] for name in THREAD_VARIABLES}


def new_run_id() -> str:
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    return f"{stamp}-{secrets.token_hex(3)}"


SOURCE_DIR = Path(__file__).resolve().parents[2]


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


@functools.lru_cache(maxsize=1)
def _dist_info_versions() -> dict[str, str]:
    """Versions from the ``{name}-{version}.dist-info`` folder names on the path (the first
    found wins, as for ``importlib.metadata``): one listing per path entry, no metadata parsed."""
    versions: dict[str, str] = {}
    for entry in sys.path:
        try:
            names = os.listdir(entry or ".")
        except OSError:
            continue
        for folder in names:
            name, dash, version = folder.removesuffix(".dist-info").partition("-")
            if folder.endswith(".dist-info") and dash and version:
                versions.setdefault(_normalise(name), version)
    return versions


@functools.lru_cache(maxsize=None)
def installed_version(name: str) -> str | None:
    """The installed version of a distribution, None where it is not installed."""
    found = _dist_info_versions().get(_normalise(name))
    if found is not None:
        return found
    try:  # another layout (an egg-info, a zip): the metadata itself
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def package_versions() -> dict:
    return {name: installed_version(name) for name in PACKAGES}


CONSTRAINTS = "constraints.txt"  # the pinned environment, at the checkout's root


def read_constraints(path: Path) -> dict[str, str]:
    """``name == version`` pins of a constraints file (``pip freeze`` format), by normalised name."""
    pins = {}
    for line in Path(path).read_text().splitlines():
        match = re.fullmatch(r"\s*([A-Za-z0-9][A-Za-z0-9._-]*)\s*==\s*([^\s;#]+).*", line)
        if match:
            pins[_normalise(match[1])] = match[2]
    return pins


def _normalise(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def constraints_path() -> Path | None:
    checkout = _checkout()
    return checkout / CONSTRAINTS if checkout is not None else None


def pin_check(path: Path | None) -> dict:
    """Whether the installed versions are the constraints file's: ``pinned`` (None without the
    file) and ``pin_differences``, one ``{package, pinned, installed}`` per package that differs."""
    if path is None or not Path(path).is_file():
        return {"pinned": None, "pin_differences": []}
    differences = []
    for name, pinned in sorted(read_constraints(path).items()):
        installed = installed_version(name)
        if installed != pinned:
            differences.append({"package": name, "pinned": pinned, "installed": installed})
    return {"pinned": not differences, "pin_differences": differences}


def pin_rows(info: dict) -> list[list[str]]:
    """The report's environment rows on the constraints file (none for a run that did not record it)."""
    if info.get("pinned") is None:
        return []
    differences = info.get("pin_differences") or []
    state = ("every version as pinned" if info["pinned"] else
             f"{len(differences)} package{' differs' if len(differences) == 1 else 's differ'} from the pins")
    return [[CONSTRAINTS, state]] + [[f"differs: {d['package']}", f"{d['installed'] or 'not installed'} (pinned {d['pinned']})"]
                                     for d in differences]


PROVIDER_GROUPS = (("problems", "ocsuite.problems", "problem"), ("backends", "ocsuite.backends", "backend"),
                   ("smoothers", "ocsuite.smoothers", "smoother"))


def providers(cases) -> dict[str, dict[str, str | None]]:
    """Per kind (problems, backends, smoothers), each one the cases use, by name, with what
    registered it: ``"distribution version"`` (``"ocsuite 0.1.0"``), or ``"module m"`` for a
    module of ``OCSUITE_PLUGINS``."""
    from ocsuite.registry import provider

    return {kind: {name: provider(group, name) for name in sorted({getattr(case, field) for case in cases})}
            for kind, group, field in PROVIDER_GROUPS}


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
        **pin_check(constraints_path()),
    }
