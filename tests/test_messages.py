"""A failure's whole text is kept: in the row's message up to MESSAGE_LIMIT characters, and
past it in the case's artifacts, which the message names."""

import re

import pandas as pd
import pytest

from ocsuite.benchmarks.running.records import MESSAGE_LIMIT
from ocsuite.benchmarks.running.worker import _error_text
from tests.conftest import BUNDLED, run_cli
from tests.plugin_backends import error_text


def test_an_exceptions_whole_text_follows_its_summary():
    assert _error_text(ValueError("one line")) == "ValueError: one line"
    assert _error_text(RuntimeError("first\nsecond\n")) == "RuntimeError: first\nsecond"
    nested = "Error in Function::call for 'solver' [BonminInterface] at .../function.cpp:1458:\n  at x.cpp:1\nUncaught error in Bonmin"
    assert _error_text(RuntimeError(nested)) == f"RuntimeError: Uncaught error in Bonmin\nRuntimeError: {nested}"


@pytest.mark.slow
def test_a_multiline_failure_is_kept_whole(tmp_path):
    out = tmp_path / "run"
    proc = run_cli("run", "--problem-file", str(BUNDLED), "--instance", "centre-max-stiffness-full", "--smoother", "none",
                   "--backend", "test-error-short,test-error-long", "--out", str(out), plugins="tests.plugin_backends")
    assert proc.returncode == 0, proc.stderr
    for table in (pd.read_parquet(out / "results.parquet"), pd.read_csv(out / "results.csv")):
        rows = table.set_index("backend")
        assert set(rows["status"]) == {"error"}
        short, long = f"RuntimeError: {error_text(5)}", f"RuntimeError: {error_text(100)}"
        assert len(short) <= MESSAGE_LIMIT < len(long)
        assert rows.loc["test-error-short", "message"] == short
        kept = rows.loc["test-error-long", "message"]
        found = re.fullmatch(r"(.*)\.\.\. \(full text in (artifacts/[0-9a-f]{16}\.message\.txt)\)", kept, re.S)
        assert found and found[1] == long[:MESSAGE_LIMIT]
        assert (out / found[2]).read_text() == long
    # the report quotes the first line of the most common message
    limitations = pd.read_csv(out / "tables" / "known-limitations.csv").set_index("backend")
    assert limitations.loc["test-error-long", "evidence"].endswith("most common message: RuntimeError: the solver failed on purpose")
