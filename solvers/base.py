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


class NLPBackend(Backend):
    """An NLP solver; it also runs ``nlp-sequence`` formulations, one solve per step."""

    kinds = ("nlp", "nlp-sequence")

    def build_nlp(self, nlp: Any, settings: str) -> BuiltSolver:  # pragma: no cover
        raise NotImplementedError

    def build(self, formulation: Any, settings: str) -> BuiltSolver:
        if formulation.kind == "nlp-sequence":
            return SequenceSolver(self.build_nlp(formulation.nlp, settings))
        return self.build_nlp(formulation, settings)


class SequenceSolver:
    """Solves the steps of a sequence in order; the answer is every step's x, stacked.

    A step that fails still hands its x (or, without a finite one, the previous answer)
    to the next step; the problem's verification counts the failed points.
    """

    def __init__(self, inner: BuiltSolver):
        self.inner = inner

    def solve(self, data: Any) -> SolveResult:
        answers: list[np.ndarray] = []
        statuses: list[str] = []
        iterations, backend_time = 0, 0.0
        for k in range(data.count):
            step = data.step(k, answers)
            result = self.inner.solve(step)
            x = result.x if result.x is not None and np.all(np.isfinite(result.x)) else None
            answers.append(x if x is not None else (answers[-1] if answers else np.asarray(step.x0, float)))
            statuses.append(result.status)
            iterations += result.iterations or 0
            backend_time = backend_time + result.backend_time_s if result.backend_time_s is not None else None
        bad = [(k, s) for k, s in enumerate(statuses) if s not in ("optimal", "feasible")]
        if not bad:
            status = "optimal" if all(s == "optimal" for s in statuses) else "feasible"
        else:
            counts: dict[str, int] = {}
            for _, s in bad:
                counts[s] = counts.get(s, 0) + 1
            status = max(counts, key=counts.get)
        message = f"{len(bad)}/{data.count} steps not solved (first: step {bad[0][0]}, {bad[0][1]})" if bad else ""
        return SolveResult(
            x=np.concatenate(answers), status=status,
            backend_status=f"{data.count - len(bad)}/{data.count} steps solved",
            iterations=iterations, backend_time_s=backend_time, message=message,
        )
