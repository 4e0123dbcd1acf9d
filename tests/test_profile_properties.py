"""Property tests of the performance profiles (Hypothesis): on any run, every share is in
[0, 1], no curve ever falls as tau grows, and the share at tau = 1 is each backend's share
of wins, so the backend that wins most cases leads there."""

import pytest
import numpy as np
import pandas as pd
from hypothesis import given, settings
from hypothesis import strategies as st

from ocsuite.benchmarks.reporting.aggregates import performance_profiles

pytestmark = pytest.mark.slow  # subprocess runs of whole suites or many cases: the full tier only

TAUS = np.logspace(0, 3, 31)
BACKENDS = ["a", "b", "c", "d"]
# a row: solve time on a coarse grid (ties happen), success, and whether the backend ran the case
times = st.sampled_from([1e-4, 2e-4, 5e-4, 1e-3, 3e-3, 1e-2, 0.1, 1.0])
cell = st.tuples(times, st.booleans(), st.booleans())


@st.composite
def runs(draw, every_backend_runs_every_case: bool = False):
    cases = draw(st.integers(1, 12))
    repeats = draw(st.integers(1, 3))
    rows = []
    for case in range(cases):
        for settings_name in ("default", "high_accuracy"):
            for backend in BACKENDS:
                for repeat in range(repeats):
                    t, ok, ran = draw(cell)
                    if not ran and not every_backend_runs_every_case:
                        continue
                    rows.append(dict(problem="p", instance=f"i{case}", formulation="f", settings=settings_name,
                                     smoother="none", repeat=repeat, backend=backend,
                                     status="optimal" if ok else "error", verified=ok, success=ok, solve_time_s=t))
    if not rows:
        rows.append(dict(problem="p", instance="i0", formulation="f", settings="default", smoother="none", repeat=0,
                         backend="a", status="optimal", verified=True, success=True, solve_time_s=1e-3))
    return pd.DataFrame(rows)


@settings(max_examples=150, deadline=None)
@given(runs())
def test_shares_are_fractions_and_never_fall(frame):
    profile = performance_profiles(frame, TAUS)
    assert ((profile["share"] >= 0) & (profile["share"] <= 1)).all()
    for _, curve in profile.groupby(["settings", "backend"]):
        assert np.all(np.diff(curve.sort_values("tau")["share"].to_numpy()) >= 0)


@settings(max_examples=150, deadline=None)
@given(runs(every_backend_runs_every_case=True))
def test_share_at_one_is_the_share_of_wins(frame):
    profile = performance_profiles(frame, TAUS)
    for settings_name, rows in frame.groupby("settings"):
        medians = (rows["solve_time_s"].where(rows["success"], np.inf)
                   .groupby([rows["instance"], rows["backend"]]).median().unstack())
        best = medians.min(axis=1)
        wins = {b: int(((medians[b] == best) & np.isfinite(best)).sum()) for b in medians.columns}
        at_one = {b: _share_at_one(profile, settings_name, b) for b in medians.columns}
        for backend in medians.columns:
            assert at_one[backend] == wins[backend] / len(medians)
        most = max(wins.values())
        leaders = {b for b, w in wins.items() if w == most}
        assert {b for b, s in at_one.items() if s == max(at_one.values())} == leaders


def _share_at_one(profile, settings_name, backend):
    rows = profile[(profile.settings == settings_name) & (profile.backend == backend) & (profile.tau == 1.0)]
    return float(rows["share"].iloc[0])
