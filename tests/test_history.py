"""The history table: complete runs of a history suite append to it; the report draws the trend and
names the steps that the step detection finds."""

import math

import numpy as np
import pandas as pd

from ocsuite.benchmarks.history import COLUMNS, changes, load_history, segment_starts, since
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
    assert "### Changes" in markdown and len(pd.read_csv(tmp_path / "report" / "tables" / "history-changes.csv")) == 0
    # the command prints a summary, not the Markdown
    summary = proc.stdout.splitlines()
    assert len(summary) == 4 and summary[0].endswith("(suite tiny): 2 rows, 2 successful (100.0%)")
    claims = pd.read_csv(tmp_path / "report" / "tables" / "claims.csv", keep_default_na=False)
    paper = claims[claims["scope"] == "paper"]["reproduced"].value_counts()
    extensions = claims[claims["scope"] != "paper"]["reproduced"].value_counts()
    # the paper's claims and the suite's extensions are counted apart
    assert summary[1].startswith(f"paper claims: {paper.get('yes', 0)} yes, {paper.get('no', 0)} no, {paper['not run']} not run; "
                                 "suite extensions (robustness ")
    assert summary[1].endswith(f"): {extensions.get('yes', 0)} yes, {extensions.get('no', 0)} no, {extensions['not run']} not run")
    assert summary[2] == f"report: {tmp_path / 'report' / 'report.md'}, {tmp_path / 'report' / 'report.html'}"
    assert summary[3].startswith(f"tables: {tmp_path / 'report' / 'tables'}/ (") and "## " not in proc.stdout
    assert (tmp_path / "report" / "inverse_accommodation_trend.png").stat().st_size > 1000
    assert len(pd.read_csv(tmp_path / "report" / "tables" / "history-runs.csv")) == 2
    # the first run's report shows the history up to itself only
    proc = run_cli("report", str(store / "first"), "--out", str(tmp_path / "early"))
    assert "1 run of suite tiny" in (tmp_path / "early" / "report.md").read_text()


def synthetic_history(runs=20, seed=0, noise=0.10, step=None, drop=None, suite="nightly"):
    """A history table of `runs` runs of three backends, each time lognormal with `noise`;
    `step` = (backend, run index, factor) multiplies that backend's time from that run on,
    `drop` = (backend, run index, rate) sets its success rate from that run on."""
    rng = np.random.default_rng(seed)
    rows = []
    for k in range(runs):
        for backend, level in (("fast", 0.002), ("mid", 0.05), ("slow", 1.5)):
            time = level * math.exp(rng.normal(0.0, noise))
            if step and backend == step[0] and k >= step[1]:
                time *= step[2]
            success = drop[2] if drop and backend == drop[0] and k >= drop[1] else 1.0
            rows.append({"run_id": f"run{k:02d}", "started_utc": f"2026-01-{k + 1:02d}T02:17:00+00:00",
                         "git_commit": f"{k:02d}" + "c" * 38, "git_dirty": False, "suite": suite, "problem": "p",
                         "settings": "default", "backend": backend, "rows": 40, "success_rate": success,
                         "false_success_rate": 0.0, "shifted_geomean_s": time})
    return pd.DataFrame(rows, columns=COLUMNS)


def test_segmentation_is_exact_on_a_noiseless_step():
    y = np.array([1.0, 1.0, 1.0, 4.0, 4.0, 4.0, 4.0, 2.0])
    assert segment_starts(y, penalty=0.1) == [0, 3, 7]
    assert segment_starts(y, penalty=1e6) == [0]  # a penalty above any gain: one segment


def test_a_step_in_one_backends_time_is_found_at_its_run():
    found = changes(synthetic_history(step=("mid", 12, 2.0)))
    assert len(found) == 1
    change = found.iloc[0]
    assert (change.backend, change.metric, change.run_id) == ("mid", "time", "run12")
    assert change.git_commit.startswith("12") and 1.6 < change.factor < 2.5
    assert 0.04 < change.before < 0.06 and 0.08 < change.after < 0.12
    # a step at the last run of a short series: found there, when the run is in
    last = changes(synthetic_history(runs=8, seed=3, step=("slow", 7, 0.5)))
    last = last[last.backend == "slow"]
    assert list(last.run_id) == ["run07"] and 0.4 < last.factor.iloc[0] < 0.6


def test_a_flat_series_with_realistic_noise_shows_no_change():
    for seed in range(5):
        assert changes(synthetic_history(runs=30, seed=seed)).empty, f"seed {seed}"


def test_a_success_rate_drop_is_found():
    found = changes(synthetic_history(drop=("slow", 9, 0.85)))
    assert list(zip(found.backend, found.metric, found.run_id)) == [("slow", "success", "run09")]
    assert (found.before.iloc[0], round(found.after.iloc[0], 6)) == (1.0, 0.85)


def test_ocsuite_history_prints_the_changes_and_since_filters(tmp_path):
    path = tmp_path / "history.csv"
    synthetic_history(step=("fast", 5, 3.0), drop=("mid", 15, 0.5)).to_csv(path, index=False)
    history = load_history(path)
    assert list(changes(history).run_id) == ["run05", "run15"]
    proc = run_cli("history", "--history", str(path))
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == f"{path}: 20 runs of suite nightly; 2 changes"
    assert lines[1].split() == ["p", "default", "fast", "time", "1.92", "ms", "->", "6.1", "ms", "x3.18", "run05",
                                "05cccccccc", "2026-01-06", "02:17"]
    assert lines[2].split() == ["p", "default", "mid", "success", "100.0%", "->", "50.0%", "x0.5", "run15",
                                "15cccccccc", "2026-01-16", "02:17"]
    # --since: only the changes at runs after that commit's run
    assert len(since(history, changes(history), "04cc")) == 2
    assert list(since(history, changes(history), "05cc").run_id) == ["run15"]
    proc = run_cli("history", "--history", str(path), "--since", "15cc")
    assert proc.returncode == 0 and proc.stdout.splitlines() == [f"{path}: 20 runs of suite nightly; 0 changes after commit 15cc"]
    proc = run_cli("history", "--history", str(path), "--since", "ffff")
    assert proc.returncode == 2 and "no run of commit 'ffff'" in proc.stderr
