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


def load_entry_points(group: str) -> list[tuple[str, object]]:
    """(entry-point name, loaded object) for every entry point of ``group``, by name; a
    broken third-party package stops the command with one line, not a traceback."""
    from importlib.metadata import entry_points

    from ocsuite.problems.errors import InputError

    loaded = []
    for point in sorted(entry_points(group=group), key=lambda p: (p.name, p.value)):
        try:
            loaded.append((f"{group}:{point.name} ({point.value})", point.load()))
        except Exception as err:
            raise InputError(f"entry point {group}:{point.name} ({point.value}): cannot load it "
                             f"({type(err).__name__}: {err})") from None
    return loaded
