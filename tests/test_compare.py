"""ocsuite compare: no regression against itself; exactly the slowed or wrong case otherwise;
a changed formulation and a time without repeats are listed apart, never as regressions."""

import json
import shutil

import pytest

from tests.conftest import run_cli

pytestmark = pytest.mark.slow  # subprocess runs of whole suites or many cases: the full tier only

CASES = ["--instance", "centre-max-stiffness-*", "--backend", "casadi-ipopt,casadi-sqpmethod",
         "--smoother", "none", "--repeats", "3"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    made = {}
    for label, plugin in (("base", ""), ("slow", "tests.plugin_slow_ipopt"), ("wrong", "tests.plugin_wrong_ipopt")):
        proc = run_cli("run", *CASES, "--no-report", "--out", str(root / label), plugins=plugin)
        assert proc.returncode == 0, proc.stderr
        made[label] = root / label
    return made


def failing(stdout: str) -> list[str]:
    """The table rows of the "Regressions" section: the ones that fail the run."""
    section = stdout.split("## Regressions (", 1)[1].split("\n## ", 1)[0]
    return [line for line in section.splitlines()[1:] if line.startswith("| ") and not line.startswith("| case |")]


def test_a_run_against_itself_has_no_regression(runs):
    proc = run_cli("compare", str(runs["base"]), str(runs["base"]))
    assert proc.returncode == 0, proc.stdout
    assert "## Regressions (0)\n" in proc.stdout and "4 cases matched" in proc.stdout


def test_a_slower_backend_is_reported_and_only_it(runs):
    # 5 ms: sqpmethod's solves of about 1 ms are not timed, so the machine's load between the
    # two runs cannot make them a regression; Ipopt's 50 ms delay is far above it
    proc = run_cli("compare", str(runs["base"]), str(runs["slow"]), "--min-time", "0.005")
    assert proc.returncode == 1
    regressions = failing(proc.stdout)
    assert len(regressions) == 2  # both centre instances, ipopt only
    assert all("casadi-ipopt" in line and "| time |" in line and "rank test p" in line for line in regressions)
    # the same comparison passes when time is not a failing check
    relaxed = run_cli("compare", str(runs["base"]), str(runs["slow"]), "--min-time", "0.005",
                      "--fail-on", "success,objective,status,missing")
    assert relaxed.returncode == 0


def test_a_wrong_backend_loses_success(runs):
    proc = run_cli("compare", str(runs["base"]), str(runs["wrong"]), "--fail-on", "success,objective,status,missing")
    assert proc.returncode == 1
    regressions = failing(proc.stdout)
    assert regressions and all("casadi-ipopt" in line and "| success |" in line for line in regressions)
    assert len(regressions) == 2


def test_bad_compare_arguments(runs, tmp_path):
    proc = run_cli("compare", str(runs["base"]), str(tmp_path))
    assert proc.returncode == 2 and proc.stderr.startswith("ocsuite: error:") and len(proc.stderr.splitlines()) == 1
    for value in ("speed", ",", "", "time,,success"):
        proc = run_cli("compare", str(runs["base"]), str(runs["base"]), "--fail-on", value)
        assert proc.returncode == 2 and proc.stdout == "", value
        assert proc.stderr.startswith("ocsuite: error: --fail-on") and len(proc.stderr.splitlines()) == 1
        assert "time, success, objective, status, missing" in proc.stderr


def test_every_heading_counts_what_it_lists(runs):
    proc = run_cli("compare", str(runs["base"]), str(runs["wrong"]), "--fail-on", "missing")  # nothing is missing: every regression is listed apart
    assert proc.returncode == 0, proc.stdout
    sections = proc.stdout.split("\n## ")[1:]
    counts = {}
    for section in sections:
        heading, body = section.split("\n", 1)
        rows = [line for line in body.splitlines() if line.startswith("| ") and not line.startswith("| case |")]
        counts[heading.rsplit(" (", 1)[0]] = len(rows)
        assert heading.endswith(f"({len(rows)})"), heading
    assert counts["Regressions"] == 0 and counts["Regressions not failing the run"] >= 2


def test_a_changed_formulation_is_not_a_regression(runs, tmp_path):
    changed = tmp_path / "changed"
    shutil.copytree(runs["base"], changed)
    rows = [json.loads(line) for line in (changed / "rows.jsonl").read_text().splitlines()]
    target = rows[0]["case_id"].rsplit("|", 1)[0]
    for row in rows:
        if row["case_id"].startswith(target + "|"):
            worse = abs(row["objective"]) + 1.0
            row.update(formulation_version="another",
                       objective=row["objective"] - worse if row["objective_sense"] == "max" else row["objective"] + worse)
    (changed / "rows.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    proc = run_cli("compare", str(runs["base"]), str(changed))
    assert proc.returncode == 0, proc.stdout
    assert "## Formulation changed (1)" in proc.stdout and "-> another" in proc.stdout
    # the same edit without the version is an objective regression
    for row in rows:
        row.pop("formulation_version")
    (changed / "rows.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    proc = run_cli("compare", str(runs["base"]), str(changed))
    assert proc.returncode == 1 and "| objective |" in proc.stdout


def test_time_without_repeats_is_not_tested(tmp_path):
    one = ["run", *CASES[:-2], "--repeats", "1", "--no-report"]
    assert run_cli(*one, "--out", str(tmp_path / "base")).returncode == 0
    assert run_cli(*one, "--out", str(tmp_path / "slow"), plugins="tests.plugin_slow_ipopt").returncode == 0
    proc = run_cli("compare", str(tmp_path / "base"), str(tmp_path / "slow"))
    assert proc.returncode == 0, proc.stdout
    assert "## Regressions (0)\n" in proc.stdout
    untested = proc.stdout.split("## Time not tested", 1)[1]
    # both slowed ipopt cases are listed (sqpmethod's may be too, where a busy machine takes it past 1 ms)
    slowed = [line for line in untested.splitlines() if "casadi-ipopt" in line and "1 and 1 repeats" in line]
    assert len(slowed) == 2


# -- what the readers leave out is said, and --out never overwrites a user's file --------------------

@pytest.fixture(autouse=True)
def _fresh_warnings(monkeypatch):
    from ocsuite.benchmarks.running import readers

    monkeypatch.setattr(readers, "_warned", set())


def test_a_case_left_out_for_a_bad_line_is_missing_and_says_why(tmp_path, capsys):
    from ocsuite.benchmarks.cli import main
    from tests.test_readers import fake_run

    base, new = fake_run(tmp_path / "base"), fake_run(tmp_path / "new")
    lines = (new / "rows.jsonl").read_text().splitlines(keepends=True)
    (new / "rows.jsonl").write_text("".join(lines[:1] + [lines[1][:40] + "\n"] + lines[2:]))
    assert main(["compare", str(base), str(new)]) == 1
    captured = capsys.readouterr()
    assert captured.err == (f"ocsuite: warning: {new / 'rows.jsonl'}: left out 1 bad line (not JSON, cut off, not a row of a "
                            f"planned case, or a second row of one case); ocsuite run --resume {new} moves them to "
                            "rows.quarantine.jsonl and runs their cases again\n")
    assert f"The new run's rows.jsonl ({new}) has 1 bad line" in captured.out
    assert failing(captured.out) == ["| p \\| i1 \\| f \\| b \\| default \\| none | missing | not in the new run (its rows.jsonl has "
                                     "1 bad line, left out) |"]
    # the report of that run counts the line too
    assert main(["report", str(new), "--out", str(tmp_path / "report")]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].endswith(": 3 rows; 1 bad line of rows.jsonl left out")
    assert printed[1] == "3 of 3 attempted rows successful (100.0%)"


@pytest.mark.parametrize("damage", ["cut", "empty", "not parquet"])
def test_a_damaged_results_parquet_without_rows_jsonl_is_one_line(tmp_path, capsys, damage):
    """The committed baseline's layout: run.json, cases.json and results.parquet, no rows.jsonl."""
    from ocsuite.benchmarks.cli import main
    from tests.test_readers import fake_run

    base, new = fake_run(tmp_path / "base"), fake_run(tmp_path / "new")
    (base / "rows.jsonl").unlink()
    table = base / "results.parquet"
    data = table.read_bytes()
    table.write_bytes({"cut": data[: len(data) // 3], "empty": b"", "not parquet": b"PAR1" + b"\x00" * 64}[damage])
    for args in (["compare", str(base), str(new)], ["report", str(base), "--out", str(tmp_path / "report")],
                 ["report", str(new), "--compare", str(base), "--out", str(tmp_path / "report")]):
        assert main(args) == 2, args
        err = capsys.readouterr().err
        assert err == (f"ocsuite: error: {table}: not a readable results table (cut short or not Parquet); expected the "
                       "results.parquet that ocsuite run writes\n"), args
    assert not (tmp_path / "report").exists()


def test_compare_out_writes_a_new_file_or_replaces_its_own_only(tmp_path, capsys):
    from ocsuite.benchmarks.cli import main
    from tests.test_readers import fake_run

    base = fake_run(tmp_path / "base")
    out = tmp_path / "compare.md"
    assert main(["compare", str(base), str(base), "--out", str(out)]) == 0
    written = out.read_text()
    assert written.startswith(f"# Comparison: {base} -> {base}\n") and written == capsys.readouterr().out
    assert main(["compare", str(base), str(base), "--out", str(out)]) == 0 and out.read_text() == written  # its own: replaced
    capsys.readouterr()
    mine = tmp_path / "mine.md"
    mine.write_text("# My notes\n")
    refused = {mine: f"{mine} exists and is not a comparison ocsuite wrote; expected a new file, or one an earlier "
                     "ocsuite compare --out wrote (it is replaced)",
               tmp_path: f"{tmp_path} is a directory; expected a file for the comparison",
               tmp_path / "no" / "such.md": f"{tmp_path / 'no'} is not a directory; expected a file in an existing directory"}
    for path, message in refused.items():
        assert main(["compare", str(base), str(base), "--out", str(path)]) == 2
        captured = capsys.readouterr()
        assert captured.err == f"ocsuite: error: --out: {message}\n" and captured.out == ""  # refused before comparing
    assert mine.read_text() == "# My notes\n" and not (tmp_path / "no").exists()
