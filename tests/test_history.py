"""The history table: complete runs of a history suite append to it; the report draws the trend."""

import pandas as pd

from tests.conftest import run_cli

SUITE = """name = "tiny"
history = true
repeats = 1

[[entry]]
problem_file = "inverse_accommodation.toml"
instances = ["paper-eq20"]
backends = ["qpsolvers-daqp", "scipy-lsq"]
smoothers = ["none"]
"""


def test_complete_runs_append_and_the_report_draws_the_trend(tmp_path):
    suite = tmp_path / "tiny.toml"
    suite.write_text(SUITE)
    store = tmp_path / "store"
    for name in ("first", "second"):
        proc = run_cli("run", "--suite", str(suite), "--out", str(store / name))
        assert proc.returncode == 0, proc.stderr
    # a filtered run is not the suite: it leaves the history alone
    proc = run_cli("run", "--suite", str(suite), "--backend", "qpsolvers-daqp", "--out", str(store / "filtered"))
    assert proc.returncode == 0, proc.stderr
    history = pd.read_csv(store / "history.csv")
    assert history["run_id"].nunique() == 2
    assert set(history["backend"]) == {"qpsolvers-daqp", "scipy-lsq"} and (history["success_rate"] == 1.0).all()

    proc = run_cli("report", str(store / "second"), "--out", str(tmp_path / "report"))
    assert proc.returncode == 0, proc.stderr
    markdown = (tmp_path / "report" / "report.md").read_text()
    assert "## History" in markdown and "2 runs of suite tiny" in markdown
    assert (tmp_path / "report" / "inverse_accommodation_trend.png").stat().st_size > 1000
    assert len(pd.read_csv(tmp_path / "report" / "tables" / "history-runs.csv")) == 2
    # the first run's report shows the history up to itself only
    proc = run_cli("report", str(store / "first"), "--out", str(tmp_path / "early"))
    assert "1 run of suite tiny" in (tmp_path / "early" / "report.md").read_text()
