"""The Dask executors: the same rows as the local one, dead workers cost one row each."""

import json
import signal

import pandas as pd
import pytest

from tests.conftest import BUNDLED, REPO, run_cli
from tests.test_run_directory import SLOW, interrupt, start

pytestmark = pytest.mark.slow  # subprocess runs of whole suites or many cases: the full tier only

# a slice of the nightly matrix that runs in seconds: a few instances of three problems
NIGHTLY_SLICE = ["--suite", "nightly", "--problem", "inverse_accommodation,stiffness_shaping,impulse_scheduling",
                 "--instance", "paper-eq20,random-n3/seed=200,centre-max-stiffness-*,directional-centre-u0,paper-step",
                 "--backend", "casadi-ipopt,casadi-sqpmethod,scipy-slsqp,osqp,qpsolvers-daqp,qpsolvers-clarabel,"
                 "scipy-lsq,pid-impulse,limit-cycle-offset,optimal-schedule-dp",
                 "--settings", "default", "--smoother", "none", "--repeats", "1"]
# what may differ between executors: the times, who ran the case, and the run it belongs to
VARYING = {"run_id", "executor", "workers", "peak_rss_mb", "build_time_s", "solve_time_s", "smooth_time_s", "wall_time_s",
           "backend_solve_time_s", "artifact"}


def _rows(directory):
    rows = [json.loads(line) for line in (directory / "rows.jsonl").read_text().splitlines()]
    return {row["case_id"]: {k: v for k, v in row.items() if k not in VARYING} for row in rows}


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("local") / "run"
    proc = run_cli("run", *NIGHTLY_SLICE, "--no-report", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    return out


def test_local_cluster_gives_the_rows_of_the_local_executor(local_run, tmp_path):
    out = tmp_path / "dask"
    proc = run_cli("run", *NIGHTLY_SLICE, "--no-report", "--executor", "dask-local", "--jobs", "2", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    local, dask = _rows(local_run), _rows(out)
    assert len(local) > 15 and set(local) == set(dask)
    assert {cid for cid in local if local[cid] != dask[cid]} == set()
    frame = pd.read_parquet(out / "results.parquet")
    assert set(frame["executor"]) == {"dask-local"} and set(frame["workers"]) == {2}
    assert json.loads((out / "run.json").read_text())["executor"] == "dask-local"


def test_running_scheduler_is_used_by_address(local_run, tmp_path, monkeypatch):
    import distributed

    monkeypatch.setenv("PYTHONPATH", str(REPO))  # the cluster's worker processes import the suite from here
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        out = tmp_path / "remote"
        proc = run_cli("run", *NIGHTLY_SLICE, "--problem", "inverse_accommodation", "--executor", "dask",
                       "--scheduler", cluster.scheduler_address, "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    remote = _rows(out)
    local = _rows(local_run)
    assert remote and all(local[cid] == row for cid, row in remote.items())
    frame = pd.read_parquet(out / "results.parquet")
    assert set(frame["executor"]) == {"dask"} and set(frame["workers"]) == {1}


def test_dead_and_hung_workers_cost_one_row_each(tmp_path):
    out = tmp_path / "run"
    proc = run_cli("run", "--problem-file", str(BUNDLED), "--instance", "centre-max-stiffness-*",
                   "--backend", "test-segfault,test-hang,casadi-ipopt", "--smoother", "none",
                   "--timeout", "3", "--executor", "dask-local", "--jobs", "2", "--out", str(out),
                   plugins="tests.plugin_backends")
    assert proc.returncode == 0, proc.stderr
    frame = pd.read_parquet(out / "results.parquet")
    assert len(frame) == 6
    assert frame.groupby("backend")["status"].agg(set).to_dict() == {
        "test-segfault": {"crashed"}, "test-hang": {"timeout"}, "casadi-ipopt": {"optimal"}}
    assert frame.loc[frame.backend == "casadi-ipopt", "success"].all()


def test_scheduler_address_is_checked_before_anything_is_written(tmp_path):
    out = tmp_path / "run"
    proc = run_cli("run", "--executor", "dask", "--out", str(out))
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "--scheduler" in proc.stderr
    proc = run_cli("run", "--executor", "dask", "--scheduler", "tcp://127.0.0.1:9", "--out", str(out), timeout=120)
    assert proc.returncode == 2 and proc.stderr.strip().startswith("ocsuite: error: --scheduler: cannot reach")
    assert not out.exists()


def test_an_interrupted_local_cluster_run_keeps_its_rows_and_says_how_to_finish(tmp_path):
    """A Ctrl-C reaches the cluster's workers too: they ignore it, and no case in flight becomes a row."""
    out = tmp_path / "run"
    executor = ["--executor", "dask-local", "--jobs", "2"]
    interrupt(start(*SLOW, *executor, "--out", str(out)), out, 2, signal.SIGINT, 130, executor)
