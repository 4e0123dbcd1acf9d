"""Bad input: one clear line naming file, key and expectation; exit 2; nothing written."""

import re
from pathlib import Path

import pytest

from ocsuite.benchmarks.cli import main
from tests.conftest import BUNDLED, run_cli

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
