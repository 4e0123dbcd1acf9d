"""The uniform backend signature and the result a backend hands back.

A backend accepts formulation kinds (DESIGN.md section 2), never a paper problem.
``build`` is called once per formulation and settings profile; the returned solver's
``solve`` is then called for every instance that shares the formulation.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

STATUSES = ("optimal", "feasible", "infeasible", "max_iter", "timeout", "crashed",
            "error", "unavailable", "skipped")
SETTINGS = ("default", "high_accuracy")


@dataclass
class SolveResult:
    x: np.ndarray | None
    status: str
    backend_status: str
    iterations: int | None = None
    backend_time_s: float | None = None
    message: str = ""


class BuiltSolver(Protocol):
    def solve(self, data: Any) -> SolveResult: ...


class Backend:
    """Base class: ``name``, accepted ``kinds``, the Python packages it needs."""

    name: str = ""
    kinds: tuple[str, ...] = ()
    packages: tuple[str, ...] = ()

    def available(self) -> bool:
        return all(importlib.util.find_spec(p) is not None for p in self.packages)

    def build(self, formulation: Any, settings: str) -> BuiltSolver:  # pragma: no cover
        raise NotImplementedError
