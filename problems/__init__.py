"""Paper problems: models, problem definitions and their declarative instance files.

A problem module exposes ``NAME``, ``FORMULATION_VERSION`` (bumped when its model, a
formulation or its verification changes), ``MOTION_KIND`` (what its smoothers receive),
``SCHEMA`` (JSON schema of its instance file), ``expand(doc, source) -> [Instance]``,
``formulations(instance)``, ``formulation_kind(formulation)``,
``formulation_key(instance, formulation)`` (equal keys share one built solver),
``objective_sense(instance)``, ``build(instance, formulation)`` (a formulation of
problems.formulation), ``data(instance, formulation)``, ``verify(instance, formulation,
x) -> Verification``, ``motion(instance, formulation, x)`` and ``score_motion(instance,
formulation, x, trajectory)``. Problems know nothing about backends.
"""

from __future__ import annotations

import importlib
from types import ModuleType

PROBLEMS = {
    "stiffness_shaping": "problems.stiffness_shaping",
    "slider_planning": "problems.slider_planning",
    "inverse_accommodation": "problems.inverse_accommodation",
    "accommodation_region": "problems.accommodation_region",
    "impulse_scheduling": "problems.impulse_scheduling",
}


def problem_names() -> list[str]:
    return list(PROBLEMS)


def get_problem(name: str) -> ModuleType:
    return importlib.import_module(PROBLEMS[name])
