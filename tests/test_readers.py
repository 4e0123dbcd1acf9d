"""The readers and writers of a run directory under faults: each corruption of a file the
suite reads is refused in one line naming the file, whichever command reads it, or left out
with one warning that counts it; each failed write stops the store at once, naming the file,
with every row already on disk whole."""

import contextlib
import errno
import io
import json
import os
import shutil
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ocsuite.benchmarks.running import readers
from ocsuite.benchmarks.cli import main
from ocsuite.benchmarks.running.records import CORE_COLUMNS, EXTRA_COLUMNS, SCHEMA_VERSION, Case, Row, plan_fingerprint
from ocsuite.benchmarks.running.store import RunStore, WriteFailed, load_run, merge_runs, rows_to_frame
from ocsuite.errors import InputError
from tests.conftest import REPO


@pytest.fixture(autouse=True)
def _fresh_warnings(monkeypatch):
    """Each test sees the readers' warnings anew (they are printed once per process)."""
    monkeypatch.setattr(readers, "_warned", set())


def case(k: int, problem: str = "p", source: str = "f.toml") -> Case:
    return Case(case_id=f"{problem}|i{k}|f|b|default|none|0", suite="s", problem=problem, instance=f"i{k}", source=source,
                formulation="f", backend="b", settings="default", smoother="none", repeat=0, seed=k, timeout_s=10.0,
                formulation_version="v")


def row(c: Case, **changes) -> dict:
    """A whole row of case ``c``, as a run writes it."""
    record = {name: None for name in CORE_COLUMNS + EXTRA_COLUMNS}
    record.update({name: getattr(c, name) for name in ("case_id", "run_id", "suite", "problem", "instance", "formulation",
                                                        "backend", "settings", "smoother", "repeat", "seed", "timeout_s",
                                                        "formulation_version")})
    record.update(status="optimal", verified=True, success=True, objective=1.0 + c.seed, objective_sense="min",
                  primal_residual=0.0, iterations=3, build_time_s=0.0, solve_time_s=0.01, smooth_time_s=0.0,
                  wall_time_s=0.02, backend_status="", message="", executor="local", workers=1, warm_start=False,
                  tolerance_scale=1.0, schema_version=SCHEMA_VERSION)
    record.update(changes)
    return record


def fake_run(directory: Path, count: int = 4, info: dict | None = None, cases: list[Case] | None = None,
             done: int | None = None) -> Path:
    """A finished run directory of ``cases`` (``count`` of problem ``p``), ``done`` of them with a row."""
    cases = cases if cases is not None else [case(k) for k in range(count)]
    store = RunStore.create(directory, cases, {}, {"run_id": directory.name, "suite": "s", "suite_hash": "h",
                                                   "git_commit": "c" * 40, "command": ["ocsuite", "run"], **(info or {})})
    for c in cases[:len(cases) if done is None else done]:
        store.append(row(c))
    store.close()
    store.record_completeness()
    store.release()
    return directory


def one_line_about(err: Exception, path: Path) -> str:
    message = str(err)
    assert "\n" not in message and message.startswith(str(path)), message
    return message


# -- run.json and cases.json: refused in one line by every reader ------------------------------

def _edit_json(path: Path, **changes) -> bytes:
    doc = json.loads(path.read_text())
    doc.update(changes)
    return json.dumps({k: v for k, v in doc.items() if v is not ...}).encode()


RUN_JSON = {
    "empty": lambda _p: b"",
    "cut": lambda p: p.read_bytes()[: len(p.read_bytes()) // 2],
    "random bytes": lambda _p: b"\xff\xfe\x00\x81garbage\x00",
    "a list": lambda _p: b"[1, 2]",
    "nested too deep": lambda _p: b"[" * 100000,
    "schema 1": lambda p: _edit_json(p, schema_version=...),
    "schema 3": lambda p: _edit_json(p, schema_version=3),
    "command not a list": lambda p: _edit_json(p, command="ocsuite run"),
    "command of numbers": lambda p: _edit_json(p, command=[1, 2]),
    "shard a number": lambda p: _edit_json(p, shard=2),
    "run id null": lambda p: _edit_json(p, run_id=None),
    "complete a string": lambda p: _edit_json(p, complete="yes"),
}

CASES_JSON = {
    "empty": lambda _p: b"",
    "cut": lambda p: p.read_bytes()[:-20],
    "random bytes": lambda _p: bytes(range(256)),
    "schema 1 (a list)": lambda _p: b'[{"case_id": "a"}]',
    "no schema version": lambda p: _edit_json(p, schema_version=...),
    "no cases": lambda p: _edit_json(p, cases=[]),
    "cases not a list": lambda p: _edit_json(p, cases={"a": 1}),
    "a case without a backend": lambda p: _edit_json(p, cases=[{k: v for k, v in case(0).to_dict().items() if k != "backend"}]),
    "a repeat as text": lambda p: _edit_json(p, cases=[{**case(0).to_dict(), "repeat": "0"}]),
    "a repeat as true": lambda p: _edit_json(p, cases=[{**case(0).to_dict(), "repeat": True}]),
    "a case not an object": lambda p: _edit_json(p, cases=[3]),
    "sources without sha256": lambda p: _edit_json(p, sources={"f.toml": {"path": ""}}),
}


def _every_reader(run: Path, out: Path) -> list:
    """What each command does with a run directory: run --resume (repairs it), merge (reads it
    as a shard), report and compare (load its rows)."""
    return [lambda: RunStore.open(run), lambda: RunStore.open(run, "SHARD_DIR", repair=False),
            lambda: merge_runs(out, [run]), lambda: load_run(run)]


@pytest.mark.parametrize("name", sorted(RUN_JSON))
def test_a_bad_run_json_is_refused_in_one_line_by_every_reader(tmp_path, name):
    run = fake_run(tmp_path / "run")
    path = run / "run.json"
    path.write_bytes(RUN_JSON[name](path))
    rows = (run / "rows.jsonl").read_bytes()
    for read in _every_reader(run, tmp_path / "merged"):
        with pytest.raises(InputError) as err:
            read()
        one_line_about(err.value, path)
    assert not (tmp_path / "merged").exists() and (run / "rows.jsonl").read_bytes() == rows
    if name.startswith("schema"):
        assert "schema version" in str(err.value)


@pytest.mark.parametrize("name", sorted(CASES_JSON))
def test_a_bad_cases_json_is_refused_in_one_line_by_every_reader(tmp_path, name):
    run = fake_run(tmp_path / "run")
    path = run / "cases.json"
    path.write_bytes(CASES_JSON[name](path))
    for read in _every_reader(run, tmp_path / "merged"):
        with pytest.raises(InputError) as err:
            read()
        one_line_about(err.value, path)


def test_the_command_line_refuses_a_bad_run_json_in_one_line(tmp_path, capsys):
    run = fake_run(tmp_path / "run")
    (run / "run.json").write_bytes(b"\x00\x01")
    for args in (["compare", str(run), str(run)], ["report", str(run), "--out", str(tmp_path / "report")],
                 ["merge", str(tmp_path / "merged"), str(run)]):
        assert main(args) == 2, args
        err = capsys.readouterr().err
        assert err.startswith(f"ocsuite: error: {run / 'run.json'}: not a readable JSON file") and err.count("\n") == 1, err
    assert not (tmp_path / "report").exists() and not (tmp_path / "merged").exists()


json_values = st.recursive(st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=8),
                           lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
                           max_leaves=12)
RUN_KEYS = st.sampled_from(sorted(readers.RUN_INFO_TYPES) + ["schema_version"])


@pytest.mark.slow
@settings(max_examples=150, deadline=None)
@given(changes=st.dictionaries(RUN_KEYS, json_values, max_size=4))
def test_any_run_json_is_read_or_refused_in_one_line(tmp_path_factory, changes):
    directory = tmp_path_factory.mktemp("run")
    doc = {"run_id": "x", "schema_version": SCHEMA_VERSION, **changes}
    (directory / "run.json").write_text(json.dumps(doc))
    try:
        info = readers.read_run_info(directory)
    except InputError as err:
        one_line_about(err, directory / "run.json")
    else:
        assert info == doc and info["schema_version"] == SCHEMA_VERSION


@settings(max_examples=150, deadline=None)
@given(field=st.sampled_from(sorted(readers.CASE_TYPES)), value=json_values)
def test_any_case_is_read_or_refused_in_one_line(tmp_path_factory, field, value):
    directory = tmp_path_factory.mktemp("run")
    doc = {"schema_version": SCHEMA_VERSION, "sources": {}, "cases": [{**case(0).to_dict(), field: value}]}
    (directory / "cases.json").write_text(json.dumps(doc))
    try:
        matrix = readers.read_matrix(directory)
    except InputError as err:
        one_line_about(err, directory / "cases.json")
    else:  # what was read is what the field's type allows
        assert getattr(matrix.cases[0], field) == value
        assert isinstance(value, readers.CASE_TYPES[field]) and not (isinstance(value, bool) and bool not in readers.CASE_TYPES[field])


# -- rows.jsonl: bad lines left out with one warning, the same for every reader ------------------

PLANNED = [case(k) for k in range(6)]
GOOD_LINES = [(json.dumps(row(c)) + "\n").encode() for c in PLANNED]
garbage = st.binary(max_size=60).filter(lambda b: b"\n" not in b and b"\r" not in b)


@settings(max_examples=200, deadline=None)
@given(lines=st.lists(st.one_of(st.integers(0, len(PLANNED) - 1), garbage), max_size=25), cut=st.booleans())
def test_bad_lines_of_rows_jsonl_are_left_out_and_counted(lines, cut):
    data = b"".join(GOOD_LINES[x] if isinstance(x, int) else x + b"\n" for x in lines)
    if cut and data:
        data = data[:-1]  # the last line without its line end, as a kill or a full disk leaves it
    expected, seen = [], set()
    for k, x in enumerate(lines):
        whole = not (cut and k == len(lines) - 1)
        if isinstance(x, int) and x not in seen and whole:
            expected.append(PLANNED[x].case_id)
            seen.add(x)
    with contextlib.ExitStack() as stack:
        directory = Path(stack.enter_context(tempfile.TemporaryDirectory()))
        (directory / "rows.jsonl").write_bytes(data)
        found = readers.read_row_lines(directory / "rows.jsonl", {c.case_id: c for c in PLANNED})
    assert [r["case_id"] for _, r in found if r is not None] == expected
    vanished = cut and lines[-1:] == [b""]  # a cut empty line is no line at all
    assert sum(r is None for _, r in found) == len(lines) - len(expected) - vanished


@pytest.mark.parametrize("changes", [{"solve_time_s": "fast"}, {"success": "yes"}, {"verified": 1}, {"repeat": "0"},
                                     {"status": "solved"}, {"case_id": 3}, {"instance": "another"}, {"iterations": True},
                                     {"objective": [1.0]}])
def test_a_row_of_the_wrong_types_is_a_bad_line_for_every_reader(tmp_path, capsys, changes):
    run = fake_run(tmp_path / "run", count=3)
    lines = (run / "rows.jsonl").read_text().splitlines(keepends=True)
    lines[1] = json.dumps(row(PLANNED[1], **changes)) + "\n"
    (run / "rows.jsonl").write_text("".join(lines))
    loaded = load_run(run)  # report and compare: no pandas error, one warning counting the line
    assert loaded.left_out == 1 and list(loaded.frame["instance"]) == ["i0", "i2"]
    err = capsys.readouterr().err
    assert err == (f"ocsuite: warning: {run / 'rows.jsonl'}: left out 1 bad line ({readers.BAD_LINES}); "
                   f"ocsuite run --resume {run} moves them to rows.quarantine.jsonl and runs their cases again\n")
    assert RunStore.open(run, "SHARD_DIR", repair=False).done_case_ids() == {PLANNED[0].case_id, PLANNED[2].case_id}
    store = RunStore.open(run)  # --resume: moved aside, the case runs again
    assert store.done_case_ids() == {PLANNED[0].case_id, PLANNED[2].case_id} and "moved 1 bad line" in store.warnings[0]
    assert (run / "rows.quarantine.jsonl").read_text() == lines[1]
    store.release()


def test_a_run_of_bad_lines_only_has_no_finished_case(tmp_path):
    run = fake_run(tmp_path / "run", count=2)
    (run / "rows.jsonl").write_bytes(b"\x00garbage\n{}\n")
    with pytest.raises(InputError, match="the run has no finished case yet"):
        load_run(run)


# -- results.parquet (the committed baseline's layout: no rows.jsonl) -------------------------------

def _parquet_of(frame: pd.DataFrame):
    def write(path: Path) -> bytes:
        frame.to_parquet(path, index=False)
        return path.read_bytes()
    return write


PARQUET = {
    "empty": lambda _p: b"",
    "cut in half": lambda p: p.read_bytes()[: len(p.read_bytes()) // 2],
    "cut by one byte": lambda p: p.read_bytes()[:-1],
    "random bytes": lambda _p: os.urandom(2000),
    "another table": lambda p: _parquet_of(pd.DataFrame({"a": [1, 2]}))(p),
    "success as text": lambda p: _parquet_of(pd.read_parquet(p).assign(success="yes"))(p),
    "times as text": lambda p: _parquet_of(pd.read_parquet(p).assign(solve_time_s="fast"))(p),
    "an unknown status": lambda p: _parquet_of(pd.read_parquet(p).assign(status="solved"))(p),
}


@pytest.mark.parametrize("name", sorted(PARQUET))
def test_a_bad_results_parquet_is_refused_in_one_line(tmp_path, name):
    run = fake_run(tmp_path / "run")
    (run / "rows.jsonl").unlink()
    path = run / "results.parquet"
    assert len(load_run(run).frame) == 4  # read from the table
    path.write_bytes(PARQUET[name](path))
    with pytest.raises(InputError) as err:
        load_run(run)
    one_line_about(err.value, path)


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_any_damage_to_results_parquet_is_read_or_refused_in_one_line(tmp_path_factory, data):
    run = tmp_path_factory.mktemp("run")
    rows_to_frame([row(c) for c in PLANNED]).to_parquet(run / "t.parquet", index=False)
    good = (run / "t.parquet").read_bytes()
    start = data.draw(st.integers(0, len(good) - 1))
    patch = data.draw(st.binary(min_size=1, max_size=32))
    (run / "t.parquet").write_bytes(good[:start] + patch + good[start + len(patch):])
    try:
        frame = readers.read_results_table(run / "t.parquet")
    except InputError as err:
        one_line_about(err, run / "t.parquet")
    else:
        assert set(readers.TABLE_COLUMNS) <= set(frame.columns)


# -- write failures: the first one stops the store, naming the file; the rows on disk stay whole -----

def raising(code: int):
    """A stand-in for a system call that fails with ``code``."""
    def fail(*_args, **_kwargs):
        raise OSError(code, os.strerror(code))
    return fail


def _failing_write(monkeypatch, store: RunStore, code: int, after: int, partial: bool = False):
    """Make the store's ``after``-th row write fail with ``code`` (``partial``: half of it reaches the file first)."""
    real = os.write
    count = {"rows": 0}

    def write(fd, data):
        if fd == store._fd:
            count["rows"] += 1
            if count["rows"] == after + 1 and partial:
                return real(fd, bytes(data)[: len(data) // 2])
            if count["rows"] > after:
                raise OSError(code, os.strerror(code))
        return real(fd, data)

    monkeypatch.setattr(os, "write", write)


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EACCES, errno.EIO])
@pytest.mark.parametrize("partial", [False, True])
def test_a_failed_row_write_stops_the_store_and_keeps_every_row_before_it(tmp_path, monkeypatch, code, partial):
    cases = [case(k) for k in range(5)]
    store = RunStore.create(tmp_path / "run", cases, {}, {"run_id": "x"})
    _failing_write(monkeypatch, store, code, after=2, partial=partial)
    store.append(row(cases[0]))
    store.append(row(cases[1]))
    with pytest.raises(WriteFailed) as failed:
        store.append(row(cases[2]))
    err = failed.value
    assert err.path == store.rows_path and err.errno == code and err.filename == str(store.rows_path)
    assert str(err) == f"{store.rows_path}: cannot be written ({os.strerror(code)})"
    with pytest.raises(WriteFailed) as again:  # no row after a failed one: the run must stop
        store.append(row(cases[3]))
    assert again.value is err
    store.close()  # no second error, no tables on a disk that fails
    assert store.record_completeness() is False
    monkeypatch.undo()
    assert not (store.dir / "results.parquet").exists() and not list(store.dir.glob("*.tmp"))
    # cut back to the last whole line
    assert store.rows_path.read_bytes() == b"".join((json.dumps(row(c)) + "\n").encode() for c in cases[:2])
    info = json.loads((store.dir / "run.json").read_text())
    assert info["complete"] is False and info["cases_planned"] == 5
    store.release()


def test_after_a_failed_write_every_failing_write_raises_the_first_failure(tmp_path, monkeypatch):
    """The way out of a run writes run.json again; on the full disk that fails too, and the error
    to report is still the one that stopped the run."""
    cases = [case(k) for k in range(2)]
    store = RunStore.create(tmp_path / "run", cases, {}, {"run_id": "x"})
    monkeypatch.setattr(os, "write", raising(errno.ENOSPC))
    with pytest.raises(WriteFailed) as first:
        store.append(row(cases[0]))
    for later in (lambda: store.update_run_info(complete=False), lambda: store.append(row(cases[1]))):
        with pytest.raises(WriteFailed) as again:
            later()
        assert again.value is first.value and again.value.path == store.rows_path
    store.close()
    assert store.record_completeness() is False
    store.release()


def test_a_partial_line_left_by_a_failed_write_is_left_out_then_quarantined(tmp_path, monkeypatch, capsys):
    cases = [case(k) for k in range(3)]
    store = RunStore.create(tmp_path / "run", cases, {}, {"run_id": "x"})
    _failing_write(monkeypatch, store, errno.ENOSPC, after=1, partial=True)
    monkeypatch.setattr(os, "ftruncate", raising(errno.EIO))
    store.append(row(cases[0]))
    with pytest.raises(WriteFailed):
        store.append(row(cases[1]))
    store.close()
    monkeypatch.undo()
    store.release()
    assert not store.rows_path.read_bytes().endswith(b"\n")  # the system kept half a line
    assert load_run(store.dir).left_out == 1 and "left out 1 bad line" in capsys.readouterr().err
    resumed = RunStore.open(store.dir)  # --resume moves it aside and goes on
    assert resumed.done_case_ids() == {cases[0].case_id}
    resumed.append(row(cases[1]))
    resumed.append(row(cases[2]))
    resumed.close()
    assert [r["case_id"] for r in pd.read_parquet(store.dir / "results.parquet").to_dict("records")] == [c.case_id for c in cases]
    resumed.release()


def test_a_failed_artifact_write_names_the_file_and_writes_no_row(tmp_path, monkeypatch):
    cases = [case(k) for k in range(2)]
    store = RunStore.create(tmp_path / "run", cases, {}, {"run_id": "x"})
    result = Row.for_case(cases[0])
    result.status, result.artifacts = "optimal", {"path": np.arange(5.0)}
    monkeypatch.setattr(np, "savez_compressed", raising(errno.ENOSPC))
    with pytest.raises(WriteFailed) as failed:
        store.append(result)
    assert failed.value.path == store.artifact_path(cases[0].case_id)
    assert store.rows_path.read_bytes() == b"" and not list((store.dir / "artifacts").iterdir())
    monkeypatch.undo()
    with pytest.raises(WriteFailed):
        store.append(row(cases[1]))
    store.release()


def test_an_artifacts_folder_that_cannot_be_made_is_named(tmp_path):
    cases = [case(0)]
    store = RunStore.create(tmp_path / "run", cases, {}, {"run_id": "x"})
    (store.dir / "artifacts").write_text("a file where the folder goes")
    result = Row.for_case(cases[0])
    result.artifacts = {"path": np.arange(3.0)}
    with pytest.raises(WriteFailed) as failed:
        store.append(result)
    assert failed.value.path == store.dir / "artifacts" and "File exists" in str(failed.value)
    store.release()


@pytest.mark.parametrize("table", ["to_parquet", "to_csv"])
def test_a_failed_table_write_names_the_table_and_leaves_no_temporary_file(tmp_path, monkeypatch, table):
    cases = [case(k) for k in range(2)]
    store = RunStore.create(tmp_path / "run", cases, {}, {"run_id": "x"})
    for c in cases:
        store.append(row(c))
    real = getattr(pd.DataFrame, table)

    def failing(self, path, *args, **kwargs):
        real(self, path, *args, **kwargs)  # written, then the disk fills as it closes
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(pd.DataFrame, table, failing)
    with pytest.raises(WriteFailed) as failed:
        store.close()
    name = "results.parquet" if table == "to_parquet" else "results.csv"
    assert failed.value.path == store.dir / name and store.failed is failed.value
    assert not (store.dir / name).exists() and not list(store.dir.glob("*.tmp"))
    assert len(RunStore.open(store.dir, "x", repair=False).done_case_ids()) == 2  # the record is whole
    store.release()


def test_a_failed_run_json_write_keeps_the_old_one(tmp_path, monkeypatch):
    store = RunStore.create(tmp_path / "run", [case(0)], {}, {"run_id": "x"})
    before = (store.dir / "run.json").read_bytes()
    real = os.replace
    monkeypatch.setattr(os, "replace", lambda a, b: raising(errno.EACCES)() if str(b).endswith("run.json") else real(a, b))
    with pytest.raises(WriteFailed) as failed:
        store.update_run_info(complete=True)
    assert str(failed.value) == f"{store.dir / 'run.json'}: cannot be written (Permission denied)"
    assert (store.dir / "run.json").read_bytes() == before and not list(store.dir.glob("*.tmp"))
    store.release()


def test_a_failed_cases_json_write_leaves_nothing_but_the_lock(tmp_path, monkeypatch):
    real = os.write
    monkeypatch.setattr(os, "write", lambda fd, data: raising(errno.ENOSPC)() if b'"cases": [' in bytes(data) else real(fd, data))
    with pytest.raises(WriteFailed) as failed:
        RunStore.create(tmp_path / "run", [case(0)], {}, {"run_id": "x"})
    assert failed.value.path == tmp_path / "run" / "cases.json"
    monkeypatch.undo()
    from ocsuite.benchmarks.running import lock

    lock.release(tmp_path / "run")
    assert list((tmp_path / "run").iterdir()) == []


def test_compare_out_that_cannot_be_written_is_one_line(tmp_path, monkeypatch, capsys):
    run = fake_run(tmp_path / "run")
    real = os.write
    monkeypatch.setattr(os, "write", lambda fd, data: raising(errno.ENOSPC)()
                        if bytes(data).startswith(b"# Comparison: ") else real(fd, data))
    assert main(["compare", str(run), str(run), "--out", str(tmp_path / "compare.md")]) == 2
    err = capsys.readouterr().err
    assert err == f"ocsuite: error: {tmp_path / 'compare.md'}: cannot be read or written (No space left on device)\n"
    assert not (tmp_path / "compare.md").exists() and not list(tmp_path.glob("*.tmp"))


TMPFS_SCRIPT = textwrap.dedent("""
    import json, sys
    from pathlib import Path
    from tests.test_readers import case, row
    from ocsuite.benchmarks.running.store import RunStore, WriteFailed

    cases = [case(k) for k in range(200)]
    store = RunStore.create(Path(sys.argv[1]), cases, {}, {"run_id": "x"})
    done = 0
    try:
        for c in cases:
            store.append(row(c, message="x" * 1500))
            done += 1
    except WriteFailed as err:
        failed = {"path": str(err.path), "errno": err.errno, "text": str(err)}
    store.close()
    store.record_completeness()
    print(json.dumps({"done": done, "failed": failed}))
""")


@pytest.mark.slow
def test_a_full_tmpfs_stops_the_store_at_its_first_failed_write(tmp_path):
    """A real full disk: a 256 KiB tmpfs in a mount namespace of its own (skipped where none can be made)."""
    if shutil.which("unshare") is None:
        pytest.skip("no unshare here")
    mount = tmp_path / "disk"
    mount.mkdir()
    command = (f"mount -t tmpfs -o size=256k tmpfs {mount} || exit 77; "
               f"{sys.executable} -c \"$0\" {mount / 'run'} && cat {mount / 'run' / 'rows.jsonl'} > {tmp_path / 'rows.jsonl'}")
    proc = subprocess.run(["unshare", "-rm", "sh", "-c", command, TMPFS_SCRIPT], cwd=REPO, capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(REPO)}, timeout=120)
    if proc.returncode == 77 or "unshare" in proc.stderr and proc.returncode != 0:
        pytest.skip(f"no tmpfs can be mounted here: {proc.stderr.strip()[:200]}")
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout.splitlines()[0])
    rows_path = mount / "run" / "rows.jsonl"
    assert 10 < result["done"] < 200
    assert result["failed"] == {"path": str(rows_path), "errno": errno.ENOSPC,
                                "text": f"{rows_path}: cannot be written (No space left on device)"}
    lines = (tmp_path / "rows.jsonl").read_bytes().splitlines(keepends=True)
    assert len(lines) == result["done"] and all(readers.row_of_line(line, None) for line in lines)


def test_the_plan_fingerprint_is_of_the_cases_not_their_order():
    cases = [case(k) for k in range(5)]
    assert plan_fingerprint(cases) == plan_fingerprint(cases[::-1]) == plan_fingerprint(cases[3:] + cases[:3])
    assert plan_fingerprint(cases) != plan_fingerprint(cases[:4])
    assert plan_fingerprint(cases) != plan_fingerprint(cases[:4] + [Case(**{**cases[4].to_dict(), "timeout_s": 5.0})])
    assert plan_fingerprint(cases) == plan_fingerprint([Case(**{**c.to_dict(), "run_id": "r2", "workers": 8}) for c in cases])


def test_readers_warn_once_per_message(capsys):
    readers.warn("a.jsonl: left out 1 bad line")
    readers.warn("a.jsonl: left out 1 bad line")
    readers.warn("b\nc")
    assert capsys.readouterr().err == "ocsuite: warning: a.jsonl: left out 1 bad line\nocsuite: warning: b\\nc\n"


def test_the_history_reader_keeps_what_a_user_would(tmp_path):
    """Rows cut short or holding text where numbers belong are left out; the others keep their types."""
    header = ",".join(readers.HISTORY_COLUMNS)
    good = "r1,2026-01-01T00:00:00+00:00,0123456789,False,nightly,inverse_accommodation,default,osqp,4,1.0,0.0,0.002"
    path = tmp_path / "history.csv"
    path.write_text("\n".join([header, good, good.replace("r1", "r2").replace(",4,", ",four,"),
                               good.replace("r1", "r3")[:60], good.replace("r1", "r4"), good.replace("r1", "r5")[:-3]]))
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr):
        read = readers.read_history_file(path)
    assert list(read.frame["run_id"]) == ["r1", "r4"] and len(read.bad) == 3
    assert read.frame["git_commit"].tolist() == ["0123456789"] * 2 and read.frame["rows"].dtype.kind == "i"
    assert stderr.getvalue() == f"ocsuite: warning: {path}: left out 3 bad rows (cut short, or not a number where one belongs); every other row is kept\n"
