"""One writer per run directory, resume keeps every valid row, interrupts keep every row."""

import json
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from ocsuite.benchmarks.running import lock
from ocsuite.errors import InputError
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


@pytest.mark.slow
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
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from ocsuite.benchmarks.running import lock; "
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


@pytest.mark.slow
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


@pytest.mark.slow
def test_an_interrupted_run_keeps_its_rows_and_says_how_to_finish(tmp_path):
    out = tmp_path / "run"
    command = interrupt(start(*SLOW, "--out", str(out)), out, 2, signal.SIGINT, 130)
    command = interrupt(start(*command), out, 4, signal.SIGTERM, 143)  # the resumed run, interrupted in turn
    finish = run_cli(*command, plugins=PLUGINS)
    assert finish.returncode == 0, finish.stderr
    ids = case_ids(out)
    assert len(ids) == len(set(ids)) == 10 and set(ids) == planned(out)
    assert json.loads((out / "run.json").read_text())["complete"] is True



# -- a run directory owns only what it created -------------------------------------------------

def snapshot(directory) -> dict:
    return {str(p.relative_to(directory)): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()}


def notes_folder(tmp_path):
    notes = tmp_path / "notes"
    notes.mkdir()
    for name, text in (("notes.md", "my notes\n"), ("report.md", "# my own report\n"), ("results.csv", "a,b\n1,2\n")):
        (notes / name).write_text(text)
    return notes


def test_run_out_on_a_folder_of_notes_is_refused_and_the_notes_untouched(tmp_path, capsys):
    from ocsuite.benchmarks.cli import main

    notes = notes_folder(tmp_path)
    before = snapshot(notes)
    code = main(["run", "--problem-file", str(BUNDLED), "--instance", "centre-max-stiffness-full", "--backend", "casadi-ipopt",
                 "--smoother", "none", "--out", str(notes)])
    assert code == 2
    assert capsys.readouterr().err == (f"ocsuite: error: --out: {notes} is not empty (it holds 'notes.md' and 2 more); "
                                       "expected a missing or empty directory (ocsuite writes a run only where nothing else is)\n")
    assert snapshot(notes) == before


def test_a_new_run_takes_a_missing_or_empty_directory_only(tmp_path):
    from ocsuite.benchmarks.running.store import RunStore

    RunStore.check_new(tmp_path / "missing" / "deeper")
    (tmp_path / "empty").mkdir()
    RunStore.check_new(tmp_path / "empty")
    (tmp_path / "stale").mkdir()
    (tmp_path / "stale" / "run.lock").write_text("{}\n")  # left by a writer killed before it wrote anything
    RunStore.check_new(tmp_path / "stale")
    (tmp_path / "hidden").mkdir()
    (tmp_path / "hidden" / ".keep").write_text("")
    with pytest.raises(InputError, match=r"^OUT: .*/hidden is not empty \(it holds '\.keep'\)"):
        RunStore.check_new(tmp_path / "hidden", "OUT")
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    with pytest.raises(InputError, match=r"^--out: .*/loop: a symlink loop; expected a directory$"):
        RunStore.check_new(tmp_path / "loop")


def test_merge_out_is_a_new_directory(tmp_path):
    from ocsuite.benchmarks.running.store import merge_runs
    from tests.test_readers import fake_run

    run = fake_run(tmp_path / "run")
    notes = notes_folder(tmp_path)
    before = snapshot(notes)
    with pytest.raises(InputError, match=r"^OUT: .*/notes is not empty"):
        merge_runs(notes, [run])
    with pytest.raises(InputError, match=r"^OUT: .*/run already holds a run \(expected a new directory\)$"):
        merge_runs(run, [run])
    assert snapshot(notes) == before


def test_report_out_refuses_a_folder_it_did_not_write_and_rewrites_its_own(tmp_path, capsys):
    from ocsuite.benchmarks.cli import main
    from ocsuite.benchmarks.running.store import REPORT_MARKER, check_report_dir
    from tests.test_readers import fake_run

    run = fake_run(tmp_path / "run")
    notes = notes_folder(tmp_path)
    before = snapshot(notes)
    assert main(["report", str(run), "--out", str(notes)]) == 2
    err = capsys.readouterr().err
    assert err == (f"ocsuite: error: --out: {notes} holds files ocsuite did not write ('notes.md' and 2 more); expected a "
                   f"missing or empty directory, a run directory, or one an ocsuite report was written to (it holds {REPORT_MARKER})\n")
    assert snapshot(notes) == before
    # a new directory: the report marks it as its own, listing what it wrote; a second report rewrites it
    out = tmp_path / "report"
    assert main(["report", str(run), "--out", str(out)]) == 0
    listed = (out / REPORT_MARKER).read_text().splitlines()
    assert listed[0] == "file" and {"report.md", "report.html", "tables/environment.csv"} <= set(listed[1:])
    assert sorted(listed[1:]) == listed[1:] and set(listed[1:]) == set(snapshot(out)) - {REPORT_MARKER}
    (out / "mine.txt").write_text("a file of the user's beside the report\n")
    first = snapshot(out)
    assert main(["report", str(run), "--out", str(out)]) == 0
    assert snapshot(out) == first  # the same bytes, and the user's file left alone
    assert main(["report", str(run)]) == 0 and (run / REPORT_MARKER).is_file()  # into the run directory: the run's own
    capsys.readouterr()
    # from before the marker: a report.md of ours (its title) with its tables, as the committed results/ hold
    legacy = tmp_path / "legacy"
    (legacy / "tables").mkdir(parents=True)
    (legacy / "report.md").write_text("# Run 20261214T233110Z-4131d6: suite nightly\n\ntext\n")
    (legacy / "tables" / "environment.csv").write_text("key,value\n")
    check_report_dir(legacy)
    check_report_dir(REPO / "results")
    (legacy / "tables" / "environment.csv").unlink()
    with pytest.raises(InputError, match="holds files ocsuite did not write"):
        check_report_dir(legacy)
    # a results store before its first report: run directories and their history table only
    store = tmp_path / "results"
    shutil.copytree(run, store / "baseline")
    (store / "history.csv").write_text("run_id,started_utc,git_commit,git_dirty,suite,problem,settings,backend,rows,"
                                       "success_rate,false_success_rate,shifted_geomean_s\n")
    check_report_dir(store)
    (store / "notes.md").write_text("mine\n")
    with pytest.raises(InputError, match=r"holds files ocsuite did not write \('notes.md'\)"):
        check_report_dir(store)
    (store / "notes.md").unlink()
    (store / "history.csv").write_text("my own history, not a table of runs\n")
    with pytest.raises(InputError, match=r"holds files ocsuite did not write \('history.csv'\)"):
        check_report_dir(store)


# -- shards know the whole plan ------------------------------------------------------------------

def shards(tmp_path, count: int = 2, size: int = 3, **info) -> list:
    """The run directories of the ``count`` slices of a plan of ``count * size`` cases, with the
    keys run.json of a shard holds (``shard``, ``plan_hash``, ``plan_cases``); ``info`` overrides them."""
    from ocsuite.benchmarks.running.records import plan_fingerprint
    from tests.test_readers import case, fake_run

    full = [case(k) for k in range(count * size)]
    made = []
    for k in range(1, count + 1):
        keys = {"shard": f"{k}/{count}", "plan_hash": plan_fingerprint(full), "plan_cases": len(full), "history": True}
        keys.update({key: value(k) if callable(value) else value for key, value in info.items()})
        made.append(fake_run(tmp_path / f"s{k}", cases=full[(k - 1) * size:k * size], info=keys))
    return made


def test_merge_names_a_missing_shard_and_counts_the_whole_plan(tmp_path, capsys):
    from ocsuite.benchmarks.cli import main

    s1, s2 = shards(tmp_path)
    assert main(["merge", str(tmp_path / "m"), str(s1)]) == 2
    assert capsys.readouterr().err == ("ocsuite: error: shard 2/2 missing: 1 of the 2 shards of the plan of 6 cases given; "
                                       "pass every shard's run directory, or merge with --allow-incomplete\n")
    assert not (tmp_path / "m").exists()
    assert main(["merge", str(tmp_path / "m"), str(s1), "--allow-incomplete"]) == 3  # incomplete: never 0
    assert capsys.readouterr().out.startswith(f"{tmp_path / 'm'}: 3 of 6 cases from 1 shard (incomplete; shard 2/2 missing); report ")
    info = json.loads((tmp_path / "m" / "run.json").read_text())
    assert (info["complete"], info["cases_done"], info["cases_planned"], info["shards_missing"]) == (False, 3, 6, ["2/2"])
    assert info["shard"] == "merged" and info["history"] is False
    from ocsuite.benchmarks.running.store import RunStore

    resumed = RunStore.open(tmp_path / "m")  # a resume of the merge cannot complete it: a shard is missing
    assert resumed.record_completeness() is False
    resumed.release()
    assert main(["merge", str(tmp_path / "whole"), str(s2), str(s1)]) == 0
    assert "6 of 6 cases from 2 shards (complete)" in capsys.readouterr().out
    info = json.loads((tmp_path / "whole" / "run.json").read_text())
    assert (info["complete"], info["cases_planned"], info["shard"], info["shards_missing"]) == (True, 6, None, [])
    assert [m["shard"] for m in info["merged_from"]] == ["2/2", "1/2"]
    assert all(m["git_commit"] == "c" * 40 for m in info["merged_from"])


@pytest.mark.parametrize("edit, message", [
    ({"git_commit": lambda k: f"{k}" * 40}, "different commits (git_commit '222222222222', the first shard's '111111111111')"),
    ({"plan_hash": lambda k: f"plan{k}"}, "different plans (plan_hash 'plan2', the first shard's 'plan1')"),
    ({"suite_hash": lambda k: f"h{k}"}, "different suite files (suite_hash 'h2'"),
    ({"shard": lambda k: f"{k}/{k + 1}"}, "the shards slice the plan into different counts (2, 3)"),
    ({"shard": lambda k: None if k == 2 else "1/2"}, "not a shard (no --shard K/N) while the others are"),
])
def test_merge_refuses_shards_of_different_plans_or_commits(tmp_path, edit, message):
    from ocsuite.benchmarks.running.store import merge_runs

    made = shards(tmp_path, **edit)
    for allow in (False, True):
        with pytest.raises(InputError) as err:
            merge_runs(tmp_path / "m", made, allow_incomplete=allow)
        assert message in str(err.value) and "\n" not in str(err.value)
    assert not (tmp_path / "m").exists()


def test_merge_reads_run_json_as_every_command_does(tmp_path):
    from ocsuite.benchmarks.running.store import merge_runs

    s1, s2 = shards(tmp_path)
    info = json.loads((s2 / "run.json").read_text())
    info.pop("schema_version")
    (s2 / "run.json").write_text(json.dumps(info))
    with pytest.raises(InputError, match=r"run.json: a run directory of schema version 1; this ocsuite reads schema version 2 only"):
        merge_runs(tmp_path / "m", [s1, s2], allow_incomplete=True)


def test_shards_without_the_plan_keys_still_name_the_missing_one(tmp_path):
    """Shards written before run.json held the plan's hash and size: the slices are known by K/N."""
    from ocsuite.benchmarks.running.store import merge_runs

    s1, s2, s3 = shards(tmp_path, count=3, plan_hash=None, plan_cases=None)
    with pytest.raises(InputError, match=r"^shard 2/3 missing: 2 of the 3 shards of the plan given"):
        merge_runs(tmp_path / "m", [s1, s3])
    merged = merge_runs(tmp_path / "m", [s1, s3], allow_incomplete=True)
    info = merged.run_info()
    assert (info["complete"], info["cases_done"], info["cases_planned"], info["shards_missing"]) == (False, 6, 6, ["2/3"])


def test_merge_refuses_shards_whose_cases_are_not_the_plan(tmp_path):
    from ocsuite.benchmarks.running.store import merge_runs

    s1, s2 = shards(tmp_path)
    matrix = json.loads((s2 / "cases.json").read_text())
    matrix["cases"] = matrix["cases"][:-1]  # a case lost from a shard's matrix
    (s2 / "cases.json").write_text(json.dumps(matrix))
    with pytest.raises(InputError, match="the shards' cases together are not the plan they record"):
        merge_runs(tmp_path / "m", [s1, s2])


def test_runs_that_are_not_shards_merge_as_parts_and_keep_each_commit(tmp_path):
    from ocsuite.benchmarks.running.store import merge_runs
    from tests.test_readers import case, fake_run

    parts = [fake_run(tmp_path / f"p{k}", cases=[case(2 * k), case(2 * k + 1)], info={"git_commit": f"{k}" * 40})
             for k in (1, 2)]
    info = merge_runs(tmp_path / "m", parts).run_info()
    assert (info["complete"], info["shard"], info["cases_done"], info["cases_planned"]) == (False, "merged", 4, 4)
    assert [m["git_commit"] for m in info["merged_from"]] == ["1" * 40, "2" * 40]
