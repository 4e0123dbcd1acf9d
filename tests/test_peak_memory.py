"""Peak resident memory per row (``peak_rss_mb``): measured per case by the worker, carried
by every repeat of the case, aggregated per backend and drawn on the dashboard; runs
written before the column still load."""

import json
import math

import jsonschema
import pytest

from ocsuite.benchmarks.reporting.aggregates import aggregate_table
from ocsuite.benchmarks.reporting.dashboard import memory_figure
from ocsuite.benchmarks.running import memory
from ocsuite.benchmarks.running.readers import read_results_table
from ocsuite.benchmarks.running.records import ROW_SCHEMA, Case, Row
from ocsuite.benchmarks.running.runner import run_local
from ocsuite.benchmarks.running.store import Instances, RunStore, load_results
from ocsuite.benchmarks.running.suite import case_id
from tests import plugin_backends

PLUGINS = "tests.plugin_backends"
INSTANCE = "centre-max-stiffness-full"


def _cases(inst, backend: str, count: int) -> list[Case]:
    return [Case(case_id=case_id(inst.problem, inst.name, "eq10", backend, "default", "none", k), suite="s",
                 problem=inst.problem, instance=inst.name, source=inst.source, formulation="eq10", backend=backend,
                 settings="default", smoother="none", repeat=k, seed=0, timeout_s=60.0, formulation_version="v")
            for k in range(count)]


@pytest.mark.skipif(not memory.reset_peak(), reason="the peak resident size cannot be reset here (no writable clear_refs)")
def test_each_row_has_its_cases_peak_and_a_big_array_raises_it(instances, tmp_path):
    """One worker runs the case whose solves hold a big array first, then a plain one: the
    plain case's peak is reset before it, so it is well below the big one's."""
    inst = instances[INSTANCE]
    big, plain = _cases(inst, "test-big-array", 2), _cases(inst, "casadi-ipopt", 2)
    store = RunStore.create(tmp_path / "run", big + plain, {}, {"run_id": "x"})
    stats = run_local(big + plain, store, Instances.given([inst]), jobs=1, plugins=[PLUGINS])
    store.close()
    assert stats.statuses == {"optimal": 4}
    frame, _ = load_results(store.dir)
    assert frame["peak_rss_mb"].dtype == float
    assert all(math.isfinite(v) and v > 0 for v in frame["peak_rss_mb"])
    by_backend = frame.groupby("backend")["peak_rss_mb"]
    assert (by_backend.nunique() == 1).all()  # every repeat carries its case's value
    big_peak, plain_peak = by_backend.min()["test-big-array"], by_backend.max()["casadi-ipopt"]
    assert big_peak - plain_peak >= 100, (big_peak, plain_peak)
    assert big_peak >= plugin_backends.BIG_ARRAY_MB

    table = aggregate_table(frame).set_index("backend")
    assert {"peak_rss_mb_median", "peak_rss_mb_max"} <= set(table.columns)
    assert table.loc["test-big-array", "peak_rss_mb_median"] == pytest.approx(big_peak)
    assert table.loc["casadi-ipopt", "peak_rss_mb_max"] == pytest.approx(plain_peak)
    rows = [json.loads(line) for line in (store.dir / "rows.jsonl").read_text().splitlines()]
    for row in rows:
        jsonschema.validate(row, ROW_SCHEMA)

    figure = memory_figure(frame, inst.problem, "default")
    assert [trace["meta"]["backend"] for trace in figure["data"]] == ["casadi-ipopt", "test-big-array"]
    assert [len(trace["y"]) for trace in figure["data"]] == [1, 1]  # one point per case, not per repeat
    assert figure["data"][1]["y"][0] == pytest.approx(big_peak, rel=1e-3)


def test_the_worker_reads_the_peak_after_the_timed_solves(instances, monkeypatch):
    """Reset before the case's setup, read once after its last timed solve (never inside one)
    and before the answers are verified."""
    from ocsuite import registry
    from ocsuite.benchmarks.running.worker import Cache, run_repeats
    from ocsuite.problems import get_problem

    events = []
    monkeypatch.setattr(memory, "reset_peak", lambda: events.append("reset") or True)
    monkeypatch.setattr(memory, "peak_rss_mib", lambda was_reset: events.append(f"read {was_reset}") or 123.5)
    monkeypatch.setattr(plugin_backends, "record_event", events.append)
    monkeypatch.setitem(registry._BACKENDS, "test-recording", plugin_backends.RecordingBackend())
    problem = get_problem("stiffness_shaping")
    verify = problem.verify
    monkeypatch.setattr(problem, "verify", lambda *args: events.append("verify") or verify(*args))
    inst = instances[INSTANCE]
    rows = run_repeats(_cases(inst, "test-recording", 3), inst, Cache())
    assert events == ["reset", "build"] + ["solve"] * 4 + ["read True"] + ["verify"] * 3
    assert [r.peak_rss_mb for r in rows] == [123.5] * 3 and all(r.success for r in rows)


def test_without_a_resettable_peak_the_lifetime_peak_is_read(monkeypatch, tmp_path):
    monkeypatch.setattr(memory, "CLEAR_REFS", tmp_path / "no" / "clear_refs")
    monkeypatch.setattr(memory, "STATUS", tmp_path / "no" / "status")
    assert memory.reset_peak() is False
    resource = pytest.importorskip("resource")
    lifetime = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    expected = lifetime / 2**20 if memory.sys.platform == "darwin" else lifetime / 2**10
    assert memory.peak_rss_mib(False) == pytest.approx(expected, rel=0.05)
    assert memory.peak_rss_mib(True) == pytest.approx(expected, rel=0.05)  # no status file to read either


def test_the_peak_is_read_from_vm_hwm_after_a_reset(monkeypatch, tmp_path):
    status = tmp_path / "status"
    status.write_text("Name:\tpython\nVmPeak:\t 999999 kB\nVmHWM:\t  204800 kB\nVmRSS:\t  1024 kB\n")
    monkeypatch.setattr(memory, "STATUS", status)
    assert memory.peak_rss_mib(True) == 200.0


def test_rows_written_before_the_column_still_load(instances, tmp_path):
    case = _cases(instances[INSTANCE], "casadi-ipopt", 1)[0]
    store = RunStore.create(tmp_path / "old", [case], {}, {"run_id": "old"})
    record = Row.for_case(case).to_record()
    del record["peak_rss_mb"]  # as a run of this schema version written before the column
    record.update(status="optimal", verified=True, success=True, solve_time_s=0.01, wall_time_s=0.02)
    jsonschema.validate(record, ROW_SCHEMA)
    store.append(record)
    store.close()
    store.release()
    frame, _ = load_results(store.dir)
    assert len(frame) == 1 and frame["success"].all()
    assert "peak_rss_mb" not in frame or frame["peak_rss_mb"].isna().all()
    table = aggregate_table(frame)
    assert math.isnan(table["peak_rss_mb_median"].iloc[0]) and math.isnan(table["peak_rss_mb_max"].iloc[0])
    assert memory_figure(frame, case.problem, "default") is None
    table = aggregate_table(read_results_table(store.dir / "results.parquet"))
    assert table["rows"].tolist() == [1] and table[["peak_rss_mb_median", "peak_rss_mb_max"]].isna().all(axis=None)
