"""Paper problems: models, problem definitions and their declarative instance files.

A problem module exposes ``NAME``, ``SCHEMA`` (JSON schema of its instance file),
``expand(doc, source) -> [Instance]``, ``formulations(instance)``,
``objective_sense(instance)``, ``build(instance, formulation)`` (a formulation of
problems.formulation), ``data(instance, formulation)``, ``verify(instance,
formulation, x)``, ``motion(instance, x)`` and ``score_motion(instance, x, trajectory)``.
Problems know nothing about backends.
"""

from __future__ import annotations

import importlib
from types import ModuleType

PROBLEMS = {
    "stiffness_shaping": "problems.stiffness_shaping",
}


def problem_names() -> list[str]:
    return list(PROBLEMS)


def get_problem(name: str) -> ModuleType:
    return importlib.import_module(PROBLEMS[name])
