import math

import numpy as np
import pandas as pd
import pytest

from ocsuite.benchmarks.reporting.aggregates import aggregate_table, performance_profiles, shifted_geometric_mean


def frame():
    rows = []
    for inst, (ta, tb) in enumerate([(0.001, 0.002), (0.004, 0.002), (0.001, None)]):
        rows.append(dict(problem="p", instance=f"i{inst}", formulation="f", smoother="none", repeat=0, settings="default",
                         backend="a", status="optimal", verified=True, success=True, solve_time_s=ta, timeout_s=10.0))
        ok = tb is not None
        rows.append(dict(problem="p", instance=f"i{inst}", formulation="f", smoother="none", repeat=0, settings="default",
                         backend="b", status="optimal", verified=ok, success=ok, solve_time_s=tb if ok else 0.0005,
                         timeout_s=10.0))
    return pd.DataFrame(rows)


def test_shifted_geometric_mean():
    assert shifted_geometric_mean([0.002, 0.002], shift=0.001) == pytest.approx(0.002)
    # exp(mean(log(t + s))) - s, computed by hand for 1 ms and 9 ms with a 1 ms shift
    assert shifted_geometric_mean([0.001, 0.009], shift=0.001) == pytest.approx(math.sqrt(0.002 * 0.010) - 0.001)


def test_aggregates_count_false_successes_and_charge_failures():
    table = aggregate_table(frame()).set_index("backend")
    assert table.loc["b", "false_success_rate"] == pytest.approx(1 / 3)
    assert table.loc["a", "false_success_rate"] == 0.0
    # b's failure is charged the 10 s limit, so a is the best and b is far behind
    assert table.loc["a", "relative_to_best"] == 1.0
    assert table.loc["b", "shifted_geomean_s"] == pytest.approx((0.003 * 0.003 * 10.001) ** (1 / 3) - 0.001)


def _shares(profile, backend, settings="default"):
    return profile[(profile.backend == backend) & (profile.settings == settings)]["share"].tolist()


def test_performance_profiles():
    taus = np.array([1.0, 2.0, 100.0])
    profiles = performance_profiles(frame(), taus)
    assert list(profiles.columns) == ["settings", "backend", "tau", "share"]
    assert _shares(profiles, "a") == pytest.approx([2 / 3, 1.0, 1.0])
    assert _shares(profiles, "b") == pytest.approx([1 / 3, 2 / 3, 2 / 3])  # the failure never counts


def test_profiles_keep_settings_apart_and_reduce_repeats():
    """Two settings profiles of one backend are two curves, never one case counted twice;
    repeats are reduced to their median before the ratios."""
    base = frame()
    both = pd.concat([base, base.assign(settings="high_accuracy")], ignore_index=True)
    repeated = pd.concat([both, both.assign(repeat=1), both.assign(repeat=2, solve_time_s=both.solve_time_s * 50)],
                         ignore_index=True)
    profiles = performance_profiles(repeated, np.array([1.0, 2.0, 100.0]))
    assert profiles["share"].max() <= 1.0
    for settings in ("default", "high_accuracy"):
        assert _shares(profiles, "a", settings) == pytest.approx([2 / 3, 1.0, 1.0])
    # a case whose repeats mostly fail is a failure of that backend
    flaky = pd.concat([base, base.assign(repeat=1), base.assign(repeat=2)], ignore_index=True)
    flaky.loc[(flaky.backend == "a") & (flaky.instance == "i0") & (flaky.repeat > 0), ["success", "verified"]] = False
    assert _shares(performance_profiles(flaky, np.array([1.0, 1e6])), "a") == pytest.approx([1 / 3, 2 / 3])


def test_rows_that_were_not_attempted_do_not_count():
    extra = frame()
    skipped = extra[extra.backend == "a"].assign(smoother="ruckig", status="skipped", verified=False, success=False,
                                                 solve_time_s=float("nan"))
    missing = extra[extra.backend == "a"].assign(backend="c", status="unavailable", verified=False, success=False)
    table = aggregate_table(pd.concat([extra, skipped, missing], ignore_index=True)).set_index("backend")
    assert set(table.index) == {"a", "b"}
    assert table.loc["a", "rows"] == 3 and table.loc["a", "success_rate"] == 1.0
