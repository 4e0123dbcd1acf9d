"""The committed report (results/) is what `ocsuite report results/baseline --out results/`
writes now: every Markdown and CSV file byte for byte, every PNG present, nothing else."""

import shutil
import subprocess
from pathlib import Path

import pytest

from tests.conftest import REPO, run_cli

pytestmark = pytest.mark.slow  # a report of the whole baseline (8000-odd rows)


def _files(directory):
    return sorted(p.relative_to(directory) for p in directory.rglob("*") if p.is_file())


def _regenerate(results: Path, tmp_path: Path) -> Path:
    """The README's ``ocsuite report results/baseline --out results/``, into a fresh directory
    (the history table beside the run, as in results/)."""
    work = tmp_path / "work"
    work.mkdir()
    if (results / "history.csv").is_file():
        shutil.copy(results / "history.csv", work / "history.csv")
    shutil.copytree(results / "baseline", work / "baseline")
    out = tmp_path / "regenerated"
    proc = run_cli("report", str(work / "baseline"), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    return out


def _assert_results_match(results: Path, committed: set[Path], out: Path) -> None:
    """What results/ holds: the Markdown, the CSV tables and the PNGs of the regenerated
    report, the Markdown and CSV byte for byte; not the HTML page (several MB: the nightly
    job publishes it as an artifact)."""
    generated = set(_files(out))
    assert Path("report.html") in generated and Path("report.html") not in committed
    kept = {p for p in generated if p.suffix in (".md", ".csv", ".png")}
    assert len(kept) > 10
    assert not kept - committed, f"generated but not committed: {sorted(kept - committed)}"
    assert committed - kept <= {Path("README.md"), Path("history.csv")}, f"committed, no longer generated: {sorted(committed - kept)}"
    for name in sorted(kept):
        if name.suffix != ".png":  # PNGs are the same bytes only with the same matplotlib
            assert (out / name).read_bytes() == (results / name).read_bytes(), f"results/{name} differs"


def test_committed_results_match_the_committed_baseline(tmp_path):
    results = REPO / "results"
    assert (results / "baseline" / "run.json").is_file(), "results/baseline is the committed run the results are made from"
    # the committed files only: whatever else lies in results/ (a run of the Quickstart) is not ours to judge
    listed = subprocess.run(["git", "ls-files", "-z", "results"], cwd=REPO, capture_output=True, text=True, check=True)
    committed = {Path(name).relative_to("results") for name in listed.stdout.split("\0")
                 if name and "baseline" not in Path(name).parts}
    assert committed, "git lists no committed results"
    _assert_results_match(results, committed, _regenerate(results, tmp_path))
