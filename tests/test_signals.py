"""A run that did not finish never exits 0: signals with every inherited disposition, two
signals in a row, an interrupt while planning, and an incomplete run whatever the path."""

import json
import signal
import subprocess
import sys
import time

import pytest

from tests.conftest import REPO, run_cli
from tests.test_run_directory import ENV, PLUGINS, SLOW, case_ids, planned, wait_for_rows

pytestmark = pytest.mark.slow  # subprocess runs of whole suites or many cases: the full tier only

PLAN = """problem = "impulse_scheduling"
[defaults]
plant = { F_s = 2.0, F_C = 1.0, sigma_0 = 4.5e5, sigma_1 = 12000.0, F_v = 0.4, v_s = 0.001, v_d = 0.0004, mass = 1.0 }
horizon_s = 0.5
controller = { sample_rate_hz = 2000.0, impulse_period_s = 0.01, width_increment_s = 0.001, pulse_height = 3.0, k_pwm = 32000.0, kp = 1000.0, ki = 1000.0, kd = 100.0 }
[[instance]]
name = "many"
monte_carlo = { draws = 400000, seed = 1, friction_spread = 0.1, step_range = [0.0005, 0.002] }
"""


def start(*args: str, ignore_sigint: bool = False) -> subprocess.Popen:
    """The command as a CI step may start it: with SIGINT ignored from the start (a
    background job of a non-interactive shell), or not."""
    def ignored():
        signal.signal(signal.SIGINT, signal.SIG_IGN)

    return subprocess.Popen([sys.executable, "-m", "ocsuite", *args], cwd=REPO, env=ENV, start_new_session=True,
                            preexec_fn=ignored if ignore_sigint else None,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _info(out):
    return json.loads((out / "run.json").read_text())


@pytest.mark.parametrize("signum, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_run_started_with_sigint_ignored_stops_non_zero_and_resumes(tmp_path, signum, code):
    out = tmp_path / "run"
    proc = start(*SLOW, "--out", str(out), ignore_sigint=True)
    wait_for_rows(out, 2, proc)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert "Traceback" not in err and f"finish with: ocsuite run --resume {out}" in err
    info = _info(out)
    assert info["complete"] is False and info["cases_planned"] == 10 and info["cases_done"] < 10
    finish = run_cli("run", "--resume", str(out), plugins=PLUGINS)
    assert finish.returncode == 0, finish.stderr
    ids = case_ids(out)
    assert len(ids) == len(set(ids)) == 10 and set(ids) == planned(out) and _info(out)["complete"] is True


def test_two_signals_in_a_row_leave_an_incomplete_run_and_no_temporary_file(tmp_path):
    out = tmp_path / "run"
    proc = start(*SLOW, "--out", str(out), ignore_sigint=True)
    before = wait_for_rows(out, 2, proc)
    proc.send_signal(signal.SIGTERM)
    time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode in (130, 143), err  # the second signal's, or the first's if the run was out already
    assert "Traceback" not in err and f"ocsuite run --resume {out}" in err
    info = _info(out)
    assert info["complete"] is False and info["cases_planned"] == 10
    assert not list(out.glob("*.tmp"))
    assert (out / "rows.jsonl").read_text().splitlines(keepends=True)[:len(before)] == before


def test_an_interrupt_while_planning_writes_nothing(tmp_path):
    plan = tmp_path / "plan.toml"
    plan.write_text(PLAN)
    out = tmp_path / "run"
    proc = start("run", "--problem-file", str(plan), "--max-instances", "1000000", "--max-cases", "10000000",
                 "--backend", "pid-impulse", "--out", str(out))
    time.sleep(4)  # the 400 000 draws take longer than that to plan
    assert proc.poll() is None
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and err == "ocsuite: interrupted while planning; nothing written\n", err
    assert not out.exists()


def test_an_incomplete_run_never_exits_0(tmp_path, monkeypatch, capsys):
    """Whatever the path to the end of ``cmd_run`` (here an executor that stops half-way
    without a signal), a run not complete exits with status 3 and says how to finish it."""
    from ocsuite.benchmarks import cli
    from ocsuite.benchmarks.running import runner

    real = runner.run_local

    def half(cases, store, instances, **kwargs):
        return real(cases[: len(cases) // 2], store, instances, **kwargs)

    monkeypatch.setattr(runner, "run_local", half)
    monkeypatch.setenv("OCSUITE_PLUGINS", "")
    out = tmp_path / "run"
    from ocsuite.problems.instances import bundled_file

    code = cli.main(["run", "--problem-file", str(bundled_file("inverse_accommodation.toml")), "--instance", "paper-*", "--backend", "scipy-lsq",
                     "--smoother", "none", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == cli.INCOMPLETE == 3
    info = _info(out)
    done, planned_count = info["cases_done"], info["cases_planned"]
    assert 0 < done < planned_count
    assert f"ocsuite: the run is incomplete: {done} of {planned_count} cases have a row; finish with: ocsuite run --resume {out}" in err
    assert _info(out)["complete"] is False


def test_more_jobs_than_solver_groups_are_capped(tmp_path):
    proc = run_cli("run", "--problem", "inverse_accommodation", "--instance", "paper-eq20", "--backend", "scipy-lsq",
                   "--smoother", "none", "--jobs", "64", "--out", str(tmp_path / "run"))
    assert proc.returncode == 0, proc.stderr
    assert "--jobs 64: capped at 1, the number of solver groups left to run" in proc.stderr
    assert "is above this machine's" in proc.stderr
    assert _info(tmp_path / "run")["workers"] == 1


def test_a_resume_by_another_version_says_so_and_records_both(tmp_path):
    from ocsuite import __version__
    from ocsuite.problems.instances import bundled_file

    out = tmp_path / "run"
    args = ["run", "--problem-file", str(bundled_file("inverse_accommodation.toml")), "--instance", "paper-eq20",
            "--backend", "scipy-lsq,qpsolvers-daqp", "--smoother", "none"]
    assert run_cli(*args, "--out", str(out)).returncode == 0
    info = _info(out)
    info["ocsuite_version"] = "0.0.1"
    (out / "run.json").write_text(json.dumps(info))
    rows = (out / "rows.jsonl").read_text().splitlines(keepends=True)
    (out / "rows.jsonl").write_text("".join(rows[:1]))
    proc = run_cli("run", "--resume", str(out))
    assert proc.returncode == 0, proc.stderr
    assert f"resuming a run made by ocsuite 0.0.1 with ocsuite {__version__}" in proc.stderr
    info = _info(out)
    assert info["ocsuite_version"] == "0.0.1" and info["resumed"][-1]["ocsuite_version"] == __version__
    assert info["complete"] is True


def test_a_failed_write_stops_the_run_with_one_line_and_its_resume_command(tmp_path, monkeypatch, capsys):
    import errno

    from ocsuite.benchmarks import cli
    from ocsuite.benchmarks.running import store
    from ocsuite.problems.instances import bundled_file

    real = store.RunStore.append
    calls = []

    def append(self, row):
        calls.append(row)
        if len(calls) == 2:
            raise store.WriteFailed(self.dir / "rows.jsonl", OSError(errno.ENOSPC, "No space left on device"))
        return real(self, row)

    monkeypatch.setattr(store.RunStore, "append", append)
    monkeypatch.setenv("OCSUITE_PLUGINS", "")
    out = tmp_path / "run"
    code = cli.main(["run", "--problem-file", str(bundled_file("inverse_accommodation.toml")), "--instance", "paper-*",
                     "--backend", "scipy-lsq", "--smoother", "none", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 3
    assert err.strip().splitlines()[-1] == (
        f"ocsuite: error: {out / 'rows.jsonl'}: cannot be written (No space left on device); the run stopped at its first "
        f"failed write; finish with: ocsuite run --resume {out}")
    assert len((out / "rows.jsonl").read_text().splitlines()) == 1 and _info(out)["complete"] is False
