"""Declarative instance files: TOML read, validated by a JSON schema, expanded.

An instance file names its ``problem``; that problem's module supplies the schema
and turns the validated document into concrete :class:`Instance` objects. Every
failure is an :class:`InputError` whose text names the file, the key and what was
expected, and nothing runs before the whole file has passed.
"""

from __future__ import annotations

import contextlib
import functools
import math
import sys
from collections import Counter
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Iterator

from ocsuite.errors import InputError

if TYPE_CHECKING:
    import jsonschema

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

MAX_DEPTH = 32  # arrays and tables inside one another in an input file
MAX_INTEGER = 2**63 - 1  # TOML's integers are 64-bit; a larger one cannot become a float or an array size


@dataclass(frozen=True)
class Limits:
    """The largest expansions a run accepts, checked before anything is allocated;
    ``ocsuite run --max-instances/--max-points/--max-cases N`` raise them."""

    instances: int = 200_000  # instances per instance file: grid points, Monte-Carlo draws, random targets
    points: int = 100_000  # points per instance: a path's point_count, a schedule's points, a region grid
    cases: int = 200_000  # cases per run, the whole matrix before --shard


# kind -> (what the limit counts, the option of ocsuite run that raises it)
LIMITED = {"instances": ("instances per instance file", "--max-instances"),
           "points": ("points per instance", "--max-points"),
           "cases": ("cases per run", "--max-cases")}
_limits: ContextVar[Limits] = ContextVar("limits", default=Limits())
_file_instances: ContextVar[list[int] | None] = ContextVar("file_instances", default=None)  # while a file expands


def current_limits() -> Limits:
    return _limits.get()


@contextlib.contextmanager
def using_limits(limits: Limits) -> Iterator[None]:
    token = _limits.set(limits)
    try:
        yield
    finally:
        _limits.reset(token)


def limit_error(where: str, count: int, kind: str, at_least: bool = False) -> InputError:
    what, option = LIMITED[kind]
    return InputError(f"{where}: {'at least ' if at_least else ''}{count} {kind}, more than the limit of "
                      f"{getattr(current_limits(), kind)} {what} (raise it with ocsuite run {option} N)")


def check_count(source: str, where: list, count: int | float, kind: str) -> int:
    """A count a problem is about to expand (``kind`` ``instances``: grid points, draws,
    random targets, summed over the file; ``points``: points of one instance), checked
    against the limits before anything is allocated. Returns it as an int."""
    count = int(count)
    total = count
    used = _file_instances.get()
    if kind == "instances" and used is not None:
        used[0] += count
        total = used[0]
    if total > getattr(current_limits(), kind):
        raise limit_error(f"{source}: {key_path(where)}", count if kind == "points" else total, kind)
    return count


@dataclass(frozen=True)
class Instance:
    """One concrete instance: every number it needs is in ``data`` (JSON-compatible)."""

    problem: str
    name: str
    data: dict
    source: str


def read_toml(path: str | Path) -> dict:
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path}: is a directory; expected a TOML file")
    if not path.is_file():
        raise InputError(f"{path}: file not found")
    try:
        with path.open("rb") as fh:
            doc = tomllib.load(fh)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise InputError(f"{path}: not valid TOML ({str(err).splitlines()[0]})") from None
    except RecursionError:
        raise InputError(f"{path}: nested too deeply; expected at most {MAX_DEPTH} levels of arrays and tables") from None
    except OSError as err:
        raise InputError(f"{path}: cannot be read ({err.strerror})") from None
    where = _too_deep(doc)
    if where is not None:
        raise InputError(f"{path}: {key_path(where)}: nested too deeply; expected at most {MAX_DEPTH} levels of arrays and tables")
    return doc


def _too_deep(doc: Any) -> list | None:
    """Key path of a value nested deeper than MAX_DEPTH, else None (iterative: no recursion limit)."""
    stack = [(doc, [])]
    while stack:
        value, where = stack.pop()
        if len(where) > MAX_DEPTH:
            return where
        items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
        stack += [(item, where + [key]) for key, item in items]
    return None


def key_path(parts: Iterable[Any]) -> str:
    """``['instance', 2, 'objective']`` -> ``instance[2].objective``."""
    out = ""
    for part in parts:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def _describe(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def schema_error_line(path: Path | str, error: jsonschema.ValidationError) -> str:
    """Turn one jsonschema error into 'FILE: KEY: expected ..., got ...'."""
    where = list(error.absolute_path)
    kind, spec, value = error.validator, error.validator_value, error.instance
    if kind == "additionalProperties":
        allowed = sorted(error.schema.get("properties", {}))
        extra = sorted(set(value) - set(allowed))
        return (f"{path}: {key_path(where + [extra[0]])}: unknown key "
                f"(expected one of: {', '.join(allowed)})")
    if kind == "required":
        missing = [k for k in spec if k not in value]
        return f"{path}: {key_path(where + [missing[0]])}: required key is missing"
    if kind == "enum":
        options = ", ".join(repr(v) for v in spec)
        return f"{path}: {key_path(where)}: expected one of {options}, got {_describe(value)}"
    if kind == "type":
        return f"{path}: {key_path(where)}: expected {spec}, got {type(value).__name__} {_describe(value)}"
    if kind in ("minItems", "maxItems"):
        return f"{path}: {key_path(where)}: expected {spec} {'or more' if kind == 'minItems' else 'or fewer'} items, got {len(value)}"
    if kind in ("minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"):
        op = {"minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=", "exclusiveMaximum": "<"}[kind]
        return f"{path}: {key_path(where)}: expected a value {op} {spec}, got {_describe(value)}"
    if kind == "const":
        return f"{path}: {key_path(where)}: expected {spec!r}, got {_describe(value)}"
    return f"{path}: {key_path(where)}: {error.message}"


def first_non_finite(value: Any, where: list) -> list | None:
    """Key path of the first NaN or infinite number, or integer beyond 64 bits, in a
    nested document, else None."""
    if isinstance(value, float) and not math.isfinite(value):
        return where
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > MAX_INTEGER:
        return where
    if isinstance(value, dict):
        items = value.items()
    elif isinstance(value, list):
        items = enumerate(value)
    else:
        return None
    for key, item in items:
        found = first_non_finite(item, where + [key])
        if found is not None:
            return found
    return None


def _at(doc: Any, where: list) -> Any:
    for key in where:
        doc = doc[key]
    return doc


@functools.lru_cache(maxsize=1)
def _validator_class():
    """The schema validator (jsonschema is imported here: a worker never validates).
    TOML tells integers from floats: an "integer" is an int (jsonschema would also take 5.0 or 1e30)."""
    import jsonschema

    return jsonschema.validators.extend(
        jsonschema.Draft202012Validator,
        type_checker=jsonschema.Draft202012Validator.TYPE_CHECKER.redefine(
            "integer", lambda _checker, value: isinstance(value, int) and not isinstance(value, bool)))


def validate(doc: dict, schema: dict, path: Path | str) -> None:
    """Schema check plus the rule that every number is finite."""
    bad = first_non_finite(doc, [])
    if bad is not None:
        value = _at(doc, bad)
        if isinstance(value, float):
            raise InputError(f"{path}: {key_path(bad)}: expected a finite number, got nan or inf")
        raise InputError(f"{path}: {key_path(bad)}: expected an integer of at most 64 bits (TOML's range), got {_describe(value)}")
    import jsonschema

    validator = _validator_class()(schema)
    error = jsonschema.exceptions.best_match(validator.iter_errors(doc))
    if error is not None:
        raise InputError(schema_error_line(path, error))


def file_schema(problem: str, instance_properties: dict, **tables: dict) -> dict:
    """The schema of an instance file: ``problem``, ``description``, the problem's own
    top-level tables (required), ``[defaults]`` (any instance key but ``name``) and
    ``[[instance]]`` tables."""
    return {
        "type": "object",
        "additionalProperties": False,
        "required": ["problem", *tables, "instance"],
        "properties": {
            "problem": {"const": problem},
            "description": {"type": "string"},
            **tables,
            "defaults": {"type": "object", "additionalProperties": False,
                         "properties": {k: v for k, v in instance_properties.items() if k != "name"}},
            "instance": {"type": "array", "minItems": 1,
                         "items": {"type": "object", "additionalProperties": False, "required": ["name"],
                                   "properties": instance_properties}},
        },
    }


def merged_instances(doc: dict, source: str, required: Iterable[str]):
    """Per ``[[instance]]``: (key path, its own table, the table merged over ``[defaults]``),
    once every required key is present in one or the other."""
    defaults = doc.get("defaults", {})
    for index, raw in enumerate(doc["instance"]):
        where = ["instance", index]
        inst = {**defaults, **raw}
        for key in required:
            if key not in inst:
                raise InputError(f"{source}: {key_path(where + [key])}: required key is missing (not in the instance nor in [defaults])")
        yield where, raw, inst


def load_instance_file(path: str | Path) -> list[Instance]:
    """Read, validate and expand one instance file."""
    from ocsuite.problems import get_problem, problem_names

    path = Path(path)
    doc = read_toml(path)
    name = doc.get("problem")
    from ocsuite.problems import broken_problems

    if name not in problem_names() and isinstance(name, str) and name in broken_problems():
        raise InputError(f"{path}: problem: {name!r} is unavailable: {broken_problems()[name]}")
    if name not in problem_names():
        raise InputError(
            f"{path}: problem: expected one of {', '.join(map(repr, problem_names()))}, got {_describe(name)}"
        )
    problem = get_problem(name)
    validate(doc, problem.schema, path)
    token = _file_instances.set([0])
    try:
        instances = problem.expand(doc, source_name(path))
    finally:
        _file_instances.reset(token)
    if len(instances) > current_limits().instances:
        raise limit_error(f"{path}: instance", len(instances), "instances")
    duplicate = next((n for n, k in Counter(inst.name for inst in instances).items() if k > 1), None)
    if duplicate is not None:
        raise InputError(f"{path}: instance: name {duplicate!r} is used twice; expected unique names")
    return instances


def source_name(path: Path) -> str:
    """How rows and messages name an instance file: a bundled one as
    ``<paper package>/<file>`` (the same on every machine), any other as it was given."""
    resolved = Path(path).resolve()
    for name, bundled in bundled_files().items():
        if bundled.resolve() == resolved:
            return name
    return str(path)


def bundled_files() -> dict[str, Path]:
    """Every registered problem's bundled instance files, by their source name."""
    from ocsuite.problems import problems

    files = {}
    for problem in problems().values():
        for file in problem.instance_files:
            files[f"{problem.package_dir.name}/{file}"] = problem.package_dir / file
    return dict(sorted(files.items()))


def bundled_file(name: str) -> Path | None:
    """A bundled instance file by its source name (``cable_robot/stiffness_shaping.toml``)
    or its file name alone (``stiffness_shaping.toml``); None if there is none."""
    files = bundled_files()
    if name in files:
        return files[name]
    matches = [path for key, path in files.items() if key.split("/")[-1] == name]
    return matches[0] if len(matches) == 1 else None


def bundled_instance_files() -> list[Path]:
    return list(bundled_files().values())
