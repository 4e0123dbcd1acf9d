"""``ocsuite run --in-process``: the cases solved in the command's own process give the rows
an isolated run gives; what it refuses."""

import json

import pandas as pd
import pytest

from tests.conftest import run_cli

pytestmark = pytest.mark.slow  # subprocess runs of whole suites or many cases: the full tier only

CHEAP = ["--problem-file", "inverse_accommodation.toml", "--instance", "random-n3/seed=200,paper-eq20",
         "--backend", "qpsolvers-daqp,scipy-lsq", "--smoother", "none,ruckig"]
KEYS = ["case_id", "status", "verified", "success", "message"]


def test_an_in_process_run_writes_the_rows_of_an_isolated_one(tmp_path):
    frames = {}
    for mode, flags in (("isolated", []), ("in-process", ["--in-process"])):
        proc = run_cli("run", *CHEAP, *flags, "--out", str(tmp_path / mode), cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        frames[mode] = pd.read_parquet(tmp_path / mode / "results.parquet").sort_values("case_id").reset_index(drop=True)
    isolated, in_process = frames["isolated"], frames["in-process"]
    assert set(isolated["status"]) == {"optimal", "skipped"} and len(isolated) == 8
    pd.testing.assert_frame_equal(isolated[KEYS], in_process[KEYS])
    assert ((isolated["objective"] - in_process["objective"]).abs().fillna(0) <= 1e-12 * isolated["objective"].abs().fillna(1)).all()
    assert set(in_process["executor"]) == {"in-process"} and set(isolated["executor"]) == {"local"}
    info = json.loads((tmp_path / "in-process" / "run.json").read_text())
    assert (info["executor"], info["workers"], info["complete"]) == ("in-process", 1, True)


@pytest.mark.parametrize("flags, name", [(["--jobs", "2"], "--jobs"), (["--executor", "dask-local"], "--executor"),
                                         (["--timeout", "5"], "--timeout")])
def test_in_process_refuses_options_it_cannot_honour(tmp_path, flags, name):
    proc = run_cli("run", *CHEAP, "--in-process", *flags, "--out", str(tmp_path / "run"), cwd=tmp_path)
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1, proc.stderr
    assert f"ocsuite: error: --in-process: expected no {name} with it" in proc.stderr
    assert not (tmp_path / "run").exists()
