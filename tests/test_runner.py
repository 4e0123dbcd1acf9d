"""Crash isolation, hard timeouts, kill and resume, the stored run."""

import pytest
import dataclasses
import json
import os
import signal
import subprocess
import sys
import time

import pandas as pd

from ocsuite.benchmarks.running.records import Case
from ocsuite.benchmarks.running.runner import run_local
from ocsuite.benchmarks.running.store import Instances, RunStore
from ocsuite.benchmarks.running.suite import case_id
from ocsuite.problems.instances import bundled_file, load_instance_file
from ocsuite.backend import STATUSES
from tests import plugin_backends
from tests.conftest import BUNDLED, REPO, run_cli

pytestmark = pytest.mark.slow  # subprocess runs of whole suites or many cases: the full tier only

PLUGINS = "tests.plugin_backends"


def read_rows(directory):
    return [json.loads(line) for line in (directory / "rows.jsonl").read_text().splitlines()]


def test_segfault_and_hang_cost_one_row_each(tmp_path):
    out = tmp_path / "run"
    proc = run_cli("run", "--problem-file", str(BUNDLED), "--instance", "centre-max-stiffness-*",
                   "--backend", "test-segfault,test-hang,test-missing,casadi-ipopt", "--smoother", "none",
                   "--timeout", "3", "--out", str(out), plugins=PLUGINS)
    assert proc.returncode == 0, proc.stderr
    frame = pd.read_parquet(out / "results.parquet")
    assert len(frame) == 8
    by_backend = frame.groupby("backend")["status"].agg(set).to_dict()
    assert by_backend == {"test-segfault": {"crashed"}, "test-hang": {"timeout"},
                          "test-missing": {"unavailable"}, "casadi-ipopt": {"optimal"}}
    assert frame.loc[frame.backend == "casadi-ipopt", "success"].all()
    assert not frame.loc[frame.backend != "casadi-ipopt", "success"].any()
    assert frame["message"][frame.status == "crashed"].str.contains("exit code -11").all()
    assert set(pd.read_csv(out / "results.csv")["status"]) == {"crashed", "timeout", "unavailable", "optimal"}


def test_a_run_whose_every_row_crashed_still_writes_its_tables_and_report(tmp_path):
    out = tmp_path / "run"
    proc = run_cli("run", "--problem-file", str(BUNDLED), "--instance", "centre-isotropic-tension-only",
                   "--backend", "test-segfault", "--smoother", "none", "--out", str(out), plugins=PLUGINS)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    frame = pd.read_parquet(out / "results.parquet")
    assert set(frame["status"]) == {"crashed"} and frame["solve_time_s"].dtype == float
    assert "test-segfault" in (out / "report.md").read_text()


def test_killed_run_resumes_with_every_case_once(tmp_path):
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": str(REPO), "OCSUITE_PLUGINS": PLUGINS}
    args = [sys.executable, "-m", "ocsuite", "run", "--problem-file", str(BUNDLED),
            "--instance", "grid-max-stiffness/*", "--backend", "test-slow", "--smoother", "none",
            "--out", str(out)]
    proc = subprocess.Popen(args, cwd=REPO, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    rows_path = out / "rows.jsonl"
    while time.monotonic() < deadline:
        if rows_path.exists() and rows_path.read_text().count("\n") >= 4:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = read_rows(out)
    assert 4 <= len(before) < 25
    # rows.jsonl is the record while the run goes: the tables are written when it ends
    assert not (out / "results.parquet").exists() and not (out / "results.csv").exists()

    resumed = run_cli("run", "--resume", str(out), plugins=PLUGINS)
    assert resumed.returncode == 0, resumed.stderr
    rows = read_rows(out)
    ids = [r["case_id"] for r in rows]
    assert len(ids) == 25 and len(set(ids)) == 25
    assert {r["case_id"] for r in before} <= set(ids)
    frame = pd.read_parquet(out / "results.parquet")
    assert sorted(frame["case_id"]) == sorted(ids)
    assert frame["status"].isin(STATUSES).all()
    info = json.loads((out / "run.json").read_text())
    assert len(info["resumed"]) == 1

    again = run_cli("run", "--resume", str(out), plugins=PLUGINS)
    assert again.returncode == 0 and "nothing left to run" in again.stdout
    assert len(read_rows(out)) == 25


def _case(case_id: str) -> Case:
    return Case(case_id=case_id, suite="s", problem="stiffness_shaping", instance=case_id, source="f.toml",
                formulation="eq10", backend="casadi-ipopt", settings="default", smoother="none", repeat=0,
                seed=0, timeout_s=10.0, formulation_version="v")


def test_store_drops_a_line_cut_off_by_a_kill(tmp_path):
    store = RunStore.create(tmp_path / "run", [_case("a"), _case("b")], {}, {"run_id": "x"})
    store.append({"case_id": "a", "status": "optimal", "verified": True, "success": True})
    store.close()
    with open(store.rows_path, "a") as fh:
        fh.write('{"case_id": "b", "sta')
    reopened = RunStore.open(tmp_path / "run")
    assert reopened.done_case_ids() == {"a"}
    assert store.rows_path.read_text().endswith("}\n")


def test_existing_run_directory_is_not_overwritten(tmp_path):
    RunStore.create(tmp_path / "run", [_case("a")], {}, {"run_id": "x"}).release()  # as a finished run
    proc = run_cli("run", "--instance", "centre-max-stiffness-full", "--backend", "casadi-ipopt",
                   "--out", str(tmp_path / "run"))
    assert proc.returncode == 2 and "already holds a run" in proc.stderr


def test_run_json_records_the_environment(tmp_path):
    out = tmp_path / "run"
    proc = run_cli("run", "--instance", "centre-max-stiffness-full", "--backend", "casadi-sqpmethod",
                   "--smoother", "none", "--repeats", "3", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    info = json.loads((out / "run.json").read_text())
    for key in ("run_id", "command", "git_commit", "git_dirty", "suite_hash", "python", "os",
                "cpu_model", "cores", "threads", "packages"):
        assert key in info
    assert info["threads"]["OMP_NUM_THREADS"] == "1"
    assert info["packages"]["casadi"]
    frame = pd.read_parquet(out / "results.parquet")
    assert list(frame["repeat"]) == [0, 1, 2]
    # one build, then repeats reuse it; the backend's own timer sits beside the wall clock
    assert frame["build_time_s"].iloc[0] > 0 and (frame["build_time_s"].iloc[1:] == 0).all()
    assert frame["backend_solve_time_s"].notna().all()
    assert (out / "run.log").read_text().count("optimal") == 3


def test_shards_merge_into_the_unsharded_run(tmp_path):
    """Shards hold whole solver groups: the merge has the full run's rows, builds and
    answers, even for qpOASES, which hot-starts from one solve to the next."""
    args = ["run", "--suite", "smoke", "--problem", "stiffness_shaping",
            "--backend", "casadi-sqpmethod,casadi-ipopt", "--smoother", "none", "--no-report"]
    whole = run_cli(*args, "--out", str(tmp_path / "whole"))
    first = run_cli(*args, "--shard", "1/2", "--out", str(tmp_path / "s1"))
    second = run_cli(*args, "--shard", "2/2", "--out", str(tmp_path / "s2"))
    assert whole.returncode == first.returncode == second.returncode == 0, first.stderr
    merged = run_cli("merge", str(tmp_path / "merged"), str(tmp_path / "s1"), str(tmp_path / "s2"))
    assert merged.returncode == 0, merged.stderr
    assert "(complete)" in merged.stdout
    a = pd.read_parquet(tmp_path / "whole" / "results.parquet").set_index("case_id")
    b = pd.read_parquet(tmp_path / "merged" / "results.parquet").set_index("case_id")
    s1 = pd.read_parquet(tmp_path / "s1" / "results.parquet")
    s2 = pd.read_parquet(tmp_path / "s2" / "results.parquet")
    assert len(s1) and len(s2) and not set(s1["case_id"]) & set(s2["case_id"])
    groups = ["problem", "instance", "formulation", "backend", "settings"]
    assert not set(map(tuple, s1[groups[:1] + groups[2:]].values)) & set(map(tuple, s2[groups[:1] + groups[2:]].values))
    assert sorted(a.index) == sorted(b.index)
    assert (a.loc[b.index, "status"] == b["status"]).all()
    assert (a.loc[b.index, "backend_status"] == b["backend_status"]).all()
    assert ((a.loc[b.index, "objective"] == b["objective"]) | (a.loc[b.index, "objective"].isna() & b["objective"].isna())).all()
    assert (a["build_time_s"] > 0).sum() == (b["build_time_s"] > 0).sum()
    info = json.loads((tmp_path / "merged" / "run.json").read_text())
    assert info["complete"] and info["cases_done"] == info["cases_planned"] == len(a)
    again = run_cli("merge", str(tmp_path / "twice"), str(tmp_path / "s1"), str(tmp_path / "s1"))
    assert again.returncode == 2 and "also in another shard" in again.stderr
    bad = run_cli(*args, "--shard", "3/2", "--out", str(tmp_path / "bad"))
    assert bad.returncode == 2 and "--shard" in bad.stderr


def test_merge_refuses_an_unfinished_shard(tmp_path):
    args = ["run", "--problem-file", str(BUNDLED), "--instance", "grid-max-stiffness/x=0*",
            "--backend", "casadi-ipopt,casadi-sqpmethod", "--smoother", "none", "--no-report"]
    for k in (1, 2):
        assert run_cli(*args, "--shard", f"{k}/2", "--out", str(tmp_path / f"s{k}")).returncode == 0
    rows = tmp_path / "s2" / "rows.jsonl"
    rows.write_text("".join(rows.read_text().splitlines(keepends=True)[:-1]))  # as if killed before its last case
    refused = run_cli("merge", str(tmp_path / "m"), str(tmp_path / "s1"), str(tmp_path / "s2"))
    assert refused.returncode == 2 and "1 of its cases have no row" in refused.stderr
    assert len(refused.stderr.splitlines()) == 1 and not (tmp_path / "m").exists()
    allowed = run_cli("merge", str(tmp_path / "m"), str(tmp_path / "s1"), str(tmp_path / "s2"), "--allow-incomplete")
    assert allowed.returncode == 3, allowed.stderr  # merged as asked, and said to be incomplete
    assert "(incomplete)" in allowed.stdout and "the merged run is incomplete" in allowed.stderr
    info = json.loads((tmp_path / "m" / "run.json").read_text())
    assert info["complete"] is False and info["cases_done"] == info["cases_planned"] - 1
    assert run_cli("merge", str(tmp_path / "n"), str(tmp_path)).stderr.startswith("ocsuite: error: SHARD_DIR:")


def test_a_run_of_the_previous_format_is_refused_in_one_line(tmp_path):
    old = tmp_path / "old"
    old.mkdir()
    (old / "cases.json").write_text(json.dumps([{"case_id": "a", "instance": {"name": "x", "data": {}}}]))
    (old / "run.json").write_text(json.dumps({"run_id": "x"}))
    (old / "rows.jsonl").write_text(json.dumps({"case_id": "a", "problem": "stiffness_shaping", "status": "optimal"}) + "\n")
    for args in (("run", "--resume", str(old)), ("report", str(old)), ("compare", str(old), str(old))):
        proc = run_cli(*args)
        assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1, (args, proc.stderr)
        assert "schema version 1" in proc.stderr


def test_cases_refer_to_their_instance_file_and_a_changed_file_is_refused(tmp_path):
    mine = tmp_path / "mine.toml"
    mine.write_text(BUNDLED.read_text())
    out = tmp_path / "run"
    proc = run_cli("run", "--problem-file", str(mine), "--instance", "centre-max-stiffness-full", "--backend",
                   "casadi-ipopt", "--smoother", "none", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    matrix = json.loads((out / "cases.json").read_text())
    assert matrix["schema_version"] == 2 and list(matrix["sources"]) == [str(mine)]
    assert matrix["sources"][str(mine)]["path"] == str(mine.resolve())
    assert all(set(c) >= {"source", "instance"} and "data" not in c for c in matrix["cases"])
    rows = out / "rows.jsonl"
    rows.write_text("")  # as if killed before its case
    mine.write_text(mine.read_text().replace("side_distance_mm = 254.0", "side_distance_mm = 255.0"))
    proc = run_cli("run", "--resume", str(out))
    assert proc.returncode == 2 and "changed since the run was planned" in proc.stderr


def _repeats(inst, backend: str, count: int) -> list[Case]:
    formulation = "eq10" if inst.problem == "stiffness_shaping" else "nearest"
    return [Case(case_id=case_id(inst.problem, inst.name, formulation, backend, "default", "none", k), suite="s",
                 problem=inst.problem, instance=inst.name, source=inst.source, formulation=formulation, backend=backend,
                 settings="default", smoother="none", repeat=k, seed=0, timeout_s=30.0, formulation_version="v")
            for k in range(count)]


def test_a_worker_times_the_repeats_back_to_back_and_verifies_each_after(instances, tmp_path, monkeypatch):
    from ocsuite import registry
    from ocsuite.benchmarks.running.worker import Cache, run_repeats
    from ocsuite.problems import get_problem

    monkeypatch.chdir(tmp_path)
    monkeypatch.setitem(registry._BACKENDS, "test-recording", plugin_backends.RecordingBackend())
    problem = get_problem("stiffness_shaping")
    verify, answers = problem.verify, []

    def recording_verify(instance, formulation, x, data=None):
        plugin_backends.record_event("verify")
        answers.append(x)
        return verify(instance, formulation, x, data)

    monkeypatch.setattr(problem, "verify", recording_verify)
    inst = instances["centre-max-stiffness-full"]
    cases = _repeats(inst, "test-recording", 3)
    rows = run_repeats(cases, inst, Cache())
    assert plugin_backends.EVENTS.read_text().split() == ["build"] + ["solve"] * 4 + ["verify"] * 3
    assert [r.repeat for r in rows] == [0, 1, 2] and all(r.success for r in rows)
    assert len({id(x) for x in answers}) == 3  # each repeat's own answer was verified
    assert rows[0].build_time_s > 0 and rows[1].build_time_s == rows[2].build_time_s == 0
    assert all(0 < r.solve_time_s < r.wall_time_s for r in rows)


def test_the_runner_sends_a_cases_repeats_to_one_worker_and_stores_each_row(instances, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the worker writes its events here too
    first, second = instances["centre-max-stiffness-full"], instances["centre-max-stiffness-tension-only"]
    cases = _repeats(first, "test-recording", 3) + _repeats(second, "test-recording", 3)
    store = RunStore.create(tmp_path / "run", cases, {}, {"run_id": "x"})
    stats = run_local(cases, store, Instances.given([first, second]), plugins=[PLUGINS],
                      progress=lambda row: plugin_backends.record_event(f"row-{row.repeat}"))
    store.close()
    one_case = ["build"] + ["solve"] * 4 + ["row-0", "row-1", "row-2"]
    assert plugin_backends.EVENTS.read_text().split() == one_case * 2
    assert stats.statuses == {"optimal": 6} and len(stats.overhead_s) == 6
    assert [r["case_id"] for r in read_rows(store.dir)] == [c.case_id for c in cases]


def test_tables_are_written_once_at_the_end_and_hold_every_row(tmp_path, monkeypatch):
    calls = []
    write = RunStore.write_tables
    monkeypatch.setattr(RunStore, "write_tables", lambda self: (calls.append(len(self._rows)), write(self)))
    inst = next(i for i in load_instance_file(bundled_file("inverse_accommodation.toml")) if i.name == "random-n3/seed=200")
    insts = [dataclasses.replace(inst, name=f"copy-{k}") for k in range(40)]
    cases = [c for i in insts for c in _repeats(i, "qpsolvers-daqp", 2)]
    store = RunStore.create(tmp_path / "run", cases, {}, {"run_id": "x"})
    run_local(cases, store, Instances.given(insts))
    assert calls == [] and not (store.dir / "results.parquet").exists()
    store.close()
    assert calls == [80]
    rows = read_rows(store.dir)
    for frame in (pd.read_parquet(store.dir / "results.parquet"), pd.read_csv(store.dir / "results.csv")):
        assert list(frame["case_id"]) == [r["case_id"] for r in rows] == [c.case_id for c in cases]
        assert list(frame["solve_time_s"]) == [r["solve_time_s"] for r in rows]


def test_a_crash_or_a_hang_in_one_repeat_costs_that_row_only(tmp_path):
    out = tmp_path / "run"
    proc = run_cli("run", "--problem-file", str(BUNDLED), "--instance", "centre-max-stiffness-full",
                   "--backend", "test-crash-once,test-hang-once", "--smoother", "none", "--repeats", "3",
                   "--timeout", "3", "--out", str(out), plugins=PLUGINS, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    rows = {(r["backend"], r["repeat"]): r for r in read_rows(out)}
    assert {k: r["status"] for k, r in rows.items()} == {
        ("test-crash-once", 0): "optimal", ("test-crash-once", 1): "crashed", ("test-crash-once", 2): "optimal",
        ("test-hang-once", 0): "optimal", ("test-hang-once", 1): "timeout", ("test-hang-once", 2): "optimal"}
    assert "exit code -11" in rows["test-crash-once", 1]["message"]
    assert "no answer within 3 s" in rows["test-hang-once", 1]["message"]


def test_a_case_whose_first_repeat_runs_out_of_time_is_not_built_again(tmp_path):
    """The build or the first repeat ran out of time: the other repeats are charged as
    timeouts at once (no new worker builds the case to run out of time again)."""
    out = tmp_path / "run"
    proc = run_cli("run", "--problem-file", str(BUNDLED), "--instance", "centre-max-stiffness-full",
                   "--backend", "test-hang", "--smoother", "none", "--settings", "default", "--repeats", "3",
                   "--timeout", "2", "--out", str(out), plugins=PLUGINS, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    rows = sorted(read_rows(out), key=lambda r: r["repeat"])
    assert [r["status"] for r in rows] == ["timeout"] * 3
    assert "no answer within 2 s" in rows[0]["message"]
    assert all(r["message"].startswith("not run: repeat 0 of this case had no answer within 2 s") for r in rows[1:])
    assert all(r["wall_time_s"] == 0.0 for r in rows[1:])  # recorded by the runner, never sent to a worker
    assert (out / "run.log").read_text().count("test-hang") == 3
