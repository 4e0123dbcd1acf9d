"""The result store: one directory per run.

``cases.json`` holds the planned matrix: the instance files it reads (name, path and
SHA-256) and the cases, each referring to its instance by file and name. ``rows.jsonl``
gets one line per finished case, flushed as soon as the case ends, so
a run killed at any moment keeps every finished case; ``results.parquet`` and
``results.csv`` are rewritten atomically from it (at most once a second while the
run goes, and at the end). ``cases.json`` holds the planned matrix so that
``--resume`` runs exactly the missing cases, and ``run.json`` the environment.
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import pandas as pd

import hashlib

import numpy as np

from ocsuite.benchmarks.records import CORE_COLUMNS, EXTRA_COLUMNS, SCHEMA_VERSION, Case, Row, Source
from ocsuite.problems import get_problem, problem_names
from ocsuite.problems.errors import InputError
from ocsuite.problems.instances import Instance, bundled_files, load_instance_file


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
    frame = pd.DataFrame(rows)
    for col in ("verified", "success"):
        if col in frame:
            frame[col] = frame[col].fillna(False).astype(bool)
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
        self._fh = None
        self._last_snapshot = 0.0
        self._rows: list[dict] = []

    # -- creation and reopening ---------------------------------------------------------
    @staticmethod
    def check_new(directory: Path) -> None:
        """Refuse a run directory that cannot be created or already holds a run."""
        directory = Path(directory)
        if any(p.exists() and not p.is_dir() for p in (directory, *directory.parents)):
            raise InputError(f"--out: {directory} is (inside) a file; expected a directory")
        if (directory / "cases.json").exists():
            raise InputError(f"--out: {directory} already holds a run (use --resume {directory} to finish it)")

    @classmethod
    def create(cls, directory: Path, cases: list[Case], sources: dict[str, Source], run_info: dict) -> "RunStore":
        directory = Path(directory)
        cls.check_new(directory)
        directory.mkdir(parents=True, exist_ok=True)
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
    def open(cls, directory: Path) -> "RunStore":
        directory = Path(directory)
        if not (directory / "cases.json").is_file() or not (directory / "run.json").is_file():
            raise InputError(f"--resume: {directory} is not a run directory (no cases.json and run.json)")
        store = cls(directory)
        store.cases()
        store.run_info()
        store._rows = store._read_rows(truncate=True)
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

    def _read_rows(self, truncate: bool = False) -> list[dict]:
        if not self.rows_path.exists():
            return []
        data = self.rows_path.read_bytes()
        rows, good = [], 0
        for line in data.splitlines(keepends=True):
            if not line.endswith(b"\n"):
                break  # a line cut off by a kill
            try:
                row = json.loads(line)
            except (json.JSONDecodeError, UnicodeDecodeError):
                break
            if not isinstance(row, dict) or "case_id" not in row:
                raise InputError(f"{self.rows_path}: line {len(rows) + 1}: expected a result row (a JSON object with a case_id)")
            rows.append(row)
            good += len(line)
        if truncate and good < len(data):
            with self.rows_path.open("r+b") as fh:
                fh.truncate(good)
        return rows

    # -- writing -----------------------------------------------------------------------------
    def done_case_ids(self) -> set[str]:
        return {row["case_id"] for row in self._rows}

    def artifact_path(self, case_id: str) -> Path:
        return self.dir / "artifacts" / f"{hashlib.sha1(case_id.encode()).hexdigest()[:16]}.npz"

    def append(self, row: Row | dict) -> None:
        """Store one row: its arrays beside it, its record as one flushed line."""
        if isinstance(row, Row):
            record = row.to_record()
            if row.artifacts:
                path = self.artifact_path(row.case_id)
                path.parent.mkdir(exist_ok=True)
                tmp = path.with_suffix(".tmp.npz")
                np.savez_compressed(tmp, **row.artifacts)
                os.replace(tmp, path)
                record["artifact"] = str(path.relative_to(self.dir))
            row = record
        if self._fh is None:
            self._fh = self.rows_path.open("a", encoding="utf-8")
        clean = {k: _clean(v) for k, v in row.items()}
        self._fh.write(json.dumps(clean, default=_json_default) + "\n")
        self._fh.flush()
        self._rows.append(clean)
        if time.monotonic() - self._last_snapshot > 1.0:
            self.snapshot()

    def snapshot(self) -> None:
        """Rewrite results.parquet and results.csv from every row so far (atomically)."""
        self._last_snapshot = time.monotonic()
        if not self._rows:
            return
        frame = rows_to_frame(self._rows)
        for name, writer in (("results.parquet", lambda p: frame.to_parquet(p, index=False)),
                             ("results.csv", lambda p: frame.to_csv(p, index=False))):
            tmp = self.dir / (name + ".tmp")
            writer(tmp)
            os.replace(tmp, self.dir / name)

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None
        self.snapshot()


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
        return pd.read_parquet(directory / "results.parquet"), store.run_info()
    rows = store._read_rows()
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

    stores = []
    for path in shards:
        if not (Path(path) / "cases.json").is_file() or not (Path(path) / "run.json").is_file():
            raise InputError(f"SHARD_DIR: {path} is not a run directory (no cases.json and run.json)")
        stores.append(RunStore.open(Path(path)))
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
    merged = RunStore.create(Path(out), cases, sources, info)
    for path, store in zip(shards, stores):
        if (store.dir / "artifacts").is_dir():
            shutil.copytree(store.dir / "artifacts", merged.dir / "artifacts", dirs_exist_ok=True)
    for row in rows:
        merged.append(row)
    merged.close()
    if not merged.record_completeness() or not whole:
        merged.update_run_info(complete=False, history=False)
    return merged
