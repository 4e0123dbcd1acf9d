"""Settings profiles: every backend maps every profile in its family's table, each paired
with the verification tolerance it is judged at; repeats of a case start from one state."""

import math

import pandas as pd
import pytest

from ocsuite import registry
from ocsuite.backend import SETTINGS
from tests.conftest import run_cli

BACKENDS = sorted(registry.backends().items())


@pytest.mark.parametrize("name,backend", BACKENDS, ids=[n for n, _ in BACKENDS])
def test_every_backend_maps_every_profile(name, backend):
    assert set(backend.profiles) == set(SETTINGS), f"{name}: its family's table must list every profile"
    for settings in SETTINGS:
        assert backend.options_key in backend.profiles[settings].options, f"{name}: no options for {settings}"
        assert isinstance(backend.options(settings), dict)
        scale = backend.tolerance_scale(settings)
        assert math.isfinite(scale) and scale > 0
    # the stricter profile is judged at least as strictly
    assert backend.tolerance_scale("high_accuracy") <= backend.tolerance_scale("default")


def test_tunable_backends_tighten_high_accuracy():
    """Where a backend has tolerances to set, high_accuracy sets them (qpOASES, quadprog and
    the controllers have none)."""
    untunable = {"casadi-qpoases", "qpsolvers-quadprog", *(n for n, b in BACKENDS if "control" in b.kinds)}
    for name, backend in BACKENDS:
        if name not in untunable:
            assert backend.options("high_accuracy") != backend.options("default"), name


@pytest.mark.slow
def test_osqp_repeats_start_from_one_state(tmp_path):
    """OSQP solves cold: every repeat of a case takes the same iterations and gets the same verdict."""
    out = tmp_path / "run"
    proc = run_cli("run", "--problem", "inverse_accommodation", "--backend", "osqp", "--repeats", "3",
                   "--smoother", "none", "--no-report", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    frame = pd.read_parquet(out / "results.parquet")
    assert len(frame) >= 27 and not frame["warm_start"].any()
    per_case = frame.groupby("instance").agg(iterations=("iterations", "nunique"), verified=("verified", "nunique"),
                                             objective=("objective", "nunique"), repeats=("repeat", "count"))
    assert (per_case["repeats"] == 3).all()
    assert (per_case[["iterations", "verified", "objective"]] == 1).all().all()
    assert (frame.loc[frame["status"] != "optimal", "message"] != "").all()
    assert (frame.loc[~frame["success"], "message"] != "").all()
