"""ocsuite: a benchmark suite for optimal-control problems taken from robotics papers.

One import package. Its parts live in the repository's top-level folders:
``ocsuite.problems`` (``problems/``: the paper packages and the problem interface),
``ocsuite.solvers`` (``solvers/``: the generic backends and smoothers) and
``ocsuite.benchmarks`` (``benchmarks/``: the harness, suites and benchmark scripts).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("ocsuite")
except PackageNotFoundError:  # run from a checkout that is not installed
    __version__ = "0+unknown"


_BROKEN: dict[str, dict[str, str]] = {}


def load_entry_points(group: str) -> list[tuple[str, object]]:
    """(entry point, loaded object) for every entry point of ``group`` that loads, by name.

    A third party's entry point whose import fails is left out and kept, with its error,
    in :func:`broken_entry_points`: ``ocsuite list`` shows it as unavailable and every
    command that does not need it works."""
    from importlib.metadata import entry_points

    loaded = []
    _BROKEN.setdefault(group, {})
    for point in sorted(entry_points(group=group), key=lambda p: (p.name, p.value)):
        where = f"{group}:{point.name} ({point.value})"
        try:
            loaded.append((where, point.load()))
        except Exception as err:  # any import-time failure of someone else's package
            mark_broken(group, point.name, f"entry point {where}: cannot load it ({type(err).__name__}: {err})")
    return loaded


def mark_broken(group: str, name: str, error: str) -> None:
    """Record an entry point of ``group`` that cannot be used, with the one line saying why."""
    _BROKEN.setdefault(group, {})[name] = error.splitlines()[0] if error else error


def broken_entry_points(group: str) -> dict[str, str]:
    """Entry-point name -> the one-line error, for the entry points of ``group`` that failed."""
    return dict(_BROKEN.get(group, {}))
