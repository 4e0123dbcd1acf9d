"""Property tests of bad input: instance and suite files generated from the schemas (and
the bundled files), then mutated (wrong types, huge and negative numbers, deep nesting,
odd Unicode, missing and extra keys). Every file either plans or is refused with one
``ocsuite: error:`` line and exit status 2, never a traceback, and nothing is written.

Most examples plan in-process with the functions ``ocsuite run`` calls; a few go through
the command line. The default limits keep every example small: a count past them is
refused before anything is allocated.
"""

from __future__ import annotations

import datetime
import json
import math
import resource
import warnings
from datetime import timedelta
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ocsuite.benchmarks.running.suite import SUITE_SCHEMA, Selection, plan_problem_files, plan_suite
from ocsuite.problems import get_problem, problem_names
from ocsuite.errors import InputError, one_line
from ocsuite.problems.instances import bundled_files, read_toml
from tests.conftest import run_cli

pytestmark = pytest.mark.slow  # subprocess runs of whole suites or many cases: the full tier only

def fuzz(examples: int) -> settings:
    """An explicit number of examples, each within 30 s (the limits make them far quicker)."""
    return settings(max_examples=examples, deadline=timedelta(seconds=30),
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


# -- TOML out ------------------------------------------------------------------------------------
def _string(text: str) -> str:
    # JSON's string escapes are TOML's; TOML also wants DEL escaped
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def _value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else repr(value)  # repr: inf, -inf, 1e+30 are TOML
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, (datetime.date, datetime.datetime)):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    return "{" + ", ".join(f"{_string(k)} = {_value(v)}" for k, v in value.items() if v is not None) + "}"  # TOML has no null


def to_toml(doc: dict) -> str:
    """Every table inline: any document the generators make is one line a key."""
    return "".join(f"{_string(k)} = {_value(v)}\n" for k, v in doc.items())


# -- documents from a schema -----------------------------------------------------------------------
def from_schema(schema: dict) -> st.SearchStrategy:
    """Documents valid for the subset of JSON Schema the problems use; small numbers and arrays."""
    if "const" in schema:
        return st.just(schema["const"])
    if "oneOf" in schema:
        return st.one_of(*(from_schema(option) for option in schema["oneOf"]))
    if "enum" in schema:
        return st.sampled_from(schema["enum"])
    kind = schema.get("type")
    if kind == "object":
        props = schema.get("properties", {})
        required = set(schema.get("required", []))
        return st.fixed_dictionaries({k: from_schema(props[k]) for k in props if k in required},
                                     optional={k: from_schema(v) for k, v in props.items() if k not in required})
    if kind == "array":
        items = schema.get("items", {"type": "number"})
        low = schema.get("minItems", 0)
        return st.lists(from_schema(items), min_size=low, max_size=schema.get("maxItems", low + 2))
    if kind in ("number", "integer"):
        low = schema.get("minimum", schema.get("exclusiveMinimum", -500))
        high = schema.get("maximum", schema.get("exclusiveMaximum", low + 500))
        if kind == "integer":
            return st.integers(int(low) + ("exclusiveMinimum" in schema), int(high) - ("exclusiveMaximum" in schema))
        return st.floats(low, high, exclude_min="exclusiveMinimum" in schema, exclude_max="exclusiveMaximum" in schema,
                         allow_nan=False)
    if kind == "string":
        return st.text(min_size=schema.get("minLength", 0), max_size=8)
    if kind == "boolean":
        return st.booleans()
    return st.none()


# -- mutations -----------------------------------------------------------------------------------------
ODD_TEXT = st.text(st.characters(exclude_categories=["Cs"]), min_size=1, max_size=6) | st.sampled_from(
    ["\u202e\u0301", "a\nb", "\u2028", "\x00", "<img src=x onerror=alert(1)>", "\U0001f600" * 3, "x" * 300])
HUGE = st.sampled_from([10**6, 10**9, 2**63 - 1, 2**63, 10**30, 99999999999999999999, 1e30, 1e308, -1, -10**9,
                        -1e30, 0, 0.5, 5.0, float("inf"), float("nan")])


def deep(depth: int):
    value: list = []
    for _ in range(depth):
        value = [value]
    return value


REPLACEMENTS = st.one_of(
    HUGE, ODD_TEXT, st.booleans(), st.builds(list), st.builds(dict), st.builds(lambda: {"x": 1}), st.builds(lambda: [1, "a"]),
    st.just(datetime.datetime(1979, 5, 27, 7, 32, tzinfo=datetime.timezone.utc)), st.just(datetime.date(2024, 2, 29)),
    st.sampled_from([33, 300]).map(deep),
)


def _paths(doc, where=()):
    yield where
    if len(where) > 8:  # not inside a deeply nested replacement
        return
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else ()
    for key, value in items:
        yield from _paths(value, (*where, key))


def _parent(doc, where):
    for key in where[:-1]:
        doc = doc[key]
    return doc


def mutate(data, doc: dict, times: int) -> dict:
    doc = json.loads(json.dumps(doc))  # a copy (the bases hold only JSON types)
    for _ in range(times):
        where = data.draw(st.sampled_from(list(_paths(doc))))
        target = _parent(doc, where) if where else None
        action = data.draw(st.sampled_from(["replace", "delete", "extra"]))
        if action == "extra":
            node = doc if not where else target[where[-1]]
            if isinstance(node, dict):
                node[data.draw(ODD_TEXT)] = data.draw(REPLACEMENTS)
            elif isinstance(node, list):
                node.append(data.draw(REPLACEMENTS))
        elif where and action == "delete":
            del target[where[-1]]
        elif where:
            target[where[-1]] = data.draw(REPLACEMENTS)
    return doc


# -- the bases ----------------------------------------------------------------------------------------
def _tiny(doc: dict) -> dict:
    """A bundled document cut to its first instances, so that each plans in milliseconds."""
    return {**doc, "instance": doc["instance"][:3]}


BASES = {name: _tiny(read_toml(path)) for name, path in bundled_files().items()}


def instance_documents() -> st.SearchStrategy:
    generated = st.sampled_from(problem_names()).flatmap(lambda name: from_schema(get_problem(name).schema))
    return st.sampled_from(sorted(BASES)).map(BASES.get) | generated


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("fuzz")
    for name, doc in BASES.items():  # valid instance files for the suites to name
        (folder / name.replace("/", "-")).write_text(to_toml(doc))
    return folder


def suite_documents() -> st.SearchStrategy:
    files = [name.replace("/", "-") for name in BASES] + ["stiffness_shaping.toml", "missing.toml"]
    entry = from_schema(SUITE_SCHEMA["properties"]["entry"]["items"]).flatmap(
        lambda e: st.sampled_from(files).map(lambda f: {**e, "problem_file": f}))
    return st.fixed_dictionaries({"name": st.text(min_size=1, max_size=5), "entry": st.lists(entry, min_size=1, max_size=2)},
                                 optional={"repeats": st.integers(1, 3), "seed": st.integers(0, 10**6), "history": st.booleans()})


# -- the property ---------------------------------------------------------------------------------------
def plans_or_refuses(plan, path: Path) -> str | None:
    """Plan in-process; None when it plans, else the one line the command line prints."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a warning would be a second line on stderr
        try:
            result = plan()
        except InputError as err:
            line = f"ocsuite: error: {one_line(str(err))}"
            assert line.isprintable() and str(err).strip(), line  # one line, no control characters
            named = (str(path.parent), *bundled_files())  # the file, or one it names
            assert str(err).startswith(named), line
            return line
    assert result.cases
    return None


@fuzz(600)
@given(data=st.data(), doc=instance_documents(), times=st.integers(0, 3))
def test_instance_files_plan_or_are_refused_in_one_line(folder, data, doc, times):
    path = folder / "instance.toml"
    path.write_text(to_toml(mutate(data, doc, times)))
    plans_or_refuses(lambda: plan_problem_files([str(path)], Selection(smoothers=["none"])), path)


@fuzz(300)
@given(data=st.data(), doc=suite_documents(), times=st.integers(0, 3))
def test_suite_files_plan_or_are_refused_in_one_line(folder, data, doc, times):
    path = folder / "suite.toml"
    path.write_text(to_toml(mutate(data, doc, times)))
    plans_or_refuses(lambda: plan_suite(str(path), Selection()), path)


def test_the_bundled_bases_plan(folder):
    for name in BASES:
        path = folder / name.replace("/", "-")
        assert plans_or_refuses(lambda: plan_problem_files([str(path)], Selection()), path) is None


@fuzz(6)
@given(data=st.data(), doc=instance_documents(), times=st.integers(1, 2))
def test_refused_files_through_the_command_line(folder, tmp_path_factory, data, doc, times):
    """The same through ``ocsuite run`` in a fresh interpreter: exit 2, one line, nothing written.
    An unknown top-level key is always added, so that no example runs solvers."""
    doc = mutate(data, doc, times)
    doc[data.draw(ODD_TEXT.filter(lambda key: key not in doc))] = 1
    path = folder / "cli.toml"
    path.write_text(to_toml(doc))
    out = tmp_path_factory.mktemp("out") / "run"
    proc = run_cli("run", "--problem-file", str(path), "--out", str(out), timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == "" and proc.stderr.startswith("ocsuite: error: ") and proc.stderr.endswith("\n"), proc.stderr
    assert proc.stderr[:-1].isprintable(), proc.stderr  # one line: no traceback, no control characters
    assert not out.exists()


def test_memory_stays_small():
    """Every example above planned within the limits: the process never grew past 3 GB."""
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss < 3 * 1024 * 1024  # KiB on Linux
