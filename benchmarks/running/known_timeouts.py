"""Known timeouts: cases that are known to run out of time, skipped instead of run, as
qpbenchmark keeps a table of the cases it does not run.

A paper package lists them in ``known_timeouts.toml`` beside its ``known_limitations.toml``
(read through ``Problem.known_timeouts_file``). Each ``[[timeout]]`` entry covers cases by
glob patterns on the instance, the backend and, optionally, the problem (a package may hold
several), the settings profile and the formulation, and says why (``reason``) and on what
evidence (``evidence``: a measured time, a solver's log). The worker records every repeat of a covered case as ``skipped``,
with the message ``known timeout: <reason>``, before anything is built; there is no flag
to run them anyway (edit the table to). An entry belongs in the table only on evidence
measured: a case that runs out of time once is a ``timeout`` row, not a known timeout.

The format::

    [[timeout]]
    problems = ["slider_planning"]        # optional, default every problem of the package
    instances = ["circle-*"]              # glob patterns, as in known_limitations.toml
    backends = ["casadi-bonmin"]
    settings = ["high_accuracy"]          # optional, default every profile
    formulations = ["transcription"]      # optional, default every formulation
    reason = "<why the case cannot finish within its timeout>"
    evidence = "<what was measured: times, iterations, the solver's last words>"
"""

from __future__ import annotations

import fnmatch
from functools import lru_cache
from pathlib import Path
from typing import Any

from ocsuite.problems.instances import read_toml, validate

_patterns = {"type": "array", "minItems": 1, "items": {"type": "string", "minLength": 1}}
SCHEMA = {
    "type": "object", "additionalProperties": False,
    "properties": {"timeout": {"type": "array", "items": {
        "type": "object", "additionalProperties": False,
        "required": ["instances", "backends", "reason", "evidence"],
        "properties": {
            "problems": _patterns, "instances": _patterns, "backends": _patterns, "settings": _patterns,
            "formulations": _patterns,
            "reason": {"type": "string", "minLength": 1},
            "evidence": {"type": "string", "minLength": 1},
        }}}},
}


def read_known_timeouts(path: Path) -> tuple[dict, ...]:
    """The entries of a known-timeouts file (validated; an empty file has none)."""
    path = Path(path)
    return _read(path, path.stat().st_mtime_ns)


@lru_cache(maxsize=None)
def _read(path: Path, _mtime_ns: int) -> tuple[dict, ...]:  # keyed by the modification time too: an edited file is read again
    doc = read_toml(path)
    validate(doc, SCHEMA, path)
    return tuple(doc.get("timeout", ()))


def _matches(patterns: list[str] | None, value: str) -> bool:
    return patterns is None or any(fnmatch.fnmatchcase(value, p) for p in patterns)


def known_timeout(problem: Any, instance: str, formulation: str, backend: str, settings: str) -> str | None:
    """The reason of the first entry of ``problem``'s known-timeouts file that covers a case,
    or None (no file, or no entry covers it)."""
    path = problem.known_timeouts_file()
    if path is None:
        return None
    for entry in read_known_timeouts(path):
        if (_matches(entry.get("problems"), problem.name) and _matches(entry["instances"], instance)
                and _matches(entry["backends"], backend)
                and _matches(entry.get("settings"), settings) and _matches(entry.get("formulations"), formulation)):
            return entry["reason"]
    return None
