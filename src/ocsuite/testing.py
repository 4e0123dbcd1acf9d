"""A conformance kit for the authors of problems and backends, in the manner of
scikit-learn's ``check_estimator``: call it from your own tests.

::

    from ocsuite.testing import check_backend, check_problem
    from my_package.problem import PROBLEM
    from my_package.backend import BACKENDS

    def test_the_problem_keeps_the_interface():
        check_problem(PROBLEM)

    def test_the_backend_keeps_the_interface():
        check_backend(BACKENDS[0], problem=PROBLEM)

:func:`check_problem` exercises a :class:`~ocsuite.problems.base.Problem` on its bundled
instance files (``package_dir / instance_files``), as the harness would:

1. the members: the class attributes (:func:`~ocsuite.problems.base.check_problem_members`)
   and, for a class, every abstract method implemented;
2. each instance file validates against ``schema`` and ``expand`` gives uniquely named
   instances of the problem, each with its ``tolerances_key`` table (unless that is None);
3. for the first ``per_file`` instances of each file and the smoke instance
   (``smoke_instance``, else the first): ``formulations``, ``formulation_kinds`` (some of
   :data:`~ocsuite.formulation.FORMULATION_KINDS`), ``formulation_key``,
   ``objective_sense`` (``"min"`` or ``"max"``), ``build`` (a formulation of a declared kind
   that passes :func:`~ocsuite.formulation.check_formulation`) and ``data``;
4. on the smoke instance, per formulation: a known answer (the caller's, or the solve of
   the first installed registered backend of a matching kind) is verified; that answer
   shifted, and scaled, is not; building, making the data and verifying twice give equal
   results; and what crosses the worker's process boundary survives a pickle round trip
   (the instance, the data (of a sequence, whose steps the worker makes itself: its first
   step's), the :class:`~ocsuite.formulation.Verification` and the
   :class:`~ocsuite.backend.SolveResult`).

:func:`check_backend` checks a :class:`~ocsuite.backend.Backend`'s members and settings
profiles, and that it builds and solves a problem's smoke formulation of a matching kind
into a :class:`~ocsuite.backend.SolveResult` with a known status.

A failure raises :class:`ConformanceError`, an ``AssertionError`` (so a test framework
reports a failed assertion), whose one line names the problem or backend, the member and
what was expected: ``problem my_problem: build('a', 'f'): formulation kind: built a 'qp'
formulation, but the problem declares ['nlp']``.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import pickle
from pathlib import Path
from typing import Any, Iterable, Mapping, NoReturn

import numpy as np

from ocsuite import registry
from ocsuite.backend import SETTINGS, STATUSES, SUCCESS_STATUSES, Backend, Profile, SolveResult, check_backend_members
from ocsuite.errors import InputError
from ocsuite.formulation import (NLP, FORMULATION_KINDS, FormulationError, NLPSequence, SequenceData, Verification,
                                 check_formulation)
from ocsuite.problems import problems as registered_problems
from ocsuite.problems.base import Problem, check_problem_members
from ocsuite.problems.instances import Instance, load_instance_file, read_toml, source_name, validate

__all__ = ["ConformanceError", "check_backend", "check_problem", "smoke_instance"]

SENSES = ("min", "max")
#: the settings profile the known answer is solved and judged at
KNOWN_ANSWER_SETTINGS = "default"


class ConformanceError(AssertionError):
    """A problem or backend breaks the interface; ``str(err)`` is one line naming the
    problem or backend, the member and what was expected."""


def _fail(subject: str, member: str, expected: str) -> NoReturn:
    raise ConformanceError(f"{subject}: {member}: {expected}")


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


# -- the problem's members ----------------------------------------------------------------------

def _label(problem: Any) -> str:
    name = getattr(problem, "name", None)
    if isinstance(name, str) and name:
        return f"problem {name}"
    return f"problem {problem.__name__ if isinstance(problem, type) else type(problem).__name__}"


def problem_object(problem: Problem | type[Problem]) -> Problem:
    """The problem to check: ``problem`` itself, or an object of the class ``problem``,
    once every member is there."""
    subject = _label(problem)
    if isinstance(problem, type):
        if not issubclass(problem, Problem):
            _fail(subject, "class", f"expected a subclass of ocsuite.problems.base.Problem, got {problem.__name__}")
        missing = sorted(getattr(problem, "__abstractmethods__", ()))
        if missing:
            _fail(subject, f"member {missing[0]}", f"expected an implementation of the abstract method Problem.{missing[0]} "
                                                   f"(missing: {', '.join(missing)}; the class cannot be instantiated)")
        try:
            problem = problem()
        except Exception as err:
            _fail(subject, "class", f"expected a constructor without arguments, got {type(err).__name__}: {err}")
    if not isinstance(problem, Problem):
        _fail(subject, "object", f"expected an ocsuite.problems.base.Problem object, got {type(problem).__name__}")
    missing = check_problem_members(problem)
    if missing:
        member, _, expected = missing[0].partition(": ")
        _fail(subject, member, expected)
    return problem


# -- instance files -------------------------------------------------------------------------------

def _instance_file(problem: Problem, path: Path) -> list[Instance]:
    """The instances of one bundled file: through the harness's loader when the problem is
    the registered one, else the loader's steps with this problem (not yet installed)."""
    if registered_problems().get(problem.name) is problem:
        return load_instance_file(path)
    doc = read_toml(path)
    if doc.get("problem") != problem.name:
        raise InputError(f"{path}: problem: expected {problem.name!r}, got {_short(doc.get('problem'))}")
    validate(doc, problem.schema, path)
    return problem.expand(doc, source_name(path))


def _check_instances(problem: Problem, file: str, instances: Any) -> list[Instance]:
    subject = f"{_label(problem)}: instance file {file}"
    if not isinstance(instances, list) or not instances:
        _fail(subject, "expand", f"expected a non-empty list of Instance objects, got {_short(instances)}")
    names = set()
    for instance in instances:
        if not isinstance(instance, Instance):
            _fail(subject, "expand", f"expected Instance objects, got {type(instance).__name__}")
        if instance.problem != problem.name:
            _fail(subject, "expand", f"instance {instance.name!r}: expected problem {problem.name!r}, got {instance.problem!r}")
        if not isinstance(instance.name, str) or not instance.name:
            _fail(subject, "expand", f"expected non-empty instance names, got {_short(instance.name)}")
        if instance.name in names:
            _fail(subject, "expand", f"instance name {instance.name!r} is used twice; expected unique names")
        names.add(instance.name)
        key = problem.tolerances_key
        if key is not None and not isinstance(instance.data.get(key), dict):
            _fail(subject, "tolerances_key", f"instance {instance.name!r}: expected a {key!r} table of verification "
                                             "tolerances in its data (or tolerances_key = None)")
    return instances


def bundled_instances(problem: Problem) -> dict[str, list[Instance]]:
    """Every bundled instance file's instances, by file name, each file validated against
    the problem's schema and expanded."""
    subject = _label(problem)
    if not problem.instance_files:
        _fail(subject, "instance_files", "expected at least one bundled instance file (paths relative to package_dir)")
    out = {}
    for file in problem.instance_files:
        path = problem.package_dir / file
        if not path.is_file():
            _fail(subject, "instance_files", f"expected {file} in package_dir ({problem.package_dir}), found no such file")
        try:
            instances = _instance_file(problem, path)
        except InputError as err:
            _fail(subject, f"instance file {file}", f"expected it to validate against schema and expand: {err}")
        out[file] = _check_instances(problem, file, instances)
    return out


def smoke_instance(problem: Problem, instances: Iterable[Instance] | None = None) -> Instance:
    """The instance a quick check solves: ``problem.smoke_instance`` (else the first one)
    among ``instances`` (default: the bundled files')."""
    pool = list(instances) if instances is not None else [i for found in bundled_instances(problem).values() for i in found]
    wanted = problem.smoke_instance
    chosen = next((i for i in pool if i.name == wanted), None) if wanted else pool[0] if pool else None
    if chosen is None:
        _fail(_label(problem), "smoke_instance", f"expected the name of an instance, got {wanted!r}, which no instance has")
    return chosen


def _selection(problem: Problem, found: dict[str, list[Instance]], instances: Iterable[Instance | str] | None,
               per_file: int) -> list[Instance]:
    """The instances to build: the caller's (objects, or names among the bundled ones),
    else the first ``per_file`` of each file and the smoke instance."""
    by_name = {i.name: i for group in found.values() for i in group}
    if instances is None:
        chosen = [i for group in found.values() for i in group[:per_file]]
        smoke = smoke_instance(problem, by_name.values())
        return chosen if smoke in chosen else [*chosen, smoke]
    chosen = []
    for item in instances:
        if isinstance(item, str) and item not in by_name:
            _fail(_label(problem), "instances", f"expected names of bundled instances, got {item!r}")
        chosen.append(by_name[item] if isinstance(item, str) else item)
    if not chosen:
        _fail(_label(problem), "instances", "expected at least one instance to check")
    return chosen


# -- formulations ---------------------------------------------------------------------------------

def _check_declarations(problem: Problem, instance: Instance) -> list[str]:
    subject = _label(problem)
    formulations = problem.formulations(instance)
    if not isinstance(formulations, (tuple, list)) or not formulations or not all(isinstance(f, str) and f for f in formulations):
        _fail(subject, f"formulations({instance.name!r})", f"expected a non-empty sequence of names, got {_short(formulations)}")
    for formulation in formulations:
        kinds = problem.formulation_kinds(formulation)
        if not isinstance(kinds, frozenset) or not kinds or not kinds <= FORMULATION_KINDS:
            _fail(subject, f"formulation_kinds({formulation!r})",
                  f"expected a non-empty frozenset of {', '.join(sorted(FORMULATION_KINDS))}, got {_short(kinds)}")
        key = problem.formulation_key(instance, formulation)
        if not isinstance(key, str) or not key:
            _fail(subject, f"formulation_key({instance.name!r}, {formulation!r})", f"expected a non-empty string, got {_short(key)}")
    sense = problem.objective_sense(instance)
    if sense not in SENSES:
        _fail(subject, f"objective_sense({instance.name!r})", f"expected 'min' or 'max', got {_short(sense)}")
    return list(formulations)


def _built(problem: Problem, instance: Instance, formulation: str) -> Any:
    built = problem.build(instance, formulation)
    try:
        check_formulation(built, problem.formulation_kinds(formulation))
    except FormulationError as err:
        _fail(_label(problem), f"build({instance.name!r}, {formulation!r})", str(err))
    return built


def _check_buildable(problem: Problem, instance: Instance) -> None:
    for formulation in _check_declarations(problem, instance):
        _built(problem, instance, formulation)
        problem.data(instance, formulation)


# -- equality across pickling and repetition -------------------------------------------------------

def same(a: Any, b: Any) -> bool:
    """Equal values, arrays element by element (NaN equal to NaN), dataclasses and objects
    field by field."""
    if type(a) is not type(b):
        return False
    if isinstance(a, np.ndarray):
        if a.shape != b.shape or a.dtype != b.dtype:
            return False
        return bool(np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"))
    if dataclasses.is_dataclass(a):
        return all(same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if type(a).__eq__ is object.__eq__ and hasattr(a, "__dict__"):
        return same(vars(a), vars(b))
    return bool(a == b)


def _check_pickles(subject: str, what: str, value: Any) -> None:
    try:
        copy = pickle.loads(pickle.dumps(value))
    except Exception as err:
        _fail(subject, what, f"expected it to survive a pickle round trip (the worker runs in another process), "
                             f"got {type(err).__name__}: {err}")
    if not same(value, copy):
        _fail(subject, what, "expected a pickle round trip to give an equal value (the worker runs in another process)")


def _picklable_data(data: Any) -> Any:
    """What of a formulation's data is compared across pickling: a sequence's steps are
    made inside the worker (its step function may be a closure), the first step's data is."""
    return data.step(0, []) if isinstance(data, SequenceData) else data


def _evaluation(formulation: Any) -> Any:
    """A built formulation as numbers: its fields, with an NLP's f and g evaluated at one
    fixed point, so two builds can be compared."""
    if isinstance(formulation, NLPSequence):
        return _evaluation(formulation.nlp)
    if isinstance(formulation, NLP):
        import casadi

        point = np.clip(np.random.default_rng(0).uniform(-1.0, 1.0, formulation.x.numel()), formulation.lbx, formulation.ubx)
        values = casadi.Function("f_g", [formulation.x, formulation.p], [formulation.f, formulation.g])(point, np.zeros(formulation.p.numel()))
        return (formulation.key, formulation.kind, np.asarray(formulation.lbx, float), np.asarray(formulation.ubx, float),
                np.asarray(formulation.lbg, float), np.asarray(formulation.ubg, float), *(np.asarray(v, float) for v in values))
    return formulation


# -- verification -------------------------------------------------------------------------------

def _matching_backend(problem: Problem, formulation: str) -> Backend | None:
    kinds = problem.formulation_kinds(formulation)
    return next((b for b in registry.backends().values() if set(b.kinds) & kinds and b.available()), None)


def _scaled_tolerances(problem: Problem, instance: Instance, scale: float) -> Instance:
    """The instance with its tolerances table scaled as the harness does for a settings profile."""
    key = problem.tolerances_key
    if key is None or scale == 1.0:
        return instance
    table = {k: v * scale if isinstance(v, (int, float)) and not isinstance(v, bool) else v for k, v in instance.data[key].items()}
    return Instance(instance.problem, instance.name, {**instance.data, key: table}, instance.source)


def _solve(subject: str, backend: Backend, formulation: Any, data: Any, settings: str) -> SolveResult:
    solver = backend.build(formulation, settings)
    if not callable(getattr(solver, "solve", None)):
        _fail(subject, "build", f"expected a solver with solve(data), got {type(solver).__name__}")
    result = solver.solve(data)
    _check_result(subject, result)
    return result


def _check_result(subject: str, result: Any) -> None:
    if not isinstance(result, SolveResult):
        _fail(subject, "solve", f"expected an ocsuite.backend.SolveResult, got {type(result).__name__}")
    if result.status not in STATUSES:
        _fail(subject, "solve", f"status {result.status!r} is not one of {', '.join(STATUSES)}")
    if not isinstance(result.backend_status, str) or not isinstance(result.message, str):
        _fail(subject, "solve", "expected backend_status and message to be strings")
    if result.x is not None and not isinstance(result.x, np.ndarray):
        _fail(subject, "solve", f"expected x to be a numpy array or None, got {type(result.x).__name__}")
    if result.iterations is not None and not isinstance(result.iterations, numbers.Integral):
        _fail(subject, "solve", f"expected iterations to be an int or None, got {_short(result.iterations)}")


def _check_verification(subject: str, check: Any) -> None:
    if not isinstance(check, Verification):
        _fail(subject, "verify", f"expected an ocsuite.formulation.Verification, got {type(check).__name__}")
    if not isinstance(check.verified, (bool, np.bool_)):
        _fail(subject, "verify", f"expected verified to be a bool, got {_short(check.verified)}")
    for field in ("objective", "primal_residual"):
        value = getattr(check, field)
        if value is not None and not isinstance(value, numbers.Real):
            _fail(subject, "verify", f"expected {field} to be a number or None, got {_short(value)}")
    if not isinstance(check.metrics, dict) or not isinstance(check.artifacts, dict):
        _fail(subject, "verify", "expected metrics and artifacts to be dicts")


def _known_answer(problem: Problem, instance: Instance, formulation: str, answers: Mapping[str, Any],
                  backend: Backend | None) -> tuple[Any, float, SolveResult | None]:
    """(answer, tolerance scale it is judged at, the solve that gave it or None)."""
    if formulation in answers:
        return np.asarray(answers[formulation], dtype=float), 1.0, None
    subject = f"{_label(problem)}: verify({instance.name!r}, {formulation!r})"
    kinds = problem.formulation_kinds(formulation)
    if backend is None or not set(backend.kinds) & kinds:
        backend = _matching_backend(problem, formulation)
    if backend is None:
        _fail(subject, "known answer", f"expected an installed registered backend of kinds {sorted(kinds)} to solve it, "
                                       "found none (pass answers={formulation: x} or backend=)")
    result = _solve(f"backend {backend.name}", backend, _built(problem, instance, formulation),
                    problem.data(instance, formulation), KNOWN_ANSWER_SETTINGS)
    if result.status not in SUCCESS_STATUSES or result.x is None:
        _fail(subject, "known answer", f"expected backend {backend.name} to solve it, got status {result.status!r} "
                                       f"({result.message or result.backend_status}); pass answers={{formulation: x}}")
    return result.x, backend.tolerance_scale(KNOWN_ANSWER_SETTINGS), result


def wrong_answers(x: np.ndarray) -> dict[str, np.ndarray]:
    """Answers that are not the answer ``x``: every entry shifted by more than the largest
    entry's size, and the answer scaled by 3 and shifted."""
    x = np.asarray(x, dtype=float)
    shift = 1.0 + float(np.max(np.abs(x))) if x.size else 1.0
    return {"shifted": x + shift, "scaled": 3.0 * x + shift}


def _check_verify(problem: Problem, instance: Instance, formulation: str, answers: Mapping[str, Any],
                  backend: Backend | None) -> None:
    subject = f"{_label(problem)}: verify({instance.name!r}, {formulation!r})"
    x, scale, result = _known_answer(problem, instance, formulation, answers, backend)
    instance_judged = _scaled_tolerances(problem, instance, scale)
    check = problem.verify(instance_judged, formulation, x, problem.data(instance, formulation))
    _check_verification(subject, check)
    source = "the given answer" if result is None else "the known answer"
    if not check.verified:
        _fail(subject, source, f"expected verified=True, got False (objective {check.objective!r}, "
                               f"primal residual {check.primal_residual!r})")
    for how, wrong in wrong_answers(x).items():
        refused = problem.verify(instance_judged, formulation, wrong, problem.data(instance, formulation))
        _check_verification(subject, refused)
        if refused.verified:
            _fail(subject, f"a wrong answer ({source} {how})", "expected verified=False, got True")
    again = problem.verify(instance_judged, formulation, x, problem.data(instance, formulation))
    for field in ("verified", "objective", "primal_residual"):
        if not same(getattr(check, field), getattr(again, field)):
            _fail(subject, "determinism", f"expected equal {field} when verifying twice, got "
                                          f"{getattr(check, field)!r} and {getattr(again, field)!r}")
    _check_pickles(subject, "Verification", check)
    if result is not None:
        _check_pickles(subject, "SolveResult", result)


def _check_deterministic(problem: Problem, instance: Instance, formulation: str) -> None:
    subject = _label(problem)
    if not same(_evaluation(_built(problem, instance, formulation)), _evaluation(_built(problem, instance, formulation))):
        _fail(subject, f"build({instance.name!r}, {formulation!r})", "expected two builds to give equal formulations")
    data = problem.data(instance, formulation)
    if not same(_picklable_data(data), _picklable_data(problem.data(instance, formulation))):
        _fail(subject, f"data({instance.name!r}, {formulation!r})", "expected two calls to give equal data")
    _check_pickles(subject, f"data({instance.name!r}, {formulation!r})", _picklable_data(data))


def check_problem(problem: Problem | type[Problem], *, instances: Iterable[Instance | str] | None = None,
                  answers: Mapping[str, Any] | None = None, backend: Backend | None = None, per_file: int = 2) -> None:
    """Check that ``problem`` (an object, or its class) keeps the Problem interface on its
    bundled instance files; raise :class:`ConformanceError` naming the first broken member.

    ``instances`` (objects, or names of bundled instances) replaces the instances that are
    built (default: the first ``per_file`` of each file and the smoke instance); the
    first of them, or the smoke instance among them, is solved and verified. ``answers``
    maps a formulation of that instance to a known answer; a formulation without one is
    solved by ``backend`` where its kinds match, else by the first installed registered
    backend of a matching kind, at the ``default`` settings profile."""
    problem = problem_object(problem)
    found = bundled_instances(problem)
    chosen = _selection(problem, found, instances, per_file)
    for instance in chosen:
        _check_buildable(problem, instance)
    smoke = smoke_instance(problem, chosen) if problem.smoke_instance in {i.name for i in chosen} else chosen[0]
    _check_pickles(_label(problem), f"instance {smoke.name!r}", smoke)
    for formulation in problem.formulations(smoke):
        _check_deterministic(problem, smoke, formulation)
        _check_verify(problem, smoke, formulation, answers or {}, backend)


# -- backends -------------------------------------------------------------------------------------

def _check_profiles(subject: str, backend: Backend) -> None:
    if not isinstance(backend.profiles, dict):
        _fail(subject, "profiles", f"expected a dict of settings profile -> Profile, got {_short(backend.profiles)}")
    for settings in SETTINGS:
        profile = backend.profiles.get(settings)
        if profile is not None and not isinstance(profile, Profile):
            _fail(subject, f"profiles[{settings!r}]", f"expected an ocsuite.backend.Profile, got {type(profile).__name__}")
        if profile is not None and not isinstance(profile.options.get(backend.options_key), dict):
            _fail(subject, f"profiles[{settings!r}]", f"expected the options of options_key {backend.options_key!r} (a dict)")
        options = backend.options(settings)
        if not isinstance(options, dict):
            _fail(subject, f"options({settings!r})", f"expected a dict, got {_short(options)}")
        scale = backend.tolerance_scale(settings)
        if not isinstance(scale, numbers.Real) or not scale > 0 or not math.isfinite(scale):
            _fail(subject, f"tolerance_scale({settings!r})", f"expected a positive number, got {_short(scale)}")


def _problem_for(subject: str, backend: Backend, problem: Problem | None) -> tuple[Problem, Instance, str]:
    """A problem, its smoke instance and the first of its formulations of a kind the backend accepts."""
    candidates = [problem] if problem is not None else list(registered_problems().values())
    for candidate in candidates:
        try:
            instance = smoke_instance(candidate)
        except ConformanceError:
            if problem is not None:
                raise
            continue  # another registered problem's fault, not the backend's
        formulation = next((f for f in candidate.formulations(instance) if candidate.formulation_kinds(f) & set(backend.kinds)), None)
        if formulation is not None:
            return candidate, instance, formulation
    where = f"problem {problem.name}'s smoke instance" if problem is not None else "any registered problem's smoke instance"
    _fail(subject, "kinds", f"expected a formulation of kinds {sorted(backend.kinds)} in {where}, found none (pass problem=)")


def check_backend(backend: Backend, problem: Problem | type[Problem] | None = None) -> None:
    """Check that ``backend`` keeps the Backend interface: its members, its settings
    profiles (options and tolerance scale for each of :data:`~ocsuite.backend.SETTINGS`),
    and that it builds and solves the smoke formulation of ``problem`` (default: the first
    registered problem with a formulation of a matching kind) into a
    :class:`~ocsuite.backend.SolveResult` whose status is one of
    :data:`~ocsuite.backend.STATUSES`. Raise :class:`ConformanceError` naming the first
    broken member."""
    name = getattr(backend, "name", None)
    subject = f"backend {name if isinstance(name, str) and name else type(backend).__name__}"
    if not isinstance(backend, Backend):
        _fail(subject, "object", f"expected an ocsuite.backend.Backend object, got {type(backend).__name__}")
    missing = check_backend_members(backend)
    if missing:
        member, _, expected = missing[0].partition(": ")
        _fail(subject, member, expected)
    _check_profiles(subject, backend)
    if not backend.available():
        _fail(subject, "available", f"expected it to be installed here ({backend.install_hint() or 'no install hint'})")
    chosen, instance, formulation = _problem_for(subject, backend, None if problem is None else problem_object(problem))
    result = _solve(subject, backend, _built(chosen, instance, formulation), chosen.data(instance, formulation), KNOWN_ANSWER_SETTINGS)
    _check_pickles(subject, "SolveResult", result)
