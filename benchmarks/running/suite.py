"""Suite files and the case matrix.

A suite (``benchmarks/<name>.toml``) lists entries; each entry names an instance file
and the backends, settings profiles and smoothers to pair with its instances. The
matrix is instance x formulation x backend x settings x smoother x repeat, keeping
only backends whose kinds accept the formulation and smoothers that accept the
problem's motion. Everything is checked before a case runs.
"""

from __future__ import annotations

import fnmatch
import hashlib
import json
import os
import zlib
from dataclasses import dataclass, field, replace
from pathlib import Path

from ocsuite import registry
from ocsuite.benchmarks.running.records import Case, Source
from ocsuite.problems import get_problem
from ocsuite.errors import InputError
from ocsuite.problems.instances import (Instance, bundled_file, bundled_files, current_limits, limit_error,
                                        load_instance_file, read_toml, validate)
from ocsuite.backend import SETTINGS

SUITE_DIR = Path(__file__).resolve().parent
DEFAULT_SUITE = "smoke"

_names = {"type": "array", "minItems": 1, "items": {"type": "string", "minLength": 1}}
SUITE_SCHEMA = {
    "type": "object",
    "additionalProperties": False,
    "required": ["name", "entry"],
    "properties": {
        "name": {"type": "string", "minLength": 1},
        "description": {"type": "string"},
        "repeats": {"type": "integer", "minimum": 1},
        "timeout_s": {"type": "number", "exclusiveMinimum": 0, "maximum": 86400},
        "seed": {"type": "integer", "minimum": 0},
        "history": {"type": "boolean"},
        "convergence": {"type": "boolean"},
        "entry": {"type": "array", "minItems": 1, "items": {
            "type": "object",
            "additionalProperties": False,
            "required": ["problem_file"],
            "properties": {
                "problem_file": {"type": "string", "minLength": 1},
                "instances": _names,
                "formulations": _names,
                "backends": _names,
                "settings": {"type": "array", "minItems": 1, "items": {"enum": list(SETTINGS)}},
                "smoothers": _names,
            },
        }},
    },
}


@dataclass
class Selection:
    """Command-line filters and overrides applied on top of a suite."""

    problems: list[str] = field(default_factory=list)
    instances: list[str] = field(default_factory=list)
    backends: list[str] = field(default_factory=list)
    settings: list[str] = field(default_factory=list)
    smoothers: list[str] = field(default_factory=list)
    repeats: int | None = None
    timeout_s: float | None = None

    def is_everything(self) -> bool:
        """No filter and no override: the suite as its file says."""
        return not (self.problems or self.instances or self.backends or self.settings or self.smoothers
                    or self.repeats or self.timeout_s)


def resolve_suite(name_or_path: str) -> Path:
    """A name without a path separator and without the ``.toml`` suffix is a bundled suite
    (whatever the current directory holds of that name); anything else is a path."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or "/" in name_or_path or os.sep in name_or_path:
        if path.is_dir():
            raise InputError(f"--suite: {path}: is a directory; expected a suite .toml file")
        if not path.is_file():
            raise InputError(f"{path}: suite file not found")
        return path
    bundled = SUITE_DIR / f"{name_or_path}.toml"
    if not bundled.is_file():
        known = ", ".join(sorted(p.stem for p in SUITE_DIR.glob("*.toml")))
        raise InputError(f"--suite: unknown suite {name_or_path!r} (expected one of: {known}, or a path to a .toml file "
                         "with a / or the .toml suffix)")
    return bundled


def resolve_problem_file(value: str, base: Path) -> Path:
    """Relative to the suite file, else a bundled instance file of a registered problem
    (by its file name, or ``<paper package>/<file>``)."""
    path = Path(value)
    if path.is_absolute() or (base / path).is_file():
        return path if path.is_absolute() else base / path
    return bundled_file(value) or base / path


def _check_names(where: str, names: list[str], known: list[str], what: str) -> None:
    for name in names:
        if name not in known:
            raise InputError(f"{where}: unknown {what} {name!r} (expected one of: {', '.join(known)})")


def check_selection(sel: Selection) -> None:
    from ocsuite.problems import problem_names

    for flag, names in (("--problem", sel.problems), ("--instance", sel.instances), ("--backend", sel.backends),
                        ("--settings", sel.settings), ("--smoother", sel.smoothers)):
        if names is not None and any(not n for n in names):
            raise InputError(f"{flag}: expected a non-empty name")

    _check_names("--backend", sel.backends, sorted(registry.backends()), "backend")
    _check_names("--smoother", sel.smoothers, sorted(registry.smoother_registry()), "smoother")
    _check_names("--settings", sel.settings, list(SETTINGS), "settings profile")
    _check_names("--problem", sel.problems, problem_names(), "problem")


def case_id(problem: str, instance: str, formulation: str, backend: str, settings: str,
            smoother: str, repeat: int) -> str:
    return f"{problem}|{instance}|{formulation}|{backend}|{settings}|{smoother}|{repeat}"


def formulation_version(inst: Instance, formulation: str) -> str:
    """A hash of what a case's formulation is made of: the problem, its
    ``formulation_version``, the formulation's name and the instance's data. Two runs
    whose rows share it solved the same problem; ``ocsuite compare`` keeps the others apart."""
    doc = {"problem": inst.problem, "version": get_problem(inst.problem).formulation_version,
           "formulation": formulation, "data": inst.data}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]


def _seed(base: int, cid: str) -> int:
    return (zlib.crc32(cid.encode()) ^ base) & 0x7FFFFFFF


def expand_entry(instances: list[Instance], entry: dict, sel: Selection,
                 suite: str, repeats: int, timeout_s: float, seed: int, where: str, planned: int = 0,
                 convergence: bool = False) -> list[Case]:
    """The cases of one entry; ``planned`` cases before it count towards the limit of cases
    per run; ``convergence``: the cases of the entry's first smoother (``none`` in the
    bundled suites) record their convergence histories."""
    all_backends = sorted(registry.backends())
    all_smoothers = sorted(registry.smoother_registry())
    backend_names = entry.get("backends", all_backends)
    smoother_names = entry.get("smoothers", all_smoothers)
    _check_names(f"{where}.backends", backend_names, all_backends, "backend")
    _check_names(f"{where}.smoothers", smoother_names, all_smoothers, "smoother")
    settings = entry.get("settings", sel.settings or ["default"])
    if sel.backends:
        backend_names = [b for b in backend_names if b in sel.backends]
    if sel.smoothers:
        smoother_names = [s for s in smoother_names if s in sel.smoothers]
    if sel.settings:
        settings = [s for s in settings if s in sel.settings]
    patterns = entry.get("instances", ["*"])
    if "formulations" in entry and instances:
        known_forms = {f for inst in instances for f in get_problem(inst.problem).formulations(inst)}
        for f in entry["formulations"]:
            if f not in known_forms:
                raise InputError(f"{where}.formulations: unknown formulation {f!r} (expected one of: {', '.join(sorted(known_forms))})")
    pairs: dict[tuple[str, str], tuple[list[str], list[str]]] = {}

    def matching(problem, formulation: str) -> tuple[list[str], list[str]]:
        """The entry's backends and smoothers that fit a formulation (the same for every instance)."""
        key = (problem.name, formulation)
        if key not in pairs:
            kinds = problem.formulation_kinds(formulation)
            pairs[key] = ([b for b in backend_names if kinds & set(registry.get_backend(b).kinds)],
                          [s for s in smoother_names if problem.motion_kind in registry.get_smoother(s).kinds])
        return pairs[key]

    cases = []
    for inst in instances:
        if sel.problems and inst.problem not in sel.problems:
            continue
        if not any(fnmatch.fnmatchcase(inst.name, p) for p in patterns):
            continue
        if sel.instances and not any(fnmatch.fnmatchcase(inst.name, p) for p in sel.instances):
            continue
        problem = get_problem(inst.problem)
        wanted = entry.get("formulations")
        for formulation in problem.formulations(inst):
            if wanted and formulation not in wanted:
                continue
            backends, smoothers = matching(problem, formulation)
            total = planned + len(cases) + len(backends) * len(settings) * len(smoothers) * repeats
            if total > current_limits().cases:
                raise limit_error(where, total, "cases", at_least=True)
            version = formulation_version(inst, formulation)
            # a solve is the same whatever smooths its answer: one history, on the first smoother's cases
            recorded = smoothers[0] if convergence and smoothers else None
            for backend in backends:
                for setting in settings:
                    for smoother in smoothers:
                        for repeat in range(repeats):
                            cid = case_id(inst.problem, inst.name, formulation, backend, setting, smoother, repeat)
                            cases.append(Case(
                                case_id=cid, suite=suite, problem=inst.problem, instance=inst.name,
                                source=inst.source, formulation=formulation, backend=backend,
                                settings=setting, smoother=smoother, repeat=repeat, seed=_seed(seed, cid),
                                timeout_s=timeout_s, formulation_version=version,
                                convergence=smoother == recorded))
    return cases


def shard_cases(cases: list[Case], k: int, n: int, costs: dict[str, float] | None = None) -> list[Case]:
    """The k-th of n slices of a case matrix, in plan order. A slice holds whole solver
    groups (a group is never split, so every slice builds and warms up the same solvers
    as the full run); groups go, largest expected cost first, to the slice with the least
    cost so far. A group's cost is its case count, or with ``costs`` (case id -> seconds,
    from a previous run) the sum of its cases' times, a case without one costing the
    median of the others."""
    groups: dict[tuple, list[Case]] = {}
    for case in cases:
        groups.setdefault(case.group, []).append(case)
    known = sorted(costs.values()) if costs else []
    fallback = known[len(known) // 2] if known else 1.0
    cost = {key: sum((costs or {}).get(c.case_id, fallback) if costs else 1.0 for c in members)
            for key, members in groups.items()}
    first = {key: index for index, key in enumerate(groups)}
    loads = [0.0] * n
    slice_of = {}
    for key in sorted(groups, key=lambda g: (-cost[g], first[g])):
        target = min(range(n), key=lambda i: (loads[i], i))
        slice_of[key] = target
        loads[target] += cost[key]
    return [c for c in cases if slice_of[c.group] == k - 1]


@dataclass
class Plan:
    suite: str
    cases: list[Case]
    files: list[Path]  # the suite file (if any) and the instance files
    sources: dict[str, Source] = field(default_factory=dict)  # instance files by source name
    history: bool = False  # a complete run appends its summary to the history table
    notes: list[str] = field(default_factory=list)  # what the run says first: how the selection was read

    def fingerprint(self) -> str:
        digest = hashlib.sha256()
        for path in self.files:
            digest.update(path.read_bytes())
        return digest.hexdigest()


def suite_problems(path: Path) -> set[str]:
    """The problems whose instance files the entries of a suite file name."""
    doc = read_toml(path)
    validate(doc, SUITE_SCHEMA, path)
    paths = {resolve_problem_file(entry["problem_file"], path.parent) for entry in doc["entry"]}
    return {read_toml(problem_path).get("problem") for problem_path in paths if problem_path.is_file()}


def suites_with(problem: str) -> list[str]:
    """The bundled suites with an entry of ``problem``."""
    return [path.stem for path in sorted(SUITE_DIR.glob("*.toml")) if problem in suite_problems(path)]


def plan_run(suite_ref: str | None, problem_files: list[str] | None, sel: Selection) -> Plan:
    """The plan of ``ocsuite run``: the instance files given, else the suite (default
    ``smoke``). A ``--problem`` that the default suite has no entry of runs its own bundled
    instance files, as ``--problem-file`` would (the plan's notes say so); one that an
    explicitly named suite lacks is refused, naming the bundled suites that have it."""
    if problem_files:
        return plan_problem_files(problem_files, sel)
    check_selection(sel)
    path = resolve_suite(suite_ref or DEFAULT_SUITE)
    in_suite = suite_problems(path) if sel.problems else set()
    missing = [p for p in dict.fromkeys(sel.problems) if p not in in_suite]
    if not missing:
        return plan_suite(suite_ref or DEFAULT_SUITE, sel)
    name = read_toml(path).get("name", path.stem)
    files, notes = [], []
    for problem in missing:
        own = get_problem(problem).instance_files
        suites = suites_with(problem)
        elsewhere = f"bundled suites with cases of it: {', '.join(suites)}" if suites else "no bundled suite has one"
        if suite_ref is not None:
            instead = (f"without --suite, ocsuite run --problem {problem} runs its bundled instance files"
                       if own else "give its instance files with --problem-file FILE")
            raise InputError(f"--problem: suite {name} has no case of problem {problem!r} ({elsewhere}; {instead})")
        if not own:
            raise InputError(f"--problem: problem {problem!r} is in no case of suite {name} and has no bundled instance "
                             f"files ({elsewhere}); give its instance files with --problem-file FILE")
        files += [str(get_problem(problem).package_dir / file) for file in own]
        notes.append(f"problem {problem} is in no case of suite {name}: running its bundled instance files {', '.join(own)}"
                     + (f" ({elsewhere})" if suites else ""))
    rest = [p for p in sel.problems if p not in missing]
    planned = _suite_plan(path, replace(sel, problems=rest)) if rest else None
    extra = _files_plan(files, replace(sel, problems=missing), planned=len(planned.cases) if planned else 0)
    plan = extra if planned is None else Plan(planned.suite, _unique(planned.cases + extra.cases), planned.files + extra.files,
                                              {**planned.sources, **extra.sources})
    _require_cases(plan.cases, path)
    plan.notes = notes
    return plan


def plan_suite(suite_ref: str, sel: Selection) -> Plan:
    check_selection(sel)
    path = resolve_suite(suite_ref)
    plan = _suite_plan(path, sel)
    _require_cases(plan.cases, path)
    return plan


def _suite_plan(path: Path, sel: Selection) -> Plan:
    doc = read_toml(path)
    validate(doc, SUITE_SCHEMA, path)
    repeats = sel.repeats or doc.get("repeats", 1)
    timeout_s = sel.timeout_s or doc.get("timeout_s", 60.0)
    files = [path]
    sources: dict[str, Source] = {}
    cases: list[Case] = []
    for index, entry in enumerate(doc["entry"]):
        where = f"{path}: entry[{index}]"
        problem_path = resolve_problem_file(entry["problem_file"], path.parent)
        if not problem_path.is_file():
            raise InputError(f"{where}.problem_file: file not found: {entry['problem_file']}")
        files.append(problem_path)
        if sel.problems and read_toml(problem_path).get("problem") not in sel.problems:
            continue  # a file of another problem: not validated nor expanded
        instances = load_instance_file(problem_path)
        if instances:
            name = instances[0].source
            sources[name] = Source.of(name, problem_path, bundled=name in bundled_files())
        cases += expand_entry(instances, entry, sel, doc["name"], repeats, timeout_s, doc.get("seed", 0), where,
                              planned=len(cases), convergence=doc.get("convergence", False))
    cases = _unique(cases)
    used = {c.source for c in cases}
    return Plan(doc["name"], cases, files, {k: v for k, v in sources.items() if k in used},
                history=doc.get("history", False) and sel.is_everything())


def resolve_instance_file(value: str) -> Path:
    """A ``--problem-file``: a path, else a bundled instance file of a registered problem
    named as a suite entry names one (``<paper package>/<file>``, or the file name alone
    where one package has it)."""
    path = Path(value)
    if path.exists():
        return path
    found = bundled_file(value)
    if found is not None:
        return found
    same_name = [name for name in bundled_files() if name.split("/")[-1] == value]
    if same_name:
        raise InputError(f"--problem-file: {value}: no such file, and {len(same_name)} bundled instance files have that "
                         f"name ({', '.join(same_name)}); expected one of those names")
    raise InputError(f"{value}: file not found (nor a bundled instance file: ocsuite list names them)")


def plan_problem_files(paths: list[str], sel: Selection) -> Plan:
    """Every instance of the instance files given (paths or bundled names), with all compatible backends."""
    check_selection(sel)
    plan = _files_plan(paths, sel)
    _require_cases(plan.cases, plan.files[0] if plan.files else Path("."))
    return plan


def _files_plan(paths: list[str], sel: Selection, planned: int = 0) -> Plan:
    cases: list[Case] = []
    files = []
    sources: dict[str, Source] = {}
    for value in paths:
        path = resolve_instance_file(value)
        instances = load_instance_file(path)
        files.append(path)
        if instances:
            name = instances[0].source
            sources[name] = Source.of(name, path, bundled=name in bundled_files())
        cases += expand_entry(instances, {}, sel, "problem-file", sel.repeats or 1,
                              sel.timeout_s or 60.0, 0, str(path), planned=planned + len(cases))
    cases = _unique(cases)
    used = {c.source for c in cases}
    return Plan("problem-file", cases, files, {k: v for k, v in sources.items() if k in used})


def _unique(cases: list[Case]) -> list[Case]:
    """Drop a case listed twice by the same file; refuse two files with one instance name."""
    seen: dict[str, str] = {}
    out = []
    for case in cases:
        if case.case_id in seen:
            if seen[case.case_id] != case.source:
                raise InputError(f"{case.source}: instance {case.instance!r} is also in {seen[case.case_id]}; "
                                 "expected instance names unique across the files of a run")
            continue
        seen[case.case_id] = case.source
        out.append(case)
    return out


def _require_cases(cases: list[Case], where: Path) -> None:
    if not cases:
        raise InputError(f"{where}: the selection matches no case (check --problem, --instance, --backend, --settings, --smoother)")
