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

from ocsuite.errors import InputError

ENTRY_POINT_GROUP = "ocsuite.problems"


@lru_cache(maxsize=1)
def _registry() -> dict:
    from ocsuite.problems.base import Problem, check_problem_members
    from ocsuite.registry import load_entry_points, mark_broken, record_provider

    found: dict[str, Problem] = {}
    for where, problem, source in load_entry_points(ENTRY_POINT_GROUP):
        name = where.split(":", 1)[1].split(" ", 1)[0]
        if not isinstance(problem, Problem):
            mark_broken(ENTRY_POINT_GROUP, name, f"entry point {where}: expected a Problem object, "
                                                 f"got {type(problem).__name__}")
        elif missing := check_problem_members(problem):
            mark_broken(ENTRY_POINT_GROUP, name, f"entry point {where}: {missing[0]}")
        elif problem.name in found and found[problem.name] is not problem:
            mark_broken(ENTRY_POINT_GROUP, name, f"entry point {where}: problem name {problem.name!r} is registered twice")
        else:
            found[problem.name] = problem
            record_provider(ENTRY_POINT_GROUP, problem.name, source)
    return dict(sorted(found.items()))


def broken_problems() -> dict[str, str]:
    """Entry points of ``ocsuite.problems`` that could not be used, with why."""
    from ocsuite.registry import broken_entry_points

    _registry()
    return broken_entry_points(ENTRY_POINT_GROUP)


def problems() -> dict:
    """Every registered problem, by name."""
    return dict(_registry())


def problem_names() -> list[str]:
    return list(_registry())


def get_problem(name: str):
    """The registered problem ``name``; one line naming the broken plugin where its entry
    point failed to load (KeyError for a name nobody registered)."""
    registry = _registry()
    if name not in registry and name in broken_problems():
        raise InputError(f"problem {name}: unavailable: {broken_problems()[name]}")
    return registry[name]
