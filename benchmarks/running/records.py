"""The records a run is made of: the instance files it reads, its cases and its rows.

A case refers to its instance by the instance file (``source``, whose SHA-256 the run
records once in ``cases.json``) and the instance's name; the instance data is read from
the file when the run starts (or resumes) and travels to the worker with the case, so
workers need no file system. A row is one finished case: its identity, its status, its
times and the problem's own metrics (``metric_<name>`` columns in the results table).
``SCHEMA_VERSION`` is written into ``cases.json``, ``run.json`` and every row.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Iterable
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from ocsuite.backend import STATUSES, SUCCESS_STATUSES

SCHEMA_VERSION = 2
#: characters of a message the results table keeps; a longer one keeps its start there and
#: its whole text in the case's artifacts (``artifacts/<hash>.message.txt``), named in the message
MESSAGE_LIMIT = 2000


@dataclass(frozen=True)
class Source:
    """An instance file as the run planned it."""

    name: str    # how rows and messages name it (a bundled file: <paper package>/<file>)
    path: str    # where it was read, absolute; empty for a bundled file (found through its package)
    sha256: str

    @classmethod
    def of(cls, name: str, path: Path, bundled: bool = False) -> "Source":
        return cls(name, "" if bundled else str(Path(path).resolve()), hashlib.sha256(Path(path).read_bytes()).hexdigest())


@dataclass(frozen=True)
class Case:
    """One cell of the case matrix."""

    case_id: str
    suite: str
    problem: str
    instance: str   # the instance's name in its file
    source: str     # the instance file's name (a key of the run's sources)
    formulation: str
    backend: str
    settings: str
    smoother: str
    repeat: int
    seed: int
    timeout_s: float
    formulation_version: str
    run_id: str | None = None
    executor: str | None = None
    workers: int | None = None
    convergence: bool = False  # record the case's convergence history (the suite's ``convergence``)

    @property
    def group(self) -> tuple:
        """The solver group: cases with equal groups share built solvers, run on one
        worker in plan order and are never split between workers or shards."""
        return (self.problem, self.source, self.formulation, self.backend, self.settings)

    @property
    def batch(self) -> tuple:
        """The case without its repeat: a worker runs the repeats of a batch together,
        their solves timed back to back (:func:`benchmarks.worker.run_repeats`)."""
        return (*self.group, self.instance, self.smoother)

    def to_dict(self) -> dict:
        # every field is a scalar: no need for asdict's recursive copy (a 10^5-case plan)
        return {name: getattr(self, name) for name in CASE_FIELDS}

    @classmethod
    def from_dict(cls, doc: dict) -> "Case":
        return cls(**{k: v for k, v in doc.items() if k in _CASE_NAMES})


CASE_FIELDS = tuple(f.name for f in fields(Case))
_CASE_NAMES = frozenset(CASE_FIELDS)

CORE_COLUMNS = (
    "run_id", "suite", "problem", "instance", "formulation", "backend", "settings",
    "smoother", "repeat", "seed", "status", "verified", "success", "objective",
    "primal_residual", "iterations", "build_time_s", "solve_time_s", "smooth_time_s",
    "wall_time_s", "backend_status", "message",
)
# numbers, NaN where a row has none: a column of a run whose every row lacks one (each
# crashed) is still numeric in the table
NUMBER_COLUMNS = ("objective", "primal_residual", "iterations", "build_time_s", "solve_time_s", "smooth_time_s",
                  "wall_time_s", "backend_solve_time_s", "peak_rss_mb", "timeout_s", "tolerance_scale",
                  "size", "variables", "constraints", "nonzeros")
EXTRA_COLUMNS = ("case_id", "objective_sense", "backend_solve_time_s", "peak_rss_mb", "timeout_s", "executor",
                 "workers", "warm_start", "tolerance_scale", "formulation_version", "schema_version")
# columns added while the schema version stayed: rows written before them lack them (NaN in the
# table), so a run of that version still loads and ROW_SCHEMA does not require them
OPTIONAL_COLUMNS = ("peak_rss_mb",)


@dataclass
class Row:
    """One finished case. ``metrics`` become ``metric_<name>`` columns; ``artifacts``
    (arrays) are stored beside the row for the figures, never in the table, and so is
    ``convergence``, the case's convergence history (arrays per iteration), in a file of
    its own."""

    case_id: str
    run_id: str | None
    suite: str
    problem: str
    instance: str
    formulation: str
    backend: str
    settings: str
    smoother: str
    repeat: int
    seed: int
    timeout_s: float
    executor: str | None
    workers: int | None
    formulation_version: str
    status: str = "error"
    verified: bool = False
    success: bool = False
    objective: float | None = None
    objective_sense: str | None = None
    primal_residual: float | None = None
    iterations: int | None = None
    build_time_s: float = 0.0
    solve_time_s: float = math.nan
    smooth_time_s: float = 0.0
    wall_time_s: float = math.nan
    backend_solve_time_s: float | None = None
    # MiB: the process's peak resident memory over the case's build, warm-up and timed solves
    # (ocsuite.benchmarks.running.memory); None where no worker measured it (crashed, timeout)
    peak_rss_mb: float | None = None
    backend_status: str = ""
    message: str = ""
    warm_start: bool | None = None
    tolerance_scale: float | None = None
    # how large the case is: the problem's own size (Problem.size, e.g. the path's points)
    # and the built formulation's variable, constraint and nonzero counts (formulation_size)
    size: float | None = None
    variables: int | None = None
    constraints: int | None = None
    nonzeros: int | None = None
    metrics: dict[str, Any] = field(default_factory=dict)
    artifacts: dict[str, Any] = field(default_factory=dict)
    convergence: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def for_case(cls, case: Case) -> "Row":
        """A row with the case's identity filled in and every result empty."""
        return cls(case_id=case.case_id, run_id=case.run_id, suite=case.suite, problem=case.problem,
                   instance=case.instance, formulation=case.formulation, backend=case.backend,
                   settings=case.settings, smoother=case.smoother, repeat=case.repeat, seed=case.seed,
                   timeout_s=case.timeout_s, executor=case.executor, workers=case.workers,
                   formulation_version=case.formulation_version)

    def finish(self, wall_time_s: float) -> None:
        """Decide success (the backend's word and the problem's check) and explain a failure."""
        self.success = bool(self.status in SUCCESS_STATUSES and self.verified)
        if not self.success and not self.message:
            self.message = failure_message(self)
        self.wall_time_s = wall_time_s

    def to_record(self) -> dict:
        """The row as the results table stores it (metrics flattened, arrays left out)."""
        record = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("metrics", "artifacts", "convergence")}
        record["schema_version"] = SCHEMA_VERSION
        record.update({f"metric_{k}": v for k, v in self.metrics.items()})
        return record


def failure_message(row: Row) -> str:
    """Why a row is not a success, where the backend gave no message of its own."""
    if row.status in SUCCESS_STATUSES:
        residual = row.primal_residual
        detail = f" (primal residual {residual:.3g})" if isinstance(residual, float) and math.isfinite(residual) else ""
        return f"reported {row.status} but the problem's verification rejected the answer{detail}"
    if row.backend_status:
        return f"{row.backend} returned status {row.backend_status!r} ({row.status})"
    return f"{row.backend}: {row.status} without a message"


_number = {"type": ["number", "null"]}
ROW_SCHEMA = {
    "type": "object",
    "required": [name for name in CORE_COLUMNS + EXTRA_COLUMNS if name not in OPTIONAL_COLUMNS],
    "properties": {
        **{name: {"type": "string", "minLength": 1} for name in
           ("case_id", "suite", "problem", "instance", "formulation", "backend", "settings", "smoother",
            "formulation_version")},
        "status": {"enum": list(STATUSES)},
        "verified": {"type": "boolean"}, "success": {"type": "boolean"},
        "repeat": {"type": "integer", "minimum": 0}, "seed": {"type": "integer"},
        "iterations": {"type": ["integer", "null"], "minimum": 0},
        "objective": _number, "primal_residual": _number, "backend_solve_time_s": _number,
        "peak_rss_mb": {"type": ["number", "null"], "exclusiveMinimum": 0},
        "build_time_s": {"type": "number", "minimum": 0}, "smooth_time_s": {"type": "number", "minimum": 0},
        "solve_time_s": {"type": "number"}, "wall_time_s": {"type": "number", "minimum": 0},
        "objective_sense": {"enum": ["min", "max", None]},
        "backend_status": {"type": "string"}, "message": {"type": "string"},
        "warm_start": {"type": ["boolean", "null"]}, "tolerance_scale": {"type": ["number", "null"], "exclusiveMinimum": 0},
        "schema_version": {"const": SCHEMA_VERSION},
        "size": _number, **{name: {"type": ["integer", "null"], "minimum": 0} for name in ("variables", "constraints", "nonzeros")},
    },
    "patternProperties": {"^metric_": {}},
}


def plan_fingerprint(cases: Iterable[Case]) -> str:
    """A hash of a case matrix that depends neither on its order nor on who runs it: each
    case's id, instance file, formulation version, seed, time limit and convergence flag.
    A shard records its whole plan's (``plan_hash`` in run.json, computed before the
    matrix is sliced), and ``merge`` recomputes it from the cases of all the shards."""
    digest = hashlib.sha256()
    for key in sorted((c.case_id, c.source, c.formulation_version, c.seed, float(c.timeout_s), bool(c.convergence))
                      for c in cases):
        digest.update(json.dumps(key).encode() + b"\n")
    return digest.hexdigest()
