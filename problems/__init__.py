"""Paper problems: the problem interface (:mod:`ocsuite.problems.base`), instance files,
formulations, and one package per paper (``cable_robot``, ``accommodation``, ``friction``).

Problems are found through the entry-point group ``ocsuite.problems``: each entry point
names a :class:`~ocsuite.problems.base.Problem` object. The bundled problems register
there too (``pyproject.toml``), so another distribution adds a paper the same way,
without touching this repository.
"""

from __future__ import annotations

if __name__ != "ocsuite.problems":  # the folder is a part of ocsuite, not a package of its own
    raise ImportError(f"{__name__}: import ocsuite.problems instead (install the ocsuite distribution)")

from functools import lru_cache
from importlib.metadata import entry_points

from ocsuite.problems.errors import InputError

ENTRY_POINT_GROUP = "ocsuite.problems"


@lru_cache(maxsize=1)
def _registry() -> dict:
    from ocsuite.problems.base import Problem

    found: dict[str, Problem] = {}
    for point in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda p: (p.name, p.value)):
        try:
            problem = point.load()
        except Exception as err:  # a broken third-party package: one line, not a traceback
            raise InputError(f"entry point {ENTRY_POINT_GROUP}:{point.name} ({point.value}): cannot load it "
                             f"({type(err).__name__}: {err})") from None
        if not isinstance(problem, Problem):
            raise InputError(f"entry point {ENTRY_POINT_GROUP}:{point.name} ({point.value}): expected a Problem object")
        if problem.name in found and found[problem.name] is not problem:
            raise InputError(f"entry point {ENTRY_POINT_GROUP}:{point.name}: problem name {problem.name!r} "
                             "is registered twice")
        found[problem.name] = problem
    return dict(sorted(found.items()))


def problems() -> dict:
    """Every registered problem, by name."""
    return dict(_registry())


def problem_names() -> list[str]:
    return list(_registry())


def get_problem(name: str):
    return _registry()[name]
