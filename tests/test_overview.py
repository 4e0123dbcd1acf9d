"""The dashboard's overview and the summary lines a run prints: built from rows whose
numbers are known, so a wrong ratio, count or link shows."""

import re

import pandas as pd

from ocsuite.benchmarks.reporting import limitations, overview, summary


def _rows(problem, backend, settings, outcomes, time_s, status="optimal"):
    """One row per outcome: True (verified success), False (verified false), None (error)."""
    out = []
    for k, ok in enumerate(outcomes):
        out.append({"problem": problem, "backend": backend, "settings": settings, "instance": f"i{k}",
                    "formulation": "f", "status": status if ok is not None else "error",
                    "success": bool(ok), "verified": bool(ok), "solve_time_s": time_s, "timeout_s": 10.0,
                    "message": ""})
    return out


def frame() -> pd.DataFrame:
    return pd.DataFrame(
        _rows("p1", "fast", "default", [True, True], 0.001)
        + _rows("p1", "slow", "default", [True, True], 0.009)
        + _rows("p1", "liar", "default", [True, False], 0.001)  # one reported success the model refuses
        + _rows("p2", "slow", "default", [None, True], 0.001)
        + _rows("p2", "fast", "default", [True], 0.001, status="skipped")
        + _rows("p1", "fast", "high_accuracy", [True], 0.002))


def test_cells_ratio_to_the_best_backend_of_the_same_problem_and_settings():
    cells = overview.cells(frame()).set_index(["settings", "problem", "backend"])
    # shifted geometric means with the 1 ms shift: fast 1 ms, slow 9 ms -> (10 - 1) / (2 - 1) ... as ratios
    assert cells.loc[("default", "p1", "fast"), "relative_to_best"] == 1.0
    assert abs(cells.loc[("default", "p1", "slow"), "relative_to_best"] - 9.0) < 1e-9
    assert cells.loc[("default", "p1", "liar"), "false_successes"] == 1
    assert cells.loc[("default", "p1", "liar"), "success_rate"] == 0.5
    assert ("default", "p2", "fast") not in cells.index  # skipped rows are no attempt
    assert cells.loc[("high_accuracy", "p1", "fast"), "relative_to_best"] == 1.0  # its own settings' best


def test_overview_cells_open_the_problem_with_its_backend_and_settings():
    page = overview.overview_html(frame(), pd.DataFrame())
    links = re.findall(r'<td class="cell (\w+)"><a href="([^"]+)"', page)
    assert ("good", "#problem=p1&settings=default&backend=fast") in links
    assert ("mixed", "#problem=p1&settings=default&backend=liar") in links
    assert sum(1 for _ in re.finditer(r'class="cell none"', page)) == 2  # liar on p2, and fast on p2 (skipped) in default
    assert ">50% x140, 1 false</a>" in page  # its failure charged the 10 s limit: sqrt(2 ms x 10.001 s) - 1 ms over 1 ms


def test_summary_names_false_successes_and_counts_known_limitations(monkeypatch):
    rows = frame()
    assert summary.success_line(rows) == ("7 of 9 attempted rows successful (77.8%), 1 false success (liar 1); "
                                          "1 not attempted (skipped 1)")
    known = ({"id": "k", "problems": ["p2"], "backends": ["slow"], "cause": "solver", "explanation": "x",
              "evidence": "y"},)
    monkeypatch.setattr(limitations, "known_limitations", lambda _names: known)
    assert summary.limitations_line(rows) == ("1 of the 2 failed rows are known limitations, each with its cause; "
                                              "1 not triaged: the report's \"Known limitations\", tables/known-limitations.csv")
    assert summary.limitations_line(rows[rows["backend"] == "fast"]) is None
