"""The history table: complete runs of a history suite append to it; the report draws the trend and
names the steps that the step detection finds."""

import contextlib
import io
import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ocsuite.benchmarks.running import readers
from ocsuite.benchmarks.comparing.history import COLUMNS, changes, load_history, segment_starts, since
from ocsuite.errors import InputError
from tests.conftest import run_cli

pytestmark = pytest.mark.slow  # subprocess runs of whole suites or many cases: the full tier only


@pytest.fixture(autouse=True)
def _fresh_warnings(monkeypatch):
    monkeypatch.setattr(readers, "_warned", set())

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
        proc = run_cli("run", "--suite", str(suite), "--out", str(store / name), "--no-report")
        assert proc.returncode == 0, proc.stderr
    # a filtered run is not the suite: it leaves the history alone
    proc = run_cli("run", "--suite", str(suite), "--backend", "qpsolvers-daqp", "--out", str(store / "filtered"), "--no-report")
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
    assert len(summary) == 6 and summary[0].endswith("(suite tiny): 2 rows")
    assert summary[1] == "2 of 2 attempted rows successful (100.0%)"  # no failed row: no line of known limitations
    summary = summary[:1] + summary[2:]
    claims = pd.read_csv(tmp_path / "report" / "tables" / "claims.csv", keep_default_na=False)
    paper = claims[claims["scope"] == "paper"]["reproduced"].value_counts()
    extensions = claims[claims["scope"] != "paper"]["reproduced"].value_counts()
    # the paper's claims and the suite's extensions are counted apart
    assert summary[1].startswith(f"paper claims: {paper.get('yes', 0)} yes, {paper.get('no', 0)} no, {paper.get('not run', 0)} not run; "
                                 "suite extensions (robustness ")
    assert summary[1].endswith(f"): {extensions.get('yes', 0)} yes, {extensions.get('no', 0)} no, {extensions.get('not run', 0)} not run")
    assert summary[2] == f"report: {tmp_path / 'report' / 'report.md'}"
    assert summary[3] == f"dashboard: {tmp_path / 'report' / 'report.html'}"
    assert summary[4].startswith(f"tables: {tmp_path / 'report' / 'tables'}/ (") and "## " not in proc.stdout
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


# -- a history table that is not one is refused in one line; its bad rows are left out, counted ------

HEADER = ",".join(COLUMNS)
GOOD_ROW = "r1,2026-01-01T02:17:00+00:00,0a1b2c3d4e,False,nightly,inverse_accommodation,default,osqp,40,1.0,0.0,0.002"


@pytest.mark.parametrize("content, message", [
    (b"", "empty; expected a history table"),
    (b" \n\n", "empty; expected a history table"),
    (bytes(range(128, 256)) * 4, "not a text file (not UTF-8)"),
    (b"run_id,started_utc\x00\n", "not a text file (holds NUL bytes)"),
    (b"just some notes\nof mine\n", "not a history table (no column 'run_id')"),
    ((HEADER.replace(",backend", "") + "\n").encode(), "not a history table (no column 'backend')"),
    (b'"an open quote\n' + b"x" * 140000, "not a CSV file"),
])
def test_a_file_that_is_not_a_history_table_is_refused_in_one_line(tmp_path, capsys, content, message):
    from ocsuite.benchmarks.cli import main

    path = tmp_path / "history.csv"
    path.write_bytes(content)
    assert main(["history", "--history", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"ocsuite: error: {path}: {message}") and err.count("\n") == 1, err
    assert path.read_bytes() == content


@pytest.mark.parametrize("bad, reason", [
    (GOOD_ROW.replace(",40,", ",forty,"), "a count that is not a number"),
    (GOOD_ROW.replace(",1.0,", ",abc,"), "a rate that is not a number"),
    (GOOD_ROW.replace(",1.0,", ",1.5,"), "a rate above 1"),
    (GOOD_ROW[:62], "cut short inside a problem's name (inverse_acco)"),
    (GOOD_ROW[:20], "cut short inside the start time"),
    (GOOD_ROW + ",extra", "a field too many"),
    (GOOD_ROW.replace("r1,", ",", 1), "no run id"),
])
def test_a_bad_history_row_is_left_out_with_one_warning(tmp_path, capsys, bad, reason):
    from ocsuite.benchmarks.cli import main

    path = tmp_path / "history.csv"
    rows = [GOOD_ROW, bad.replace("r1,", "r2,", 1), GOOD_ROW.replace("r1,", "r3,").replace("01T02", "03T02")]
    path.write_text("\n".join([HEADER, *rows]) + "\n")
    assert main(["history", "--history", str(path)]) == 0, reason
    captured = capsys.readouterr()
    assert captured.err == (f"ocsuite: warning: {path}: left out 1 bad row (cut short, or not a number where one belongs); "
                            "every other row is kept\n"), reason
    assert captured.out.startswith(f"{path}: 2 runs of suite nightly;"), reason
    history = load_history(path)
    assert list(history["run_id"]) == ["r1", "r3"] and set(history["problem"]) == {"inverse_accommodation"}


def test_a_last_row_without_its_line_end_is_left_out(tmp_path, capsys):
    path = tmp_path / "history.csv"
    path.write_text("\n".join([HEADER, GOOD_ROW, GOOD_ROW.replace("r1,", "r2,").replace("0.002", "0.00")]))  # 0.002, cut
    assert list(load_history(path)["run_id"]) == ["r1"]
    assert "left out 1 bad row" in capsys.readouterr().err


@settings(max_examples=200, deadline=None)
@given(text=st.text(alphabet=st.characters(codec="utf-8"), max_size=300), keep_header=st.booleans())
def test_any_text_is_read_as_a_history_table_or_refused_in_one_line(tmp_path_factory, text, keep_header):
    path = tmp_path_factory.mktemp("history") / "history.csv"
    path.write_text((HEADER + "\n" + GOOD_ROW + "\n" if keep_header else "") + text, encoding="utf-8")
    with contextlib.redirect_stderr(io.StringIO()) as err:
        try:
            history = load_history(path)
        except InputError as refused:
            assert str(refused).startswith(str(path)) and "\n" not in str(refused)
            assert not keep_header or "not a CSV file" in str(refused) or "not a text file" in str(refused)
            return
    assert set(COLUMNS) <= set(history.columns) and err.getvalue().count("\n") <= 1
    assert history["rows"].dtype.kind in "iu" or history.empty
    changes(history)  # the step detection runs on whatever was kept


def test_a_report_beside_a_history_that_is_not_one_is_refused_in_one_line(tmp_path, capsys):
    from ocsuite.benchmarks.cli import main
    from tests.test_readers import fake_run

    run = fake_run(tmp_path / "store" / "run", info={"history": True, "suite": "nightly"})
    history = tmp_path / "store" / "history.csv"
    history.write_bytes(b"\xff\xd8\xff\xe0 a JPEG, say")
    assert main(["report", str(run), "--out", str(tmp_path / "report")]) == 2
    assert capsys.readouterr().err.startswith(f"ocsuite: error: {history}: not a text file (not UTF-8)")
    assert not (tmp_path / "report").exists()


def test_an_append_moves_the_bad_rows_aside_and_refuses_a_table_that_is_not_one(tmp_path, capsys):
    from ocsuite.benchmarks.comparing.history import QUARANTINE_NAME, append_history
    from tests.test_readers import fake_run

    run = fake_run(tmp_path / "store" / "run", info={"history": True, "suite": "nightly", "started_utc": "2026-02-01T00:00:00+00:00"})
    path = tmp_path / "store" / "history.csv"
    cut = GOOD_ROW.replace("r1,", "r0,")[:50] + "\n"
    path.write_text(HEADER + "\n" + GOOD_ROW + "\n" + cut)
    append_history(run)
    assert (tmp_path / "store" / QUARANTINE_NAME).read_text() == cut
    assert "moved 1 bad row to" in capsys.readouterr().err
    table = load_history(path)
    assert list(dict.fromkeys(table["run_id"])) == ["r1", "run"] and table["git_commit"].iloc[0] == "0a1b2c3d4e"
    path.write_text("my own notes, not a history table\n")
    with pytest.raises(InputError, match=r"not a history table \(no column 'run_id'\); the run's summary was not added"):
        append_history(run)
    assert path.read_text() == "my own notes, not a history table\n"
