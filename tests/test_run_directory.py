"""One writer per run directory, resume keeps every valid row, interrupts keep every row."""

import json
import os
import re
import shlex
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from ocsuite.benchmarks import lock
from ocsuite.problems.errors import InputError
from tests.conftest import BUNDLED, REPO, run_cli

PLUGINS = "tests.plugin_backends"
# ten cases of a quarter of a second each (test-slow is casadi-ipopt, 0.25 s late)
SLOW = ["run", "--problem-file", str(BUNDLED), "--instance", "grid-max-stiffness/*y=-*", "--backend", "test-slow",
        "--smoother", "none"]
ENV = {**os.environ, "PYTHONPATH": str(REPO), "OCSUITE_PLUGINS": PLUGINS}


def start(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "ocsuite", *args], cwd=REPO, env=ENV, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for_rows(directory, count: int, proc: subprocess.Popen) -> list[str]:
    path = directory / "rows.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        lines = path.read_text().splitlines(keepends=True) if path.exists() else []
        if len(lines) >= count:
            return lines
        time.sleep(0.02)
    raise AssertionError(f"no {count} rows in {path}: {proc.communicate()}")


def case_ids(directory) -> list[str]:
    return [json.loads(line)["case_id"] for line in (directory / "rows.jsonl").read_text().splitlines()]


def planned(directory) -> set[str]:
    return {c["case_id"] for c in json.loads((directory / "cases.json").read_text())["cases"]}


def test_a_second_writer_is_refused_in_one_line_naming_the_first(tmp_path):
    out = tmp_path / "run"
    first = start(*SLOW, "--out", str(out))
    wait_for_rows(out, 1, first)
    others = [start("run", "--resume", str(out)), start(*SLOW, "--out", str(out)),
              start("merge", str(out), str(tmp_path / "elsewhere"))]
    for other in others:
        _, err = other.communicate(timeout=60)
        assert other.returncode == 2, err
        assert len(err.splitlines()) == 1 and "Traceback" not in err, err
        assert err.startswith(f"ocsuite: error: run directory {out} is being written by process {first.pid} (ocsuite run ")
        assert err.rstrip().endswith("wait for it or stop it")
    assert first.poll() is None, "the first run ended before the second writers were refused"
    _, err = first.communicate(timeout=120)
    assert first.returncode == 0, err
    ids = case_ids(out)
    assert len(ids) == len(set(ids)) == 10 and set(ids) == planned(out)
    assert "resumed" not in json.loads((out / "run.json").read_text())
    assert not (out / "run.lock").exists() and not (tmp_path / "elsewhere").exists()


def test_a_lock_left_by_a_killed_process_is_taken_over(tmp_path):
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from ocsuite.benchmarks import lock; "
                               "lock.hold(sys.argv[1]); print('held', flush=True); time.sleep(60)", str(tmp_path)],
                              cwd=REPO, env=ENV, stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline() == "held\n"
    with pytest.raises(InputError, match=f"being written by process {holder.pid} "):
        lock.check_free(tmp_path)
    holder.kill()
    holder.wait()
    lock.check_free(tmp_path)
    lock.hold(tmp_path)
    assert json.loads((tmp_path / "run.lock").read_text())["pid"] == os.getpid()
    lock.release(tmp_path)
    assert not (tmp_path / "run.lock").exists()


def test_resume_keeps_every_valid_row_and_quarantines_the_bad_lines(tmp_path):
    out = tmp_path / "run"
    args = ["run", "--problem-file", str(BUNDLED), "--instance", "grid-max-stiffness/*y=-*", "--backend",
            "casadi-ipopt", "--smoother", "none", "--out", str(out)]
    assert run_cli(*args).returncode == 0
    lines = (out / "rows.jsonl").read_text().splitlines(keepends=True)
    assert len(lines) == 10
    foreign, other_backend = json.loads(lines[8]), json.loads(lines[9])
    foreign["case_id"] = "no|such|case"
    other_backend["backend"] = "casadi-sqpmethod"
    bad = [lines[2][:50] + "\n",                      # cut mid-JSON, the newline kept
           lines[0],                                  # a second row of a case
           json.dumps(foreign) + "\n",                # a case not in cases.json
           json.dumps(other_backend) + "\n",          # not a row of its case
           "not json\n",
           lines[5][:30]]                             # the last line, cut by a kill
    kept = lines[:2] + lines[3:5] + lines[7:]         # the rows of cases 5 and 6 are gone
    (out / "rows.jsonl").write_text("".join(kept[:2] + bad[:1] + kept[2:] + bad[1:]))
    (out / "run.lock").write_text(json.dumps({"pid": 999999999, "host": "x", "command": "ocsuite run"}) + "\n")

    proc = run_cli("run", "--resume", str(out))
    assert proc.returncode == 0, proc.stderr
    warning = f"moved 6 bad lines (not a row of a planned case, cut off, or a second row of one case) to {out}/rows.quarantine.jsonl"
    assert warning in proc.stderr and warning in (out / "run.log").read_text()
    assert "3 cases (optimal 3)" in proc.stdout
    after = (out / "rows.jsonl").read_text().splitlines(keepends=True)
    assert after[:len(kept)] == kept  # every valid row kept as it was
    rerun = {json.loads(line)["case_id"] for line in after[len(kept):]}
    assert rerun == {json.loads(lines[i])["case_id"] for i in (2, 5, 6)}
    ids = case_ids(out)
    assert len(ids) == len(set(ids)) == 10 and set(ids) == planned(out)
    assert (out / "rows.quarantine.jsonl").read_text() == "".join(bad) + "\n"
    assert sorted(pd.read_parquet(out / "results.parquet")["case_id"]) == sorted(ids)


def interrupt(proc: subprocess.Popen, out, after_rows: int, signum: int, code: int, executor: list[str] = ()) -> list[str]:
    """Signal ``proc`` once rows.jsonl holds ``after_rows`` rows; check what it kept; return its command to finish."""
    before = wait_for_rows(out, after_rows, proc)
    if signum == signal.SIGINT:
        os.killpg(proc.pid, signum)  # as a Ctrl-C: to the whole process group, workers included
    else:
        proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    rows = (out / "rows.jsonl").read_text().splitlines(keepends=True)
    assert rows[:len(before)] == before and len(rows) < 10
    assert all(json.loads(row)["status"] == "optimal" for row in rows)  # a case in flight is no row
    for table in (pd.read_parquet(out / "results.parquet"), pd.read_csv(out / "results.csv")):  # written on the way out
        assert list(table["case_id"]) == case_ids(out)
    info = json.loads((out / "run.json").read_text())
    assert (info["complete"], info["cases_done"], info["cases_planned"]) == (False, len(rows), 10)
    match = re.fullmatch(rf"ocsuite: interrupted after {len(rows)} of 10 cases; finish with: (ocsuite run .+)\n", err)
    assert match, err
    command = shlex.split(match.group(1))
    assert command == ["ocsuite", "run", "--resume", str(out), *executor]
    return command[1:]


def test_an_interrupted_run_keeps_its_rows_and_says_how_to_finish(tmp_path):
    out = tmp_path / "run"
    command = interrupt(start(*SLOW, "--out", str(out)), out, 2, signal.SIGINT, 130)
    command = interrupt(start(*command), out, 4, signal.SIGTERM, 143)  # the resumed run, interrupted in turn
    finish = run_cli(*command, plugins=PLUGINS)
    assert finish.returncode == 0, finish.stderr
    ids = case_ids(out)
    assert len(ids) == len(set(ids)) == 10 and set(ids) == planned(out)
    assert json.loads((out / "run.json").read_text())["complete"] is True

