"""A plugin's problem is used like a bundled one: ``--problem`` runs its bundled instance
files when the suite has none of it, ``--problem-file`` takes their names, the report of
its run has its own sections only, and run.json names the distribution that provided it.
Also the debugging mode (``--in-process``) and a backend's whole error text."""

import json
import os
import subprocess
import sys

import pandas as pd
import pytest

from tests.conftest import REPO

pytestmark = pytest.mark.slow  # subprocess runs of whole suites or many cases: the full tier only

PLUGIN = REPO / "tests" / "plugin_problem"


@pytest.fixture(scope="module")
def plugin_path(tmp_path_factory):
    """A directory on the path holding the metadata of a distribution that registers the two
    problems of tests/plugin_problem, as pip leaves it."""
    site = tmp_path_factory.mktemp("site")
    info = site / "ocsuite_test_plugin-0.2.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: ocsuite-test-plugin\nVersion: 0.2.0\n")
    (info / "entry_points.txt").write_text("[ocsuite.problems]\ntest_disc = ocsuite_test_plugin:DISC\n"
                                           "test_disc_raising = ocsuite_test_plugin:RAISING_DISC\n")
    return os.pathsep.join([str(site), str(PLUGIN), str(REPO)])


def _cli(path: str, *args: str, cwd, plugins: str = "") -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": path, "OCSUITE_PLUGINS": plugins}
    return subprocess.run([sys.executable, "-m", "ocsuite", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)


def _bundled_claim_keys() -> set[str]:
    from ocsuite.problems import problems

    return {claim.key for problem in problems().values() for claim in problem.claims()}


@pytest.fixture(scope="module")
def plugin_run(plugin_path, tmp_path_factory):
    """``ocsuite run --problem test_disc``: the default suite has no case of it."""
    root = tmp_path_factory.mktemp("plugin-run")
    proc = _cli(plugin_path, "run", "--problem", "test_disc", "--backend", "scipy-slsqp,test-slow",
                "--out", str(root / "run"), cwd=root, plugins="tests.plugin_backends")
    assert proc.returncode == 0, proc.stderr
    return root / "run", proc


def test_a_problem_in_no_case_of_the_default_suite_runs_its_bundled_files(plugin_run, plugin_path, tmp_path):
    run, proc = plugin_run
    assert proc.stdout.splitlines()[0] == ("problem test_disc is in no case of suite smoke: running its bundled "
                                           "instance files test_disc.toml")
    frame = pd.read_parquet(run / "results.parquet")
    assert set(frame["problem"]) == {"test_disc"} and set(frame["instance"]) == {"inside", "outside"}
    assert len(frame) == 4 and frame["success"].all()
    assert list(json.loads((run / "cases.json").read_text())["sources"]) == ["ocsuite_test_plugin/test_disc.toml"]
    # the same cases as --problem-file with the file's bundled name, in either form
    for name in ("test_disc.toml", "ocsuite_test_plugin/test_disc.toml"):
        out = tmp_path / name.replace("/", "-")
        named = _cli(plugin_path, "run", "--problem-file", name, "--backend", "scipy-slsqp,test-slow", "--out", str(out),
                     cwd=tmp_path, plugins="tests.plugin_backends")
        assert named.returncode == 0, named.stderr
        assert "is in no case of suite" not in named.stdout
        other = pd.read_parquet(out / "results.parquet")
        assert sorted(other["case_id"]) == sorted(frame["case_id"]) and set(other["suite"]) == set(frame["suite"])


def test_an_explicit_suite_without_the_problem_is_refused(plugin_path, tmp_path):
    proc = _cli(plugin_path, "run", "--suite", "smoke", "--problem", "test_disc", "--out", str(tmp_path / "run"),
                cwd=tmp_path)
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1, proc.stderr
    assert ("ocsuite: error: --problem: suite smoke has no case of problem 'test_disc' (no bundled suite has one; "
            "without --suite, ocsuite run --problem test_disc runs its bundled instance files)") in proc.stderr
    assert not (tmp_path / "run").exists()


def test_a_suite_entry_names_a_plugins_bundled_file(plugin_path, tmp_path):
    suite = tmp_path / "mine.toml"
    suite.write_text('name = "mine"\n[[entry]]\nproblem_file = "test_disc.toml"\nbackends = ["scipy-slsqp"]\n')
    proc = _cli(plugin_path, "run", "--suite", str(suite), "--problem", "test_disc", "--out", str(tmp_path / "run"),
                cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "is in no case of suite" not in proc.stdout
    assert set(pd.read_parquet(tmp_path / "run" / "results.parquet")["suite"]) == {"mine"}


def test_the_report_of_a_plugins_run_has_only_its_sections(plugin_run):
    run, _ = plugin_run
    markdown = (run / "report.md").read_text()
    headings = [line[3:] for line in markdown.splitlines() if line.startswith("## ")]
    assert headings == ["test_disc", "Claims of the papers", "Known limitations", "Environment"]
    claims = pd.read_csv(run / "tables" / "claims.csv")
    assert list(claims["claim"]) == ["test-disc-closed-form"] and list(claims["reproduced"]) == ["yes"]
    assert not set(claims["claim"]) & _bundled_claim_keys()
    assert not any(key in markdown for key in _bundled_claim_keys())
    assert "Printed configuration" not in markdown and not (run / "tables" / "configuration.csv").exists()
    assert "paper claims: 1 yes, 0 no, 0 not run" in markdown


def test_a_report_without_claims_says_so(plugin_path, tmp_path):
    proc = _cli(plugin_path, "run", "--problem", "test_disc_raising", "--backend", "scipy-slsqp", "--out",
                str(tmp_path / "run"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    report = _cli(plugin_path, "report", str(tmp_path / "run"), cwd=tmp_path)
    assert report.returncode == 0, report.stderr
    printed = report.stdout.splitlines()
    assert printed[1] == "0 of 1 attempted rows successful (0.0%)"
    # the failed row is no known limitation (no bundled one covers a plugin's problem)
    assert printed[2] == ("0 of the 1 failed rows are known limitations, each with its cause; 1 not triaged: "
                          "the report's \"Known limitations\", tables/known-limitations.csv")
    assert printed[3] == "no claims for the problems of this run"
    markdown = (tmp_path / "run" / "report.md").read_text()
    assert "No claims for the problems of this run." in markdown and not (tmp_path / "run" / "tables" / "claims.csv").exists()
    # no bundled limitation covers a plugin's rows; the evidence quotes the message's first line
    limitations = pd.read_csv(tmp_path / "run" / "tables" / "known-limitations.csv")
    assert list(limitations["cause"]) == ["not triaged"]
    assert limitations["evidence"][0] == "most common message: RuntimeError: verification failed on purpose"


def test_run_json_names_the_providers(plugin_run):
    run, _ = plugin_run
    from ocsuite import __version__

    info = json.loads((run / "run.json").read_text())
    assert info["providers"] == {"problems": {"test_disc": "ocsuite-test-plugin 0.2.0"},
                                 "backends": {"scipy-slsqp": f"ocsuite {__version__}", "test-slow": "module tests.plugin_backends"},
                                 "smoothers": {"none": f"ocsuite {__version__}"}}
    assert info["notes"] == ["problem test_disc is in no case of suite smoke: running its bundled instance files test_disc.toml"]
    assert info["executor"] == "local"


def test_an_exception_in_verify_propagates_in_process(plugin_path, tmp_path):
    out = tmp_path / "run"
    proc = _cli(plugin_path, "run", "--in-process", "--problem", "test_disc_raising", "--backend", "scipy-slsqp",
                "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback (most recent call last)" in proc.stderr
    assert "in verify\n" in proc.stderr and "RuntimeError: verification failed on purpose\nits second line" in proc.stderr
    assert "ocsuite: raised by case test_disc_raising|outside|disc|scipy-slsqp|default|none|0 (ocsuite run --in-process)" \
        in proc.stderr
    assert f"finish with: ocsuite run --resume {out} --in-process" in proc.stderr
    info = json.loads((out / "run.json").read_text())
    assert info["executor"] == "in-process" and info["complete"] is False and info["cases_done"] == 0
    # isolated, the same exception is the row's error, its whole text kept
    isolated = _cli(plugin_path, "run", "--problem", "test_disc_raising", "--backend", "scipy-slsqp",
                    "--out", str(tmp_path / "isolated"), cwd=tmp_path)
    assert isolated.returncode == 0, isolated.stderr
    row = pd.read_parquet(tmp_path / "isolated" / "results.parquet").iloc[0]
    assert (row["status"], row["message"]) == ("error", "RuntimeError: verification failed on purpose\nits second line")


@pytest.fixture
def bundled_suites(tmp_path, monkeypatch):
    """Bundled suites of our own: smoke (the default) with inverse_accommodation only, other with
    accommodation_region."""
    from ocsuite.benchmarks.running import suite

    (tmp_path / "smoke.toml").write_text('name = "smoke"\n[[entry]]\nproblem_file = "inverse_accommodation.toml"\n'
                                         'instances = ["paper-eq20"]\nbackends = ["scipy-lsq"]\n')
    (tmp_path / "other.toml").write_text('name = "other"\n[[entry]]\nproblem_file = "accommodation_region.toml"\n')
    monkeypatch.setattr(suite, "SUITE_DIR", tmp_path)
    return suite


def test_the_note_names_the_bundled_suites_with_cases_of_the_problem(bundled_suites):
    from ocsuite.benchmarks.running.suite import Selection

    sel = Selection(problems=["accommodation_region"], backends=["scipy-highs"], smoothers=["none"])
    plan = bundled_suites.plan_run(None, None, sel)
    assert plan.notes == ["problem accommodation_region is in no case of suite smoke: running its bundled instance files "
                          "accommodation_region.toml (bundled suites with cases of it: other)"]
    assert plan.cases and {(c.problem, c.suite) for c in plan.cases} == {("accommodation_region", "problem-file")}
    # with a problem the suite has: the suite's cases of it, and the other problem's files
    both = bundled_suites.plan_run(None, None, Selection(problems=["inverse_accommodation", "accommodation_region"],
                                                         backends=["scipy-lsq", "scipy-highs"], smoothers=["none"]))
    assert {(c.problem, c.suite) for c in both.cases} == {("inverse_accommodation", "smoke"),
                                                          ("accommodation_region", "problem-file")}
    assert {c.instance for c in both.cases if c.problem == "inverse_accommodation"} == {"paper-eq20"}
    assert len(both.notes) == 1 and both.suite == "smoke"


def test_a_named_suite_without_the_problem_names_those_with_it(bundled_suites):
    from ocsuite.benchmarks.running.suite import Selection
    from ocsuite.errors import InputError

    with pytest.raises(InputError) as err:
        bundled_suites.plan_run("smoke", None, Selection(problems=["accommodation_region"]))
    assert str(err.value) == ("--problem: suite smoke has no case of problem 'accommodation_region' (bundled suites with "
                              "cases of it: other; without --suite, ocsuite run --problem accommodation_region runs its "
                              "bundled instance files)")
    assert bundled_suites.plan_run("other", None, Selection(problems=["accommodation_region"])).notes == []


def test_claims_and_limitations_are_those_of_the_problems_with_rows():
    from ocsuite.benchmarks.reporting.claims import claims_tables
    from ocsuite.benchmarks.reporting.limitations import known_limitations, read_limitations
    from ocsuite.benchmarks.running.store import load_results
    from ocsuite.problems import get_problem

    frame, _ = load_results(REPO / "results" / "baseline")
    region = frame[frame["problem"] == "accommodation_region"]
    keys = list(claims_tables(region)[0].frame["claim"])
    assert keys and keys == [claim.key for claim in get_problem("accommodation_region").claims()]
    assert len(claims_tables(frame.iloc[:0])[0].frame) == 0
    accommodation = get_problem("inverse_accommodation").known_limitations_file()
    assert known_limitations({"inverse_accommodation"}) == read_limitations(accommodation)
    assert known_limitations(set()) == () and len(known_limitations()) > len(read_limitations(accommodation))


def test_the_reports_environment_names_what_plugins_provided(plugin_run):
    run, _ = plugin_run
    environment = dict(pd.read_csv(run / "tables" / "environment.csv").itertuples(index=False))
    assert environment["provider: problem test_disc"] == "ocsuite-test-plugin 0.2.0"
    assert environment["provider: backend test-slow"] == "module tests.plugin_backends"
    assert not any(key.startswith("provider: ") and value.startswith("ocsuite ") for key, value in environment.items())
