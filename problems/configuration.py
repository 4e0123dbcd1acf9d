"""The printed configuration: every value a paper prints, where an instance file uses it,
and every value the paper leaves open as a named, documented choice.

A paper package may keep a ``configuration.toml`` beside its instance files::

    paper = "van Duin, Cook, Li and Alici"

    [[entry]]
    file = "impulse_scheduling.toml"          # an instance file of the package
    key = "defaults.controller.sample_rate_hz"  # a dotted path in it; instance.<name>.<key> for an instance's own
    source = "printed"                        # "printed" (with `printed`) or "choice" (with `reason`)
    printed = 2000.0                          # the printed value in the file's units: must equal the file's
    where = "Sec. 2.3"
    quote = "The system controller is sampled at 2 kHz."

    [[entry]]
    file = "impulse_scheduling.toml"
    key = "defaults.controller.pulse_height"
    source = "choice"
    where = "Sec. 2.3, eq. 7"
    quote = "|f_p| is a fixed pulse height greater than the highest static friction"  # the sentence the choice serves
    reason = "..."

The value shown is always read from the instance file, never copied, and
:func:`check_coverage` reports every number of a file's shared tables (``[defaults]``
and the other top-level tables) that no entry names, so no value goes undocumented.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ocsuite.errors import InputError
from ocsuite.problems.instances import read_toml, validate

SOURCES = ("printed", "choice")
SCHEMA = {
    "type": "object", "additionalProperties": False, "required": ["paper", "entry"],
    "properties": {
        "paper": {"type": "string", "minLength": 1},
        "entry": {"type": "array", "minItems": 1, "items": {
            "type": "object", "additionalProperties": False,
            "required": ["file", "key", "source", "where", "quote"],
            "properties": {"file": {"type": "string", "minLength": 1}, "key": {"type": "string", "minLength": 1},
                           "source": {"enum": list(SOURCES)}, "where": {"type": "string", "minLength": 1},
                           "quote": {"type": "string"}, "reason": {"type": "string", "minLength": 1},
                           "printed": {}},
            "if": {"properties": {"source": {"const": "choice"}}},
            "then": {"required": ["reason"]},
            "else": {"required": ["printed"]}}},
    },
}
TOP_LEVEL = ("problem", "description", "instance")  # not configuration


@dataclass(frozen=True)
class ConfigEntry:
    paper: str
    file: str
    key: str
    value: Any           # as the instance file has it
    source: str          # "printed" or "choice"
    where: str
    quote: str
    reason: str = ""
    printed: Any = None


def _lookup(doc: dict, key: str, source: str) -> Any:
    parts = key.split(".")
    if parts[0] == "instance":
        if len(parts) < 3:
            raise InputError(f"{source}: key {key!r}: expected instance.<name>.<key>")
        matches = [i for i in doc.get("instance", []) if i.get("name") == parts[1]]
        if not matches:
            raise InputError(f"{source}: key {key!r}: no instance named {parts[1]!r}")
        node, parts = matches[0], parts[2:]
    else:
        node = doc
    for part in parts:
        if not isinstance(node, dict) or part not in node:
            raise InputError(f"{source}: key {key!r}: not in the instance file")
        node = node[part]
    return node


def load_configuration(path: Path) -> list[ConfigEntry]:
    """The entries of one ``configuration.toml``, each with the value its instance file holds;
    a printed value that differs from the file's is refused with one line."""
    path = Path(path)
    doc = read_toml(path)
    validate(doc, SCHEMA, path)
    files: dict[str, dict] = {}
    out = []
    for index, raw in enumerate(doc["entry"]):
        where = f"{path}: entry[{index}]"
        file = path.parent / raw["file"]
        if raw["file"] not in files:
            files[raw["file"]] = read_toml(file)
        value = _lookup(files[raw["file"]], raw["key"], where)
        if raw["source"] == "printed" and not _equal(raw["printed"], value):
            raise InputError(f"{where}: printed: {raw['key']} is {value!r} in {raw['file']}, not the printed {raw['printed']!r}")
        out.append(ConfigEntry(doc["paper"], raw["file"], raw["key"], value, raw["source"], raw["where"], raw["quote"],
                               raw.get("reason", ""), raw.get("printed")))
    return out


def _equal(a: Any, b: Any) -> bool:
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b))
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return abs(float(a) - float(b)) <= 1e-12 * max(1.0, abs(float(a)))
    return a == b


def _leaves(node: Any, prefix: str):
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _leaves(value, f"{prefix}.{key}" if prefix else key)
    else:
        yield prefix


def check_coverage(path: Path) -> list[str]:
    """Keys of the shared tables of the instance files named in ``path`` that no entry
    documents (an entry naming a table covers every key below it)."""
    path = Path(path)
    entries = load_configuration(path)
    named = [e.key for e in entries]
    missing = []
    for file in sorted({e.file for e in entries}):
        doc = read_toml(path.parent / file)
        shared = {k: v for k, v in doc.items() if k not in TOP_LEVEL}
        for leaf in _leaves(shared, ""):
            if not any(leaf == key or leaf.startswith(key + ".") for key in named):
                missing.append(f"{file}: {leaf}")
    return missing


def configuration_rows(problem_names: list[str] | None = None) -> list[ConfigEntry]:
    """The configuration entries of every registered problem's package (once per package),
    or of the packages of ``problem_names``."""
    from ocsuite.problems import problems

    seen, out = set(), []
    for name, problem in problems().items():
        if problem_names is not None and name not in problem_names:
            continue
        path = problem.configuration_file()
        if path is None or path in seen:
            continue
        seen.add(path)
        out += load_configuration(path)
    return out
