"""The result store: one directory per run.

``rows.jsonl`` gets one line per finished case, flushed as soon as the case ends, so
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

from benchmarks.worker import ARTIFACTS_KEY, CORE_COLUMNS, EXTRA_COLUMNS
from problems import get_problem, problem_names
from problems.errors import InputError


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
        derive = getattr(get_problem(problem), "derive", None) if problem in problem_names() else None
        if derive is not None:
            frame = derive(frame)
    metrics = sorted(c for c in frame.columns if c.startswith("metric_"))
    others = sorted(c for c in frame.columns if c not in CORE_COLUMNS + EXTRA_COLUMNS and c not in metrics)
    columns = [c for c in CORE_COLUMNS + EXTRA_COLUMNS if c in frame.columns] + others + metrics
    return frame.reindex(columns=columns)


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
    def create(cls, directory: Path, cases: list[dict], run_info: dict) -> "RunStore":
        directory = Path(directory)
        cls.check_new(directory)
        directory.mkdir(parents=True, exist_ok=True)
        store = cls(directory)
        write_json_atomic(directory / "cases.json", cases)
        write_json_atomic(directory / "run.json", run_info)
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
            raise InputError(f"{self.dir / name}: expected a JSON {kind.__name__}")
        return doc

    def cases(self) -> list[dict]:
        cases = self._json("cases.json", list)
        if not cases or not all(isinstance(c, dict) and "case_id" in c for c in cases):
            raise InputError(f"{self.dir / 'cases.json'}: expected a non-empty list of cases")
        return cases

    def run_info(self) -> dict:
        return self._json("run.json", dict)

    def update_run_info(self, **changes) -> None:
        info = self.run_info()
        info.update(changes)
        write_json_atomic(self.dir / "run.json", info)

    def record_completeness(self) -> bool:
        """Write into run.json how many planned cases have a row, and whether that is all."""
        planned = {c["case_id"] for c in self.cases()}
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

    def append(self, row: dict) -> None:
        artifacts = row.pop(ARTIFACTS_KEY, None)
        if artifacts:
            path = self.artifact_path(row["case_id"])
            path.parent.mkdir(exist_ok=True)
            tmp = path.with_suffix(".tmp.npz")
            np.savez_compressed(tmp, **artifacts)
            os.replace(tmp, path)
            row["artifact"] = str(path.relative_to(self.dir))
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
    store.run_info()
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
        missing = len({c["case_id"] for c in store.cases()} - store.done_case_ids())
        if missing and not allow_incomplete:
            raise InputError(f"{path}: {missing} of its cases have no row yet (finish it with "
                             f"ocsuite run --resume {path}, or merge with --allow-incomplete)")
    cases, rows, seen = [], [], set()
    for path, store in zip(shards, stores):
        for case in store.cases():
            if case["case_id"] in seen:
                raise InputError(f"{path}: case {case['case_id']!r} is also in another shard; expected disjoint shards")
            seen.add(case["case_id"])
            cases.append(case)
        rows += store._rows
    info = dict(infos[0])
    slices = {i.get("shard") for i in infos}
    count = str(infos[0].get("shard") or "/").split("/")[-1]
    whole = count.isdigit() and slices == {f"{k}/{count}" for k in range(1, int(count) + 1)}
    info.update(shard=None if whole else "merged", history=bool(whole and all(i.get("history") for i in infos)))
    info["merged_from"] = [{"run_id": i.get("run_id"), "shard": i.get("shard"), "command": i.get("command")} for i in infos]
    merged = RunStore.create(Path(out), cases, info)
    for path, store in zip(shards, stores):
        if (store.dir / "artifacts").is_dir():
            shutil.copytree(store.dir / "artifacts", merged.dir / "artifacts", dirs_exist_ok=True)
    for row in rows:
        merged.append(row)
    merged.close()
    if not merged.record_completeness() or not whole:
        merged.update_run_info(complete=False, history=False)
    return merged
