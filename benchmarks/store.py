"""The result store: one directory per run.

``cases.json`` holds the planned matrix: the instance files it reads (name, path and
SHA-256) and the cases, each referring to its instance by file and name. ``rows.jsonl``
gets one line per finished case, flushed as soon as the case ends, so
a run killed at any moment keeps every finished case: it is the record, appended to
and never rewritten while the run goes (a row costs the same at the end of a long run
as at its start). ``results.parquet`` and ``results.csv`` are written from it once,
atomically, when the run ends, is interrupted or a resumed run ends; a run killed
outright has none until ``--resume`` finishes it, and the readers (report, compare,
merge) read ``rows.jsonl``. ``cases.json`` holds the planned matrix so that
``--resume`` runs exactly the missing cases, and ``run.json`` the environment. One
process at a time writes a run directory (:mod:`benchmarks.lock`). ``--resume`` moves
every line of ``rows.jsonl`` that is not a row of a planned case (a line cut off by a
kill, a second row of one case) to ``rows.quarantine.jsonl`` and keeps every other row.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ocsuite.benchmarks.lock import check_free, hold, release
from ocsuite.benchmarks.records import CORE_COLUMNS, EXTRA_COLUMNS, NUMBER_COLUMNS, SCHEMA_VERSION, Case, Row, Source
from ocsuite.problems import get_problem, problem_names
from ocsuite.problems.errors import InputError
from ocsuite.problems.instances import Instance, bundled_files, load_instance_file
from ocsuite.solvers.base import STATUSES

if TYPE_CHECKING:
    import pandas as pd

# the fields of a row that must agree with its case
IDENTITY = ("problem", "instance", "formulation", "backend", "settings", "smoother", "repeat")


def _json_default(value):
    if hasattr(value, "item"):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _clean(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else value
    return value


def write_json_atomic(path: Path, doc) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(doc, indent=2, sort_keys=True, default=_json_default) + "\n")
    os.replace(tmp, path)


def rows_to_frame(rows: list[dict]) -> pd.DataFrame:
    """The results table: core columns, extras, other columns, then sorted metrics; each
    problem's ``derive`` hook adds the columns that compare rows with each other."""
    import pandas as pd  # here, not at import: a run starts its workers without it

    frame = pd.DataFrame(rows)
    for col in ("verified", "success"):
        if col in frame:
            frame[col] = frame[col].fillna(False).astype(bool)
    for col in NUMBER_COLUMNS:
        if col in frame:
            frame[col] = pd.to_numeric(frame[col])
    for problem in sorted(frame["problem"].dropna().unique()) if "problem" in frame else []:
        if problem in problem_names():
            frame = get_problem(problem).derive(frame)
    metrics = sorted(c for c in frame.columns if c.startswith("metric_"))
    others = sorted(c for c in frame.columns if c not in CORE_COLUMNS + EXTRA_COLUMNS and c not in metrics)
    columns = [c for c in CORE_COLUMNS + EXTRA_COLUMNS if c in frame.columns] + others + metrics
    return frame.reindex(columns=columns)


class Instances:
    """The instances of a run's cases, read from the instance files the run planned (a
    bundled file from the installed paper package, whatever machine planned the run; any
    other from the path it was read from). A file whose contents changed since is refused:
    its cases would not be the ones planned."""

    def __init__(self, sources: dict[str, Source]):
        self._by_key: dict[tuple[str, str], Instance] = {}
        for name, source in sources.items():
            path = bundled_files().get(name) if not source.path else Path(source.path)
            if path is None or not path.is_file():
                raise InputError(f"{source.path or name}: instance file of this run not found (planned as {name})")
            if Source.of(name, path).sha256 != source.sha256:
                raise InputError(f"{path}: the instance file changed since the run was planned "
                                 "(its SHA-256 differs); expected the file the run was planned from")
            for instance in load_instance_file(path):
                self._by_key[(name, instance.name)] = Instance(instance.problem, instance.name, instance.data, name)

    @classmethod
    def given(cls, instances: list[Instance]) -> "Instances":
        """Instances made in memory (a benchmark script's variations), not read from files."""
        table = cls({})
        table._by_key = {(i.source, i.name): i for i in instances}
        return table

    def of(self, case: Case) -> Instance:
        return self._by_key[(case.source, case.instance)]


class RunStore:
    def __init__(self, directory: Path):
        self.dir = Path(directory)
        self.rows_path = self.dir / "rows.jsonl"
        self.quarantine_path = self.dir / "rows.quarantine.jsonl"
        self.warnings: list[str] = []
        self._fh = None
        self._rows: list[dict] = []

    # -- creation and reopening ---------------------------------------------------------
    @staticmethod
    def check_new(directory: Path, name: str = "--out") -> None:
        """Refuse a run directory that cannot be created, is being written or already holds a
        run (``name`` is the argument that gave it)."""
        directory = Path(directory)
        if any(p.exists() and not p.is_dir() for p in (directory, *directory.parents)):
            raise InputError(f"{name}: {directory} is (inside) a file; expected a directory")
        check_free(directory)
        if (directory / "cases.json").exists():
            hint = f"use --resume {directory} to finish it" if name == "--out" else "expected a new directory"
            raise InputError(f"{name}: {directory} already holds a run ({hint})")

    @classmethod
    def create(cls, directory: Path, cases: list[Case], sources: dict[str, Source], run_info: dict,
               name: str = "--out") -> "RunStore":
        directory = Path(directory)
        cls.check_new(directory, name)
        hold(directory)
        cls.check_new(directory, name)  # again under the lock: another writer may have just finished
        store = cls(directory)
        # one case a line: the nightly matrix is thousands of cases
        head = {"schema_version": SCHEMA_VERSION,
                "sources": {name: {"path": s.path, "sha256": s.sha256} for name, s in sorted(sources.items())}}
        text = (json.dumps(head, sort_keys=True)[:-1] + ', "cases": [\n'
                + ",\n".join(json.dumps(c.to_dict(), sort_keys=True) for c in cases) + "\n]}\n")
        tmp = directory / "cases.json.tmp"
        tmp.write_text(text)
        os.replace(tmp, directory / "cases.json")
        write_json_atomic(directory / "run.json", {**run_info, "schema_version": SCHEMA_VERSION})
        store.rows_path.touch()
        return store

    @classmethod
    def open(cls, directory: Path, name: str = "--resume", repair: bool = True) -> "RunStore":
        """Reopen a run directory (``name`` is the argument that gave it). With ``repair``,
        this process becomes its writer and the bad lines of rows.jsonl are moved to the
        quarantine file; without, it is only read, and bad lines are left out."""
        directory = Path(directory)
        if not (directory / "cases.json").is_file() or not (directory / "run.json").is_file():
            raise InputError(f"{name}: {directory} is not a run directory (no cases.json and run.json)")
        store = cls(directory)
        cases = store.cases()
        store.run_info()
        if repair:
            hold(directory)
        else:
            check_free(directory)
        lines = store._lines(cases)
        store._rows = [row for _, row in lines if row is not None]
        bad = [line for line, row in lines if row is None]
        if bad and repair:
            store._quarantine(lines)
            store.warnings.append(f"{store.rows_path}: moved {len(bad)} bad line{'s' if len(bad) != 1 else ''} "
                                  f"(not a row of a planned case, cut off, or a second row of one case) to "
                                  f"{store.quarantine_path}; every other row is kept")
        return store

    def _json(self, name: str, kind: type):
        try:
            doc = json.loads((self.dir / name).read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
            raise InputError(f"{self.dir / name}: not a readable JSON file ({type(err).__name__})") from None
        if not isinstance(doc, kind):
            kinds = kind if isinstance(kind, tuple) else (kind,)
            raise InputError(f"{self.dir / name}: expected a JSON {' or '.join(k.__name__ for k in kinds)}")
        return doc

    def _matrix(self) -> dict:
        doc = self._json("cases.json", (dict, list))
        if not isinstance(doc, dict) or doc.get("schema_version") != SCHEMA_VERSION:
            found = doc.get("schema_version", 1) if isinstance(doc, dict) else 1
            raise InputError(f"{self.dir / 'cases.json'}: a run directory of schema version {found}; this ocsuite "
                             f"resumes and merges schema version {SCHEMA_VERSION} only (run the suite again)")
        cases = doc.get("cases")
        if not cases or not all(isinstance(c, dict) and "case_id" in c for c in cases):
            raise InputError(f"{self.dir / 'cases.json'}: expected a non-empty list of cases")
        return doc

    def cases(self) -> list[Case]:
        try:
            return [Case.from_dict(c) for c in self._matrix()["cases"]]
        except TypeError as err:
            raise InputError(f"{self.dir / 'cases.json'}: expected cases of schema version {SCHEMA_VERSION} ({err})") from None

    def sources(self) -> dict[str, Source]:
        try:
            return {name: Source(name, s["path"], s["sha256"]) for name, s in self._matrix().get("sources", {}).items()}
        except (TypeError, KeyError) as err:
            raise InputError(f"{self.dir / 'cases.json'}: expected sources with a path and a sha256 ({err})") from None

    def instances(self) -> Instances:
        """The instances of this run's cases, read from its instance files."""
        return Instances(self.sources())

    def run_info(self) -> dict:
        return self._json("run.json", dict)

    def update_run_info(self, **changes) -> None:
        info = self.run_info()
        info.update(changes)
        write_json_atomic(self.dir / "run.json", info)

    def record_completeness(self) -> bool:
        """Write into run.json how many planned cases have a row, and whether that is all."""
        planned = {c.case_id for c in self.cases()}
        done = self.done_case_ids() & planned
        complete = done == planned
        self.update_run_info(cases_planned=len(planned), cases_done=len(done), complete=complete)
        return complete

    def _lines(self, cases: list[Case] | None) -> list[tuple[bytes, dict | None]]:
        """Each line of rows.jsonl with its row, or None for a bad line: not a whole line of
        JSON, not a row (of a planned case, when ``cases`` is given), or a repeat of a case."""
        if not self.rows_path.exists():
            return []
        planned = None if cases is None else {c.case_id: c for c in cases}
        lines, seen = [], set()
        for line in self.rows_path.read_bytes().splitlines(keepends=True):
            row = _row(line, planned)
            if row is not None and row["case_id"] in seen:
                row = None  # a second row of one case
            elif row is not None:
                seen.add(row["case_id"])
            lines.append((line, row))
        return lines

    def _quarantine(self, lines: list[tuple[bytes, dict | None]]) -> None:
        """Append the bad lines to the quarantine file, then rewrite rows.jsonl without them
        (in that order: a kill in between leaves a line in both, never in neither)."""
        with self.quarantine_path.open("ab") as fh:
            fh.write(b"".join(line if line.endswith(b"\n") else line + b"\n" for line, row in lines if row is None))
            fh.flush()
            os.fsync(fh.fileno())
        tmp = self.rows_path.with_suffix(".jsonl.tmp")
        with tmp.open("wb") as fh:
            fh.write(b"".join(line for line, row in lines if row is not None))
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, self.rows_path)

    # -- writing -----------------------------------------------------------------------------
    def done_case_ids(self) -> set[str]:
        return {row["case_id"] for row in self._rows}

    def artifact_path(self, case_id: str) -> Path:
        return self.dir / "artifacts" / f"{hashlib.sha1(case_id.encode()).hexdigest()[:16]}.npz"

    def convergence_path(self, case_id: str) -> Path:
        return self.artifact_path(case_id).with_suffix(".convergence.npz")

    def _save_arrays(self, path: Path, arrays: dict) -> str:
        path.parent.mkdir(exist_ok=True)
        tmp = path.with_suffix(".tmp.npz")
        np.savez_compressed(tmp, **arrays)
        os.replace(tmp, path)
        return str(path.relative_to(self.dir))

    def append(self, row: Row | dict) -> None:
        """Store one row: its arrays (and convergence history) beside it, its record as one flushed line."""
        if isinstance(row, Row):
            record = row.to_record()
            if row.artifacts:
                record["artifact"] = self._save_arrays(self.artifact_path(row.case_id), row.artifacts)
            if row.convergence:
                record["convergence"] = self._save_arrays(self.convergence_path(row.case_id), row.convergence)
            row = record
        if self._fh is None:
            self._fh = self.rows_path.open("a", encoding="utf-8")
        clean = {k: _clean(v) for k, v in row.items()}
        self._fh.write(json.dumps(clean, default=_json_default) + "\n")
        self._fh.flush()
        self._rows.append(clean)

    def write_tables(self) -> None:
        """Write results.parquet and results.csv from every row so far (atomically)."""
        if not self._rows:
            return
        frame = rows_to_frame(self._rows)
        for name, writer in (("results.parquet", lambda p: frame.to_parquet(p, index=False)),
                             ("results.csv", lambda p: frame.to_csv(p, index=False))):
            tmp = self.dir / (name + ".tmp")
            writer(tmp)
            os.replace(tmp, self.dir / name)

    def close(self) -> None:
        """Close rows.jsonl and write the tables: at the end of a run, finished or interrupted."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None
        self.write_tables()

    def release(self) -> None:
        """Let another process write the run directory (this one otherwise holds it until it exits)."""
        release(self.dir)


def load_results(directory: Path) -> tuple[pd.DataFrame, dict]:
    """Rows of a run and its run.json. The rows come from rows.jsonl, the complete record;
    a run kept without it (a committed baseline) is read from its results.parquet."""
    directory = Path(directory)
    if not (directory / "run.json").is_file():
        raise InputError(f"{directory}: not a run directory (no run.json)")
    store = RunStore(directory)
    found = store.run_info().get("schema_version", 1)
    if found != SCHEMA_VERSION:
        raise InputError(f"{directory / 'run.json'}: a run directory of schema version {found}; this ocsuite reads "
                         f"schema version {SCHEMA_VERSION} only (run the suite again)")
    if not store.rows_path.exists() and (directory / "results.parquet").is_file():
        import pandas as pd

        return pd.read_parquet(directory / "results.parquet"), store.run_info()
    cases = store.cases() if (directory / "cases.json").is_file() else None
    rows = [row for _, row in store._lines(cases) if row is not None]
    if not rows:
        raise InputError(f"{directory}: the run has no finished case yet")
    return rows_to_frame(rows), store.run_info()


def merge_runs(out: Path, shards: list[Path], allow_incomplete: bool = False) -> RunStore:
    """One run directory from the run directories of the shards of one matrix: their
    suite hashes must agree, no case may appear twice, and every shard must have a row
    for each of its cases (unless ``allow_incomplete``). Arrays stored beside rows are
    copied; ``run.json`` is the first shard's, with every shard's run id and command,
    and says whether the merge is complete (every slice of the matrix, every case run)."""
    import shutil

    RunStore.check_new(out, "OUT")
    stores = [RunStore.open(path, "SHARD_DIR", repair=False) for path in shards]
    infos = [s.run_info() for s in stores]
    hashes = {info.get("suite_hash") for info in infos}
    if len(hashes) != 1:
        raise InputError(f"{shards[0]}: the shards come from different suite files (suite_hash differs)")
    for path, store in zip(shards, stores):
        missing = len({c.case_id for c in store.cases()} - store.done_case_ids())
        if missing and not allow_incomplete:
            raise InputError(f"{path}: {missing} of its cases have no row yet (finish it with "
                             f"ocsuite run --resume {path}, or merge with --allow-incomplete)")
    cases, rows, seen, sources = [], [], set(), {}
    for path, store in zip(shards, stores):
        for case in store.cases():
            if case.case_id in seen:
                raise InputError(f"{path}: case {case.case_id!r} is also in another shard; expected disjoint shards")
            seen.add(case.case_id)
            cases.append(case)
        for name, source in store.sources().items():
            if sources.setdefault(name, source).sha256 != source.sha256:
                raise InputError(f"{path}: instance file {name} differs from another shard's (SHA-256)")
        rows += store._rows
    info = dict(infos[0])
    slices = {i.get("shard") for i in infos}
    count = str(infos[0].get("shard") or "/").split("/")[-1]
    whole = count.isdigit() and slices == {f"{k}/{count}" for k in range(1, int(count) + 1)}
    info.update(shard=None if whole else "merged", history=bool(whole and all(i.get("history") for i in infos)))
    info["merged_from"] = [{"run_id": i.get("run_id"), "shard": i.get("shard"), "command": i.get("command")} for i in infos]
    merged = RunStore.create(Path(out), cases, sources, info, name="OUT")
    for path, store in zip(shards, stores):
        if (store.dir / "artifacts").is_dir():
            shutil.copytree(store.dir / "artifacts", merged.dir / "artifacts", dirs_exist_ok=True)
    for row in rows:
        merged.append(row)
    merged.close()
    if not merged.record_completeness() or not whole:
        merged.update_run_info(complete=False, history=False)
    return merged


def _row(line: bytes, planned: dict[str, Case] | None) -> dict | None:
    """The row on one line of rows.jsonl, or None where it is not one (of a planned case)."""
    if not line.endswith(b"\n"):
        return None  # cut off by a kill
    try:
        row = json.loads(line)
    except ValueError:  # not JSON, or not UTF-8
        return None
    if not isinstance(row, dict) or not isinstance(row.get("case_id"), str) or row.get("status") not in STATUSES:
        return None
    if planned is None:
        return row
    case = planned.get(row["case_id"])
    if case is None or any(key in row and row[key] != getattr(case, key) for key in IDENTITY):
        return None
    return row
