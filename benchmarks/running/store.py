"""The result store: one directory per run.

``cases.json`` holds the planned matrix: the instance files it reads (name, path and
SHA-256) and the cases, each referring to its instance by file and name. ``rows.jsonl``
gets one line per finished case, written as soon as the case ends, so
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
Every file is read through :mod:`benchmarks.readers`.

A run directory owns only what it created: ``run --out`` and ``merge OUT`` take a
missing or an empty directory, ``report --out`` a directory that is new, empty, a run
directory or one a report was written to (it holds ``report-files.csv``), and
``compare --out`` a new file or one a comparison was written to. Nothing else is ever
overwritten or deleted.

The first write that fails (a full disk, no permission) raises :class:`WriteFailed`,
naming the file and the system's reason; the store then writes no more rows, and the
rows already in ``rows.jsonl`` stay whole (a partial last line is cut back, or else left
for the readers to leave out), so ``--resume`` finishes the run once there is room.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import math
import os
import re
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ocsuite.benchmarks.running.lock import LOCK_FILE, check_free, hold, release
from ocsuite.benchmarks.running.readers import (HISTORY_COLUMNS, Matrix, bad_lines_left_out, check_table, read_matrix, read_results_table, read_row_lines,
                                        read_run_info, warn)
from ocsuite.benchmarks.running.records import (CORE_COLUMNS, EXTRA_COLUMNS, MESSAGE_LIMIT, NUMBER_COLUMNS, SCHEMA_VERSION, Case, Row,
                                              Source, plan_fingerprint)
from ocsuite.problems import get_problem, problem_names
from ocsuite.errors import InputError
from ocsuite.problems.instances import Instance, bundled_files, load_instance_file

if TYPE_CHECKING:
    import pandas as pd


class WriteFailed(OSError):
    """A file of a run directory (or a report, or a comparison) could not be written: a
    full disk, no permission, a read-only file system. ``path`` is the file, ``strerror``
    and ``errno`` the system's reason; ``str()`` is the one line to print. The store
    raises it at the first failed write and writes no more rows after it."""

    def __init__(self, path: Path, err: OSError):
        code, reason = err.errno, err.strerror or (str(err).splitlines() or [type(err).__name__])[0]
        found = re.search(r"\[errno (\d+)\]", reason)  # pyarrow's IO errors carry the errno in their text
        if found:
            code, reason = int(found.group(1)), os.strerror(int(found.group(1)))
        super().__init__(code, reason, str(path))
        self.path = Path(path)

    def __str__(self) -> str:
        return f"{self.path}: cannot be written ({self.strerror})"

    def __reduce__(self):  # picklable, as an OSError of its own signature is not
        return (_write_failed, (str(self.path), self.errno, self.strerror))


def _write_failed(path: str, errno_: int | None, strerror: str) -> WriteFailed:
    return WriteFailed(Path(path), OSError(errno_, strerror))


def _remove(path: Path) -> None:
    with contextlib.suppress(OSError):
        os.unlink(path)


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write ``path`` whole or not at all (a temporary file beside it, then a rename); on
    failure remove the temporary file and raise :class:`WriteFailed` naming ``path``."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            _write_all(fd, data)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except OSError as err:
        _remove(tmp)
        raise WriteFailed(path, err) from None


def write_text_atomic(path: Path, text: str) -> None:
    write_bytes_atomic(path, text.encode("utf-8"))


def write_with(path: Path, writer: Callable[[Path], object], tmp: Path | None = None) -> None:
    """``writer(tmp)`` then a rename to ``path``, as :func:`write_bytes_atomic`, for the writers of
    other libraries (pandas, pyarrow, numpy)."""
    path = Path(path)
    tmp = tmp or path.with_name(path.name + ".tmp")
    try:
        writer(tmp)
        os.replace(tmp, path)
    except OSError as err:  # pyarrow's IO errors are OSErrors too
        _remove(tmp)
        raise WriteFailed(path, err) from None


def _json_default(value):
    if hasattr(value, "item"):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _clean(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else value
    return value


def write_json_atomic(path: Path, doc) -> None:
    write_bytes_atomic(path, (json.dumps(doc, indent=2, sort_keys=True, default=_json_default) + "\n").encode())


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


def _entries(directory: Path, name: str) -> list[str]:
    """The names in ``directory`` but a lock file (sorted); refused in one line where it cannot be listed."""
    try:
        return sorted(p.name for p in directory.iterdir() if p.name != LOCK_FILE)
    except OSError as err:
        raise InputError(f"{name}: {directory}: cannot be read ({err.strerror or type(err).__name__})") from None


def _sample(names: list[str]) -> str:
    more = f" and {len(names) - 1} more" if len(names) > 1 else ""
    return f"{names[0]!r}{more}"


def _resolvable(directory: Path, name: str) -> None:
    try:
        directory.resolve()
    except (RuntimeError, OSError):  # a symlink loop: RuntimeError before Python 3.13, OSError (ELOOP) since
        raise InputError(f"{name}: {directory}: a symlink loop; expected a directory") from None


def is_run_directory(directory: Path) -> bool:
    """Whether ``directory`` holds a run (its ``cases.json`` and ``run.json``)."""
    return (Path(directory) / "cases.json").is_file() and (Path(directory) / "run.json").is_file()


class RunStore:
    def __init__(self, directory: Path):
        self.dir = Path(directory)
        self.rows_path = self.dir / "rows.jsonl"
        self.quarantine_path = self.dir / "rows.quarantine.jsonl"
        self.warnings: list[str] = []
        self.failed: WriteFailed | None = None  # the first write that failed: no row is written after it
        self._fd: int | None = None
        self._size = 0
        self._rows: list[dict] = []
        self._matrix: Matrix | None = None

    # -- creation and reopening ---------------------------------------------------------
    @staticmethod
    def check_new(directory: Path, name: str = "--out") -> None:
        """Refuse a run directory that cannot be created, is being written, already holds a
        run, or holds anything at all (``name`` is the argument that gave it): a run
        directory is one the suite creates or finds empty, so nothing of a user's is ever
        overwritten (a ``run.lock`` left by a killed writer does not count)."""
        directory = Path(directory)
        _resolvable(directory, name)
        if any(p.exists() and not p.is_dir() for p in (directory, *directory.parents)):
            raise InputError(f"{name}: {directory} is (inside) a file; expected a directory")
        check_free(directory)
        if (directory / "cases.json").exists():
            hint = f"use --resume {directory} to finish it" if name == "--out" else "expected a new directory"
            raise InputError(f"{name}: {directory} already holds a run ({hint})")
        held = _entries(directory, name) if directory.is_dir() else []
        if held:
            raise InputError(f"{name}: {directory} is not empty (it holds {_sample(held)}); expected a missing or "
                             "empty directory (ocsuite writes a run only where nothing else is)")

    @classmethod
    def create(cls, directory: Path, cases: list[Case], sources: dict[str, Source], run_info: dict,
               name: str = "--out") -> "RunStore":
        """A new run directory: ``cases.json``, then ``run.json`` (marked incomplete until the
        end of the run says otherwise), then an empty ``rows.jsonl``."""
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
        write_bytes_atomic(directory / "cases.json", text.encode())
        write_json_atomic(directory / "run.json", {"complete": False, "cases_planned": len(cases), "cases_done": 0,
                                                   **run_info, "schema_version": SCHEMA_VERSION})
        try:
            store.rows_path.touch()
        except OSError as err:
            raise WriteFailed(store.rows_path, err) from None
        return store

    @classmethod
    def open(cls, directory: Path, name: str = "--resume", repair: bool = True) -> "RunStore":
        """Reopen a run directory (``name`` is the argument that gave it). With ``repair``,
        this process becomes its writer and the bad lines of rows.jsonl are moved to the
        quarantine file; without, it is only read, and bad lines are left out, with a warning."""
        directory = Path(directory)
        if not is_run_directory(directory):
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
        elif bad:
            warn(bad_lines_left_out(store.rows_path, len(bad), directory))
        return store

    def _read_matrix(self) -> Matrix:
        if self._matrix is None:  # cases.json is written once, when the run is planned
            self._matrix = read_matrix(self.dir)
        return self._matrix

    def cases(self) -> list[Case]:
        return self._read_matrix().cases

    def sources(self) -> dict[str, Source]:
        return self._read_matrix().sources

    def instances(self) -> Instances:
        """The instances of this run's cases, read from its instance files."""
        return Instances(self.sources())

    def run_info(self) -> dict:
        return read_run_info(self.dir)

    def update_run_info(self, **changes) -> None:
        info = self.run_info()
        info.update(changes)
        self._guard(lambda: write_json_atomic(self.dir / "run.json", info))

    def record_completeness(self) -> bool:
        """Write into run.json how many planned cases have a row, and whether that is all (a
        merge with a shard missing is never complete, and counts the whole plan's cases).
        After an earlier failed write this is best effort: run.json was marked incomplete
        when the run was created, and the first failure is the one to report."""
        planned = {c.case_id for c in self.cases()}
        done = self.done_case_ids() & planned
        info = self.run_info()
        missing = info.get("shards_missing") or []
        total = info["plan_cases"] if missing and isinstance(info.get("plan_cases"), int) else len(planned)
        complete = done == planned and not missing
        earlier = self.failed
        try:
            self.update_run_info(cases_planned=total, cases_done=len(done), complete=complete)
        except WriteFailed:
            if earlier is None:
                raise
        return complete

    def _lines(self, cases: list[Case] | None) -> list[tuple[bytes, dict | None]]:
        """Each line of rows.jsonl with its row, or None for a bad line: not a whole line of
        JSON, not a row (of a planned case, when ``cases`` is given), or a repeat of a case."""
        return read_row_lines(self.rows_path, None if cases is None else {c.case_id: c for c in cases})

    def _quarantine(self, lines: list[tuple[bytes, dict | None]]) -> None:
        """Append the bad lines to the quarantine file, then rewrite rows.jsonl without them
        (in that order: a kill in between leaves a line in both, never in neither)."""
        bad = b"".join(line if line.endswith(b"\n") else line + b"\n" for line, row in lines if row is None)
        try:
            fd = os.open(self.quarantine_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
            try:
                _write_all(fd, bad)
                os.fsync(fd)
            finally:
                os.close(fd)
        except OSError as err:
            raise self._fail(WriteFailed(self.quarantine_path, err)) from None

        def rewrite(tmp: Path) -> None:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            try:
                _write_all(fd, b"".join(line for line, row in lines if row is not None))
                os.fsync(fd)
            finally:
                os.close(fd)

        self._guard(lambda: write_with(self.rows_path, rewrite, self.rows_path.with_suffix(".jsonl.tmp")))

    # -- writing -----------------------------------------------------------------------------
    def _fail(self, err: WriteFailed) -> WriteFailed:
        """Remember the first failed write (no row is written after it) and return it: a later
        write that fails too (a run.json update on the way out) raises the first failure, the
        one that stopped the run, whichever write comes next."""
        if self.failed is None:
            self.failed = err
        return self.failed

    def _guard(self, write: Callable[[], None]) -> None:
        try:
            write()
        except WriteFailed as err:
            raise self._fail(err) from None

    def done_case_ids(self) -> set[str]:
        return {row["case_id"] for row in self._rows}

    def artifact_path(self, case_id: str) -> Path:
        return self.dir / "artifacts" / f"{hashlib.sha1(case_id.encode()).hexdigest()[:16]}.npz"

    def convergence_path(self, case_id: str) -> Path:
        return self.artifact_path(case_id).with_suffix(".convergence.npz")

    def message_path(self, case_id: str) -> Path:
        return self.artifact_path(case_id).with_suffix(".message.txt")

    def _save_message(self, case_id: str, message: str) -> str:
        """The message the results table keeps: the whole text up to ``MESSAGE_LIMIT``
        characters; a longer one is written whole beside the row and its start names that file."""
        if len(message) <= MESSAGE_LIMIT:
            return message
        path = self.message_path(case_id)
        try:
            path.parent.mkdir(exist_ok=True)
        except OSError as err:
            raise self._fail(WriteFailed(path.parent, err)) from None
        self._guard(lambda: write_text_atomic(path, message))
        return f"{message[:MESSAGE_LIMIT]}... (full text in {path.relative_to(self.dir)})"

    def _save_arrays(self, path: Path, arrays: dict) -> str:
        try:
            path.parent.mkdir(exist_ok=True)
        except OSError as err:
            raise self._fail(WriteFailed(path.parent, err)) from None
        self._guard(lambda: write_with(path, lambda tmp: np.savez_compressed(tmp, **arrays), path.with_suffix(".tmp.npz")))
        return str(path.relative_to(self.dir))

    def append(self, row: Row | dict) -> None:
        """Store one row: its arrays (and convergence history) beside it, its record as one
        line written at once. Raises :class:`WriteFailed` at a failed write, and again at every
        later call: a run whose record cannot be written must stop, not solve into the void."""
        if self.failed is not None:
            raise self.failed
        if isinstance(row, Row):
            record = row.to_record()
            record["message"] = self._save_message(row.case_id, row.message)
            if row.artifacts:
                record["artifact"] = self._save_arrays(self.artifact_path(row.case_id), row.artifacts)
            if row.convergence:
                record["convergence"] = self._save_arrays(self.convergence_path(row.case_id), row.convergence)
            row = record
        clean = {k: _clean(v) for k, v in row.items()}
        self._write_line((json.dumps(clean, default=_json_default) + "\n").encode())
        self._rows.append(clean)

    def _write_line(self, data: bytes) -> None:
        """Append one line to rows.jsonl, unbuffered: it is on its way to the disk when this
        returns. A failed write is cut back to the last whole line where the system lets it
        (the readers leave a partial line out where it does not)."""
        try:
            if self._fd is None:
                self._fd = os.open(self.rows_path, os.O_RDWR | os.O_APPEND | os.O_CREAT, 0o644)
                self._size = os.fstat(self._fd).st_size
                if self._size and os.pread(self._fd, 1, self._size - 1) != b"\n":
                    _write_all(self._fd, b"\n")  # never join a new row to a line cut short
                    self._size += 1
        except OSError as err:
            raise self._fail(WriteFailed(self.rows_path, err)) from None
        try:
            _write_all(self._fd, data)
        except OSError as err:
            with contextlib.suppress(OSError):
                os.ftruncate(self._fd, self._size)
            raise self._fail(WriteFailed(self.rows_path, err)) from None
        self._size += len(data)

    def write_tables(self) -> None:
        """Write results.parquet and results.csv from every row so far (atomically)."""
        if not self._rows:
            return
        frame = rows_to_frame(self._rows)
        for name, writer in (("results.parquet", lambda p: frame.to_parquet(p, index=False)),
                             ("results.csv", lambda p: frame.to_csv(p, index=False))):
            self._guard(lambda: write_with(self.dir / name, writer))

    def close(self) -> None:
        """Close rows.jsonl and write the tables: at the end of a run, finished or interrupted.
        After a failed write the tables are left to ``--resume`` (the disk that failed would
        fail them too, and the first failure is the one to report)."""
        if self._fd is not None:
            fd, self._fd = self._fd, None
            try:
                os.close(fd)
            except OSError as err:
                if self.failed is None:
                    raise self._fail(WriteFailed(self.rows_path, err)) from None
        if self.failed is None:
            self.write_tables()

    def release(self) -> None:
        """Let another process write the run directory (this one otherwise holds it until it exits)."""
        release(self.dir)


@dataclass
class RunData:
    """A stored run as the readers see it: its rows, its run.json and how many bad lines
    of rows.jsonl were left out (their cases count as missing)."""

    frame: pd.DataFrame
    info: dict
    left_out: int = 0


def load_run(directory: Path) -> RunData:
    """A run's rows and run.json. The rows come from rows.jsonl, the complete record (its
    bad lines left out, with a warning); a run kept without it (a committed baseline) is
    read from its results.parquet."""
    directory = Path(directory)
    if not (directory / "run.json").is_file():
        raise InputError(f"{directory}: not a run directory (no run.json)")
    store = RunStore(directory)
    info = store.run_info()
    if not store.rows_path.exists() and (directory / "results.parquet").is_file():
        return RunData(read_results_table(directory / "results.parquet"), info)
    cases = store.cases() if (directory / "cases.json").is_file() else None
    lines = store._lines(cases)
    rows = [row for _, row in lines if row is not None]
    bad = len(lines) - len(rows)
    if bad:
        warn(bad_lines_left_out(store.rows_path, bad, directory))
    if not rows:
        raise InputError(f"{directory}: the run has no finished case yet")
    return RunData(check_table(store.rows_path, rows_to_frame(rows)), info, bad)


def load_results(directory: Path) -> tuple[pd.DataFrame, dict]:
    """Rows of a run and its run.json (see :func:`load_run`)."""
    run = load_run(directory)
    return run.frame, run.info


# -- merging shards -------------------------------------------------------------------------------

_SLICE = re.compile(r"([1-9][0-9]*)/([1-9][0-9]*)")
# what one run records of itself and a merge must not take from its first shard
_PER_RUN = ("resumed", "cases_planned", "cases_done", "complete", "shards_missing", "merged_from", "shard_costs")


@dataclass(frozen=True)
class ShardPlan:
    """The slices of one plan that a merge was given: ``count`` slices in all, ``missing``
    those not given (``K/N``), the whole plan's hash and case count where the shards record them."""

    count: int
    missing: list[str]
    plan_hash: str | None
    plan_cases: int | None


def _short(value) -> str:
    return repr(value[:12] if isinstance(value, str) else value)


def _one(paths: list[Path], infos: list[dict], key: str, what: str) -> None:
    """Refuse shards whose ``key`` of run.json differs, naming the first that differs from the first shard."""
    first = infos[0].get(key)
    for path, info in zip(paths, infos):
        if info.get(key) != first:
            raise InputError(f"{path}: the shards come from different {what} ({key} {_short(info.get(key))}, "
                             f"the first shard's {_short(first)}); expected shards of one {what[:-1]}")


def _shard_plan(paths: list[Path], infos: list[dict]) -> ShardPlan | None:
    """The plan the shards slice, or None for runs that are not shards (merged as parts); refuse
    shards and runs that are not shards together, slices of different counts or of different plans."""
    slices = [_SLICE.fullmatch(str(info.get("shard") or "")) for info in infos]
    if not any(slices):
        return None
    for path, found in zip(paths, slices):
        if found is None:
            raise InputError(f"{path}: not a shard (no --shard K/N) while the others are; expected the shards of "
                             "one plan, or runs that are not shards")
    counts = {int(found.group(2)) for found in slices}
    if len(counts) != 1:
        raise InputError(f"{paths[0]}: the shards slice the plan into different counts ({', '.join(sorted(map(str, counts)))}); "
                         "expected the K/N slices of one N")
    hashes = [info.get("plan_hash") for info in infos]
    if all(hashes):
        _one(paths, infos, "plan_hash", "plans")
        _one(paths, infos, "plan_cases", "plans")
    count = counts.pop()
    given = {int(found.group(1)) for found in slices}
    missing = [f"{k}/{count}" for k in range(1, count + 1) if k not in given]
    return ShardPlan(count, missing, hashes[0] if all(hashes) else None,
                     infos[0].get("plan_cases") if all(hashes) else None)


def _copy_artifacts(source: Path, target: Path) -> None:
    """Copy a shard's arrays into the merged run directory, one file at a time."""
    for path in sorted(source.iterdir()):
        if path.is_file():
            destination = target / path.name
            try:
                target.mkdir(exist_ok=True)
                shutil.copyfile(path, destination)
            except OSError as err:
                raise WriteFailed(destination, err) from None


def merge_runs(out: Path, shards: list[Path], allow_incomplete: bool = False) -> RunStore:
    """One run directory from the run directories of the shards of one plan (``--shard K/N``),
    or of runs that are not shards (parts of one suite file, maybe of several commits, merged as an
    incomplete run). Refused: runs of different suite files, shards of different plans or commits,
    a run directory of another schema, a case in two runs, and, unless ``allow_incomplete``, a run
    with a case not yet run or a slice of the plan not given. Arrays stored beside rows are copied; ``run.json`` is the first shard's, with
    every shard's run id, command and commit, and says whether the merge is complete (every slice
    of the plan, every case run; with a slice missing it counts the whole plan's cases)."""
    RunStore.check_new(out, "OUT")
    stores = [RunStore.open(path, "SHARD_DIR", repair=False) for path in shards]
    infos = [s.run_info() for s in stores]
    _one(shards, infos, "suite_hash", "suite files")
    plan = _shard_plan(shards, infos)
    if plan is not None:  # the slices of one plan ran one commit; parts keep theirs in merged_from
        _one(shards, infos, "git_commit", "commits")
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
    if plan is not None and plan.missing and not allow_incomplete:
        of = f" of {plan.plan_cases} cases" if plan.plan_cases else ""
        raise InputError(f"shard {', '.join(plan.missing)} missing: {len(shards)} of the {plan.count} shards of the "
                         f"plan{of} given; pass every shard's run directory, or merge with --allow-incomplete")
    if plan is not None and not plan.missing and plan.plan_hash and plan_fingerprint(cases) != plan.plan_hash:
        raise InputError(f"{shards[0]}: the shards' cases together are not the plan they record (plan_hash differs); "
                         "expected the unchanged run directories of every shard")
    whole = plan is not None and not plan.missing
    info = {k: v for k, v in infos[0].items() if k not in _PER_RUN}
    info.update(shard=None if whole else "merged", history=bool(whole and all(i.get("history") for i in infos)),
                git_dirty=any(bool(i.get("git_dirty")) for i in infos),
                shards_missing=plan.missing if plan is not None else [],
                merged_from=[{key: i.get(key) for key in ("run_id", "shard", "command", "git_commit", "git_dirty",
                                                          "ocsuite_version", "started_utc")} for i in infos])
    merged = RunStore.create(Path(out), cases, sources, info, name="OUT")
    for store in stores:
        if (store.dir / "artifacts").is_dir():
            _copy_artifacts(store.dir / "artifacts", merged.dir / "artifacts")
    for row in rows:
        merged.append(row)
    merged.close()
    if not merged.record_completeness() or not whole:
        merged.update_run_info(complete=False, history=False)
    return merged


# -- what the report and compare may overwrite ----------------------------------------------------

REPORT_MARKER = "report-files.csv"  # the files of the report ocsuite wrote into a directory, one a line
_MARKER_HEADER = "file"
_LEGACY_TITLE = re.compile(r"# Run .+: suite .+")


def _legacy_report(directory: Path) -> bool:
    """A report written before the marker existed: its report.md's title and its environment table."""
    try:
        with (directory / "report.md").open("rb") as fh:
            title = fh.readline().decode("utf-8", "replace").rstrip("\n")
    except OSError:
        return False
    return bool(_LEGACY_TITLE.fullmatch(title)) and (directory / "tables" / "environment.csv").is_file()


def _marked(directory: Path) -> bool:
    try:
        with (directory / REPORT_MARKER).open("rb") as fh:
            return fh.readline().rstrip(b"\r\n") == _MARKER_HEADER.encode()
    except OSError:
        return False


def _history_table(path: Path) -> bool:
    """Whether ``path`` is a history table of ours (its header) or the quarantine of one."""
    if path.name == "history.quarantine.csv":
        return path.is_file()
    try:
        with path.open("rb") as fh:
            header = fh.readline().decode("utf-8", "replace").rstrip("\r\n").split(",")
    except OSError:
        return False
    return path.name == "history.csv" and set(HISTORY_COLUMNS) <= set(header)


def check_report_dir(directory: Path, name: str = "--out") -> None:
    """Refuse to write a report into a directory that holds files ocsuite did not write: it
    must be missing, a run directory (whose report is part of it), one a report was written to
    (it holds ``report-files.csv``, or, from before that file, a report.md of ours with its
    tables), or hold nothing but run directories and their history table (a results store,
    as ``results/`` with ``baseline/`` and ``history.csv`` before its first report). The report
    then overwrites only the files of its own names, and deletes nothing."""
    directory = Path(directory)
    _resolvable(directory, name)
    if not directory.is_dir() or is_run_directory(directory) or _marked(directory) or _legacy_report(directory):
        return
    held = [entry for entry in _entries(directory, name)
            if not (is_run_directory(directory / entry) or _history_table(directory / entry))]
    if not held:
        return
    raise InputError(f"{name}: {directory} holds files ocsuite did not write ({_sample(held)}); expected a missing or "
                     f"empty directory, a run directory, or one an ocsuite report was written to (it holds {REPORT_MARKER})")


def mark_report_dir(directory: Path, files: list[Path]) -> Path:
    """Write the report's marker: the files it wrote into ``directory``, relative, sorted (the
    same report gives the same bytes). Written with an empty list before the report's first
    file, so that a report cut short still marks the directory as ours."""
    directory = Path(directory)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([_MARKER_HEADER])
    writer.writerows([name] for name in sorted({os.path.relpath(p, directory) for p in files}))
    write_text_atomic(directory / REPORT_MARKER, buffer.getvalue())
    return directory / REPORT_MARKER


def report_files(directory: Path) -> set[str]:
    """The files, relative, that the last report written into ``directory`` lists in its marker."""
    try:
        with (Path(directory) / REPORT_MARKER).open(newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError:
        return set()
    return {row[0] for row in rows[1:] if row}


COMPARISON_TITLE = "# Comparison: "  # the first line of every comparison ocsuite compare writes


def check_compare_out(path: Path, name: str = "--out") -> None:
    """Refuse a ``compare --out`` file that is a directory, lies in no directory, or exists and is
    not a comparison ocsuite wrote (its first line is not ``# Comparison: ...``): an earlier
    comparison is replaced, anything else of a user's is left alone."""
    path = Path(path)
    _resolvable(path, name)
    if path.is_dir():
        raise InputError(f"{name}: {path} is a directory; expected a file for the comparison")
    if not path.parent.is_dir():
        raise InputError(f"{name}: {path.parent} is not a directory; expected a file in an existing directory")
    if not path.exists():
        return
    try:
        with path.open("rb") as fh:
            first = fh.readline()
    except OSError as err:
        raise InputError(f"{name}: {path}: cannot be read ({err.strerror or type(err).__name__})") from None
    if not first.startswith(COMPARISON_TITLE.encode()):
        raise InputError(f"{name}: {path} exists and is not a comparison ocsuite wrote; expected a new file, or one "
                         "an earlier ocsuite compare --out wrote (it is replaced)")
