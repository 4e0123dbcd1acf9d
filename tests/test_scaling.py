"""Cost against size: the rows' size columns, the slopes the report fits, the scaling suite."""

import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from ocsuite.benchmarks.reporting.scaling import scaling_blocks, slope_rows


def _frame(exponent: float, sizes=(10.0, 100.0, 1000.0), repeats: int = 3, noise: float = 0.0) -> pd.DataFrame:
    rng = np.random.default_rng(0)
    rows = []
    for size in sizes:
        for repeat in range(repeats):
            rows.append({"problem": "p", "formulation": "f", "backend": "b", "settings": "default", "size": size,
                         "repeat": repeat, "success": True, "build_time_s": 1e-3 * size if repeat == 0 else 0.0,
                         "solve_time_s": 1e-6 * size ** exponent * math.exp(noise * rng.standard_normal()),
                         "iterations": 20, "peak_rss_mb": 100.0})
    return pd.DataFrame(rows)


def test_the_slope_of_a_power_law_is_its_exponent_between_each_pair_of_sizes_and_overall():
    slopes = slope_rows(_frame(1.5)).set_index("measure")
    solve = slopes.loc["solve time (s)"]
    assert solve["consecutive_slopes"] == "1.50, 1.50" and solve["slope"] == pytest.approx(1.5)
    assert solve["sizes"] == "10, 100, 1000" and solve["points"] == 9
    assert slopes.loc["build time (s)", "slope"] == pytest.approx(1.0)  # one build a size: repeat 0's
    assert slopes.loc["iterations", "slope"] == pytest.approx(0.0, abs=1e-12)


def test_the_interval_comes_from_the_repeats_and_holds_the_exponent():
    solve = slope_rows(_frame(2.0, noise=0.2)).set_index("measure").loc["solve time (s)"]
    assert solve["slope_low"] < 2.0 < solve["slope_high"] and solve["slope_high"] - solve["slope_low"] < 0.5
    exact = slope_rows(_frame(2.0)).set_index("measure").loc["solve time (s)"]
    assert exact["slope_high"] - exact["slope_low"] < 1e-9


def test_failed_rows_and_a_single_size_give_no_slope():
    frame = _frame(1.0)
    frame.loc[frame["size"] == 1000.0, "success"] = False
    assert slope_rows(frame).set_index("measure").loc["solve time (s)", "sizes"] == "10, 100"
    one = frame[frame["size"] == 10.0]
    assert slope_rows(one).empty and scaling_blocks(one) == []
    assert scaling_blocks(frame.drop(columns="size")) == []  # a run from before sizes were recorded


@pytest.mark.slow
def test_the_scaling_suite_is_bundled_and_not_the_default():
    listed = subprocess.run([sys.executable, "-m", "ocsuite", "list", "--suites"], capture_output=True, text=True, timeout=300)
    assert listed.returncode == 0, listed.stderr
    line = next(ln for ln in listed.stdout.splitlines() if ln.strip().startswith("scaling"))
    assert "Cost against problem size" in line and int(line.split()[1]) > 100


@pytest.mark.slow
def test_rows_record_the_problem_size_and_the_formulation_counts(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "ocsuite", "run", "--problem-file", "inverse_accommodation.toml",
                           "--instance", "random-n3/seed=200", "--backend", "qpsolvers-daqp", "--smoother", "none",
                           "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    frame = pd.read_parquet(out / "results.parquet")
    assert (frame["size"] == 3.0).all()  # the matrix order n
    assert (frame["variables"] == 9).all()  # its n^2 entries
    assert (frame["constraints"] >= 0).all() and (frame["nonzeros"] >= 0).all()


def test_the_exhaustive_schedule_declines_a_horizon_whose_plans_do_not_fit():
    from ocsuite.problems import get_problem
    from ocsuite.problems.instances import bundled_file, load_instance_file
    from ocsuite.registry import get_backend

    problem = get_problem("impulse_scheduling")
    instances = {i.name: i for i in load_instance_file(bundled_file("impulse_scheduling.toml"))}
    dp, highs = get_backend("optimal-schedule-dp"), get_backend("optimal-schedule-highs")
    short = problem.build(instances["horizon-2"], "closed-loop")
    long = problem.build(instances["horizon-8"], "closed-loop")
    assert dp.skip(short) is None and highs.skip(long) is None
    reason = dp.skip(long)
    assert reason is not None and "plans over 8 periods" in reason


def test_the_history_watches_the_slope_of_solve_time_against_size():
    """A run summary carries the slope; a step from linear to quadratic growth is a change."""
    from ocsuite.benchmarks.comparing.history import changes
    from ocsuite.benchmarks.reporting.scaling import solve_slopes

    assert solve_slopes(_frame(1.5))["solve_time_slope"].iloc[0] == pytest.approx(1.5)
    runs = []
    for k, slope in enumerate([1.0, 1.02, 0.98, 1.01, 2.0, 1.99, 2.01, 2.0]):
        runs.append({"run_id": f"r{k}", "started_utc": f"2026-01-0{k + 1}T00:00:00Z", "git_commit": f"c{k}", "git_dirty": False,
                     "suite": "scaling", "problem": "p", "settings": "default", "backend": "b", "rows": 9,
                     "success_rate": 1.0, "false_success_rate": 0.0, "shifted_geomean_s": 0.1, "solve_time_slope": slope})
    found = changes(pd.DataFrame(runs))
    steps = found[found["metric"] == "slope"]
    assert len(steps) == 1 and steps.iloc[0]["run_id"] == "r4" and steps.iloc[0]["after"] == pytest.approx(2.0, abs=0.02)
    assert found[found["metric"] != "slope"].empty
    assert changes(pd.DataFrame(runs).drop(columns="solve_time_slope")).empty  # a history from before the column
