"""Bad input: one clear line naming file, key and expectation; exit 2; nothing written."""

import os
import re
from pathlib import Path

import pytest

from ocsuite.benchmarks.cli import main
from ocsuite.errors import InputError
from tests.conftest import BUNDLED, REPO, run_cli

GOOD = BUNDLED.read_text()


def write(tmp_path: Path, text: str, name: str = "bad.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def run_main(capsys, *args):
    code = main(list(args))
    captured = capsys.readouterr()
    return code, captured.err


def check_refused(capsys, tmp_path, args, *expected):
    out = tmp_path / "run"
    code, err = run_main(capsys, "run", *args, "--out", str(out))
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for text in expected:
        assert text in lines[0], lines[0]
    assert not out.exists()
    return lines[0]


CASES = {
    "unknown key": (GOOD.replace("max_extension_mm = 100.0", "max_extension_mm = 100.0\nmax_extnsion = 3"),
                    ["robot.max_extnsion", "unknown key", "expected one of"]),
    "wrong type": (GOOD.replace("max_extension_mm = 100.0", 'max_extension_mm = "100"'),
                   ["robot.max_extension_mm", "expected number", "str"]),
    "nan": (GOOD.replace("side_distance_mm = 254.0", "side_distance_mm = nan"),
            ["robot.side_distance_mm", "finite"]),
    "reversed slider range": (GOOD.replace("slider_range_mm = [40.0, 320.0]", "slider_range_mm = [320.0, 40.0]"),
                              ["robot.slider_range_mm", "reversed range"]),
    "reversed grid": (GOOD.replace("x = [-100.0, 100.0, 5]", "x = [100.0, -100.0, 5]"),
                      ["grid_mm.x", "reversed range"]),
    "unknown objective": (GOOD.replace('objective = "isotropic"', 'objective = "isotropy"', 1),
                          ["instance[0].objective", "'isotropic'", "'isotropy'"]),
    "negative spring rate": (GOOD.replace("[0.046, 0.055, 0.088]", "[0.046, -0.055, 0.088]"),
                             ["robot.spring_rate_N_per_mm[1]", "> 0"]),
    "initial slider out of range": (GOOD.replace("[[200.0, 180.0],", "[[400.0, 180.0],"),
                                    ["initial_sliders_mm[0][0]", "[40.0, 320.0]"]),
    "point outside": (GOOD.replace("point_mm = [60.0, 0.0]", "point_mm = [600.0, 0.0]"),
                      ["instance[5]", "outside"]),
    "not toml": ("problem = [", ["not valid TOML"]),
    "unknown problem": (GOOD.replace('problem = "stiffness_shaping"', 'problem = "stiffness"'),
                        ["problem: expected one of 'accommodation_region'", "'stiffness_shaping'"]),
}


@pytest.mark.parametrize("label", sorted(CASES))
def test_bad_instance_file(capsys, tmp_path, label):
    text, expected = CASES[label]
    path = write(tmp_path, text)
    line = check_refused(capsys, tmp_path, ["--problem-file", str(path)], str(path), *expected)
    assert line.startswith("ocsuite: error: ")


def test_missing_problem_file(capsys, tmp_path):
    check_refused(capsys, tmp_path, ["--problem-file", str(tmp_path / "nope.toml")], "nope.toml", "file not found")


def test_unknown_backend_argument(capsys, tmp_path):
    check_refused(capsys, tmp_path, ["--backend", "casadi-ipopt,casadi-snopt"], "--backend", "'casadi-snopt'", "expected one of")


def test_unknown_backend_in_suite_file(capsys, tmp_path):
    suite = write(tmp_path, f'name = "x"\n[[entry]]\nproblem_file = "{BUNDLED}"\nbackends = ["ipopt"]\n', "suite.toml")
    check_refused(capsys, tmp_path, ["--suite", str(suite)], "entry[0].backends", "'ipopt'", "casadi-ipopt")


def test_unknown_suite_key(capsys, tmp_path):
    suite = write(tmp_path, f'name = "x"\nrepeat = 2\n[[entry]]\nproblem_file = "{BUNDLED}"\n', "suite.toml")
    check_refused(capsys, tmp_path, ["--suite", str(suite)], "repeat", "unknown key")


def test_unknown_suite_name(capsys, tmp_path):
    check_refused(capsys, tmp_path, ["--suite", "nightlyy"], "--suite", "'nightlyy'", "smoke")


@pytest.mark.parametrize("args, text", [
    (["--jobs", "0"], "--jobs"), (["--repeats", "0"], "--repeats"), (["--timeout", "-1"], "--timeout"),
    (["--timeout", "inf"], "--timeout"), (["--backend", ","], "--backend: expected a non-empty name"),
    (["--suite", ""], "--suite"),
    (["--settings", "fast"], "--settings"), (["--instance", "no-such-*"], "matches no case"),
])
def test_bad_arguments(capsys, tmp_path, args, text):
    check_refused(capsys, tmp_path, args, text)


def test_command_line_error_is_one_line_without_traceback(tmp_path):
    bad = write(tmp_path, GOOD.replace("max_extension_mm = 100.0", "max_extension_mm = -1.0"))
    proc = run_cli("run", "--problem-file", str(bad), "--out", str(tmp_path / "run"))
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert re.fullmatch(r"ocsuite: error: .*robot\.max_extension_mm: expected a value > 0, got -1\.0\n", proc.stderr)
    assert not (tmp_path / "run").exists()
    usage = run_cli("run", "--jobs", "two")
    assert usage.returncode == 2 and len(usage.stderr.strip().splitlines()) == 1
    assert usage.stderr.startswith("ocsuite: error: argument --jobs")


def test_out_inside_a_file_is_refused(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, err = run_main(capsys, "run", "--instance", "centre-max-stiffness-full", "--backend", "casadi-ipopt",
                         "--out", str(blocker / "sub"))
    assert code == 2 and "is (inside) a file" in err and len(err.strip().splitlines()) == 1


def test_resume_refuses_selection_options(capsys, tmp_path):
    code, err = run_main(capsys, "run", "--resume", str(tmp_path), "--backend", "casadi-ipopt")
    assert code == 2 and err.startswith("ocsuite: error: --resume: expected no --backend")


def test_same_instance_name_in_two_files_is_refused(capsys, tmp_path):
    copy = write(tmp_path, GOOD, "copy.toml")
    code, err = run_main(capsys, "run", "--problem-file", str(BUNDLED), "--problem-file", str(copy),
                         "--instance", "centre-max-stiffness-full", "--backend", "casadi-ipopt", "--out", str(tmp_path / "run"))
    assert code == 2 and "also in" in err and not (tmp_path / "run").exists()


def test_not_utf8_and_report_on_a_non_run(capsys, tmp_path):
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"problem = \"\xff\xfe\"\n")
    code, err = run_main(capsys, "run", "--problem-file", str(binary), "--out", str(tmp_path / "run"))
    assert code == 2 and "not valid TOML" in err
    code, err = run_main(capsys, "report", str(tmp_path))
    assert code == 2 and "not a run directory" in err


PLANNING = (REPO / "problems" / "cable_robot" / "slider_planning.toml").read_text()
IMPULSE = (REPO / "problems" / "friction" / "impulse_scheduling.toml").read_text()
GRID = "grid_mm = { x = [-100.0, 100.0, 5], y = [-100.0, 100.0, 5] }"


@pytest.mark.parametrize("text, expected", [
    (GOOD.replace(GRID, "grid_mm = { x = [-100.0, 100.0, 10000], y = [-100.0, 100.0, 1000] }"),
     ["instance[8].grid_mm: 10000000 instances, more than the limit of 200000 instances per instance file",
      "--max-instances N"]),
    (GOOD.replace(GRID, "grid_mm = { x = [-100.0, 100.0, 1e30], y = [-100.0, 100.0, 5] }"),
     ["instance[8].grid_mm", "more than the limit", "--max-instances N"]),
    (GOOD.replace(GRID, "grid_mm = { x = [-100.0, 100.0, 99999999999999999999], y = [-100.0, 100.0, 5] }"),
     ["instance[8].grid_mm.x[2]: expected an integer of at most 64 bits", "99999999999999999999"]),
    (PLANNING.replace("point_count = 36\n", "point_count = 100000000\n"),
     ["point_count: 100000000 points, more than the limit of 100000 points per instance", "--max-points N"]),
    (PLANNING.replace("point_count = 36\n", "point_count = 1e30\n"), ["point_count: expected integer, got float 1e+30"]),
    (IMPULSE.replace("draws = 20,", "draws = 1000000000,"),
     ["monte_carlo.draws", "more than the limit of 200000 instances per instance file", "--max-instances N"]),
    (IMPULSE.replace("draws = 20,", "draws = 20.0,"), ["monte_carlo.draws: expected integer, got float 20.0"]),
    ("problem = " + "[" * 5000 + "]" * 5000, ["nested too deeply; expected at most 32 levels"]),
    ("problem = " + "[" * 40 + "]" * 40, ["problem[0]", "nested too deeply"]),
    ('"odd\\nkey\\u001b[2J" = 1\n' + GOOD, ["unknown key", "odd\\nkey\\x1b[2J"]),
])
def test_counts_and_depths_past_the_limits_are_refused(capsys, tmp_path, text, expected):
    path = write(tmp_path, text)
    line = check_refused(capsys, tmp_path, ["--problem-file", str(path)], str(path), *expected)
    assert line.isprintable()


def test_the_limits_are_options_of_run(capsys, tmp_path):
    check_refused(capsys, tmp_path, ["--max-cases", "3"], "more than the limit of 3 cases per run", "--max-cases N")
    check_refused(capsys, tmp_path, ["--max-instances", "10", "--problem-file", str(BUNDLED)],
                  "instance[8].grid_mm: 25 instances, more than the limit of 10", "--max-instances N")
    check_refused(capsys, tmp_path, ["--max-points", "0"], "--max-points: expected a whole number >= 1, got 0")
    # raised, a file past the default limit plans
    from ocsuite.benchmarks.running.suite import Selection, plan_problem_files
    from ocsuite.problems.instances import Limits, using_limits

    big = write(tmp_path, PLANNING.replace("point_count = 36\n", "point_count = 200000\n"), "big.toml")
    with pytest.raises(InputError, match="points per instance"):
        plan_problem_files([str(big)], Selection(instances=["circle-36"]))
    with using_limits(Limits(points=200_000)):
        assert plan_problem_files([str(big)], Selection(instances=["circle-36"], backends=["casadi-ipopt"])).cases


@pytest.mark.slow
def test_every_bundled_suite_plans_within_the_default_limits():
    from ocsuite.benchmarks.running.suite import SUITE_DIR, Selection, plan_suite

    for suite in sorted(SUITE_DIR.glob("*.toml")):
        assert plan_suite(str(suite), Selection()).cases


def _unwritable(monkeypatch, blocked: Path) -> None:
    """What a read-only directory does to a non-root user (root may write anywhere)."""
    mkdir, write_text = Path.mkdir, Path.write_text

    def refuse(path: Path):
        if blocked in (path, *path.parents):
            raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(Path, "mkdir", lambda self, *a, **k: (refuse(self), mkdir(self, *a, **k))[1])
    monkeypatch.setattr(Path, "write_text", lambda self, *a, **k: (refuse(self), write_text(self, *a, **k))[1])


def test_unwritable_out_directories_are_one_line(capsys, monkeypatch, tmp_path):
    blocked = tmp_path / "read-only"
    _unwritable(monkeypatch, blocked)
    code, err = run_main(capsys, "run", "--instance", "centre-max-stiffness-full", "--backend", "casadi-ipopt",
                         "--smoother", "none", "--out", str(blocked / "run"))
    assert code == 2 and err == f"ocsuite: error: {blocked / 'run'}: cannot be read or written (Permission denied)\n"
    assert not blocked.exists()
    code, err = run_main(capsys, "report", str(REPO / "results" / "baseline"), "--out", str(blocked / "report"))
    assert code == 2 and err.startswith(f"ocsuite: error: {blocked / 'report'}") and len(err.splitlines()) == 1
    assert not blocked.exists()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_read_only_out_directory(tmp_path):
    blocked = tmp_path / "read-only"
    blocked.mkdir(mode=0o555)
    proc = run_cli("run", "--instance", "centre-max-stiffness-full", "--backend", "casadi-ipopt", "--smoother", "none",
                   "--out", str(blocked / "run"))
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1 and "Permission denied" in proc.stderr


def test_a_suite_name_is_the_bundled_suite_whatever_the_current_directory_holds(tmp_path):
    """``--suite nightly`` in a folder that holds something named ``nightly`` is still the
    bundled suite; a name with a / or the .toml suffix is a path."""
    from ocsuite.benchmarks.running.suite import SUITE_DIR, resolve_suite

    (tmp_path / "nightly").mkdir()
    (tmp_path / "smoke").write_text("not a suite")
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        assert resolve_suite("nightly") == SUITE_DIR / "nightly.toml"
        assert resolve_suite("smoke") == SUITE_DIR / "smoke.toml"
        with pytest.raises(InputError, match="is a directory"):
            resolve_suite("./nightly")
        with pytest.raises(InputError, match="suite file not found"):
            resolve_suite("other.toml")
    finally:
        os.chdir(cwd)
