"""ocsuite compare: no regression against itself; exactly the slowed or wrong case otherwise;
a changed formulation and a time without repeats are listed apart, never as regressions."""

import json
import shutil

import pytest

from tests.conftest import run_cli

CASES = ["--instance", "centre-max-stiffness-*", "--backend", "casadi-ipopt,casadi-sqpmethod",
         "--smoother", "none", "--repeats", "3"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    made = {}
    for label, plugin in (("base", ""), ("slow", "tests.plugin_slow_ipopt"), ("wrong", "tests.plugin_wrong_ipopt")):
        proc = run_cli("run", *CASES, "--out", str(root / label), plugins=plugin)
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
    proc = run_cli("compare", str(runs["base"]), str(runs["slow"]))
    assert proc.returncode == 1
    regressions = failing(proc.stdout)
    assert len(regressions) == 2  # both centre instances, ipopt only
    assert all("casadi-ipopt" in line and "| time |" in line and "rank test p" in line for line in regressions)
    # the same comparison passes when time is not a failing check
    relaxed = run_cli("compare", str(runs["base"]), str(runs["slow"]), "--fail-on", "success,objective,status,missing")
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
    one = ["run", *CASES[:-2], "--repeats", "1"]
    assert run_cli(*one, "--out", str(tmp_path / "base")).returncode == 0
    assert run_cli(*one, "--out", str(tmp_path / "slow"), plugins="tests.plugin_slow_ipopt").returncode == 0
    proc = run_cli("compare", str(tmp_path / "base"), str(tmp_path / "slow"))
    assert proc.returncode == 0, proc.stdout
    assert "## Regressions (0)\n" in proc.stdout
    untested = proc.stdout.split("## Time not tested", 1)[1]
    # both slowed ipopt cases are listed (sqpmethod's may be too, where a busy machine takes it past 1 ms)
    slowed = [line for line in untested.splitlines() if "casadi-ipopt" in line and "1 and 1 repeats" in line]
    assert len(slowed) == 2
