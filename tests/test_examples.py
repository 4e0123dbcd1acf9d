"""Every command example of every ``--help`` epilogue runs, in a folder laid out as a fresh
clone (the committed baseline and history table, nothing else), and a new example
without a way to run it here fails the test. A ``run`` example that would take minutes
is planned in full and stopped at the case limit (``--max-cases 1``), which proves its
suite, selection and options good; the others run for real."""

import json
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import REPO

pytestmark = pytest.mark.slow  # subprocess runs of whole suites or many cases: the full tier only

BUNDLED_QP = REPO / "problems" / "accommodation" / "inverse_accommodation.toml"
SMALL = ["--problem-file", str(BUNDLED_QP), "--instance", "paper-eq20", "--smoother", "none",
         "--backend", "scipy-lsq,qpsolvers-daqp,qpsolvers-clarabel"]


def examples() -> list[str]:
    from ocsuite.benchmarks.cli import build_parser

    parser = build_parser()
    found = []
    parsers = [parser] + list(next(a for a in parser._actions if a.dest == "command").choices.values())
    for p in parsers:
        text = p.epilog or ""
        found += [line.strip() for line in text.splitlines()[1:] if line.strip().startswith("ocsuite ")]
    return found


def _ocsuite(cwd, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ocsuite", *args], cwd=cwd, capture_output=True, text=True, timeout=300,
                          env={**__import__("os").environ, "PYTHONPATH": str(REPO), "OCSUITE_PLUGINS": ""})


@pytest.fixture(scope="module")
def clone(tmp_path_factory):
    """A folder with what a fresh clone has of results/ (the baseline, the history table),
    one small run at results/runs/RUN_ID, an unfinished one to resume and three shards."""
    root = tmp_path_factory.mktemp("clone")
    (root / "results").mkdir()
    (root / "results" / "baseline").symlink_to(REPO / "results" / "baseline")
    shutil.copy(REPO / "results" / "history.csv", root / "results" / "history.csv")
    runs = root / "results" / "runs"
    assert _ocsuite(root, "run", *SMALL, "--out", str(runs / "RUN_ID")).returncode == 0
    unfinished = runs / "20260101T000000Z-1a2b3c"
    assert _ocsuite(root, "run", *SMALL, "--no-report", "--out", str(unfinished)).returncode == 0
    rows = (unfinished / "rows.jsonl").read_text().splitlines(keepends=True)
    (unfinished / "rows.jsonl").write_text("".join(rows[:2]))
    for k in (1, 2, 3):
        assert _ocsuite(root, "run", *SMALL, "--no-report", "--shard", f"{k}/3", "--out", str(root / f"shard-{k}")).returncode == 0
    (root / "my.toml").write_text(BUNDLED_QP.read_text())
    return root


def _planned(root, example: str) -> None:
    proc = _ocsuite(root, *shlex.split(example)[1:], "--max-cases", "1")
    assert proc.returncode == 2 and "more than the limit of 1 case" in proc.stderr, (example, proc.stderr)


def _runs(root, example: str, codes=(0,)) -> subprocess.CompletedProcess:
    proc = _ocsuite(root, *shlex.split(example)[1:])
    assert proc.returncode in codes and "Traceback" not in proc.stderr, (example, proc.returncode, proc.stderr[-2000:])
    return proc


HOW = {
    "ocsuite run": _planned,
    "ocsuite run --suite nightly --jobs 2": _planned,
    "ocsuite run --problem stiffness_shaping --backend casadi-ipopt --instance 'centre-*'": _planned,
    "ocsuite run --problem-file my.toml --out results/runs/mine": _planned,
    # a bundled instance file by its name, and the debugging mode: run for real (a few cases)
    "ocsuite run --problem-file inverse_accommodation.toml --instance 'paper-*' --backend scipy-lsq": _runs,
    "ocsuite run --in-process --problem-file accommodation/inverse_accommodation.toml --instance random-n3/seed=200 "
    "--backend qpsolvers-daqp --smoother none": _runs,
    "ocsuite run --resume results/runs/20260101T000000Z-1a2b3c": _runs,
    "ocsuite list": _runs,
    "ocsuite list --suites": _runs,
    "ocsuite list --profiles": _runs,
    "ocsuite merge results/runs/merged shard-1 shard-2 shard-3": _runs,
    "ocsuite report results/runs/RUN_ID": _runs,
    "ocsuite report results/runs/RUN_ID --compare results/baseline": _runs,
    # a small run against the whole baseline: its missing cases are regressions (exit 1)
    "ocsuite compare results/baseline results/runs/RUN_ID": lambda root, e: _runs(root, e, codes=(1,)),
    "ocsuite compare results/baseline results/runs/RUN_ID --fail-on success,missing --out compare.md":
        lambda root, e: _runs(root, e, codes=(1,)),
    "ocsuite history --history results/history.csv": _runs,
    "ocsuite history --history results/history.csv --since c47a34e": _runs,
}
# run by tests/test_committed_results.py::test_committed_results_match_the_committed_baseline, which
# also checks that what it writes is what is committed
ELSEWHERE = {"ocsuite report results/baseline --out results/"}


def test_every_example_has_a_way_to_run_here():
    assert set(examples()) == set(HOW) | ELSEWHERE


@pytest.mark.parametrize("example", sorted(HOW))
def test_the_example_runs(clone, example):
    HOW[example](clone, example)


def test_the_resumed_example_finishes_its_run(clone):
    info = json.loads((clone / "results" / "runs" / "20260101T000000Z-1a2b3c" / "run.json").read_text())
    assert info["complete"] is True


def documented_pages() -> list[Path]:
    """The README and the documentation's pages."""
    return [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md"))]


def readme_transcripts() -> list[tuple[str, str]]:
    """The ``$ ocsuite ...`` blocks of the README and the documentation: the command and the
    output it quotes."""
    import re

    out = []
    for page in documented_pages():
        for block in re.findall(r"```\n(\$ ocsuite .*?)```", page.read_text(), re.S):
            command, _, quoted = block.partition("\n")
            out.append((command[2:], quoted))
    return out


@pytest.mark.parametrize("command, quoted", readme_transcripts(), ids=lambda v: v if v.startswith("ocsuite") else "")
def test_the_readme_quotes_what_its_commands_print_on_the_committed_files(command, quoted):
    """Numbers the README quotes from committed files are what the command prints now (the
    README's transcripts are regenerated by running them: ``python -m tests.test_examples``)."""
    proc = _ocsuite(REPO, *shlex.split(command)[1:])
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == quoted


def test_the_readme_has_transcripts():
    assert readme_transcripts()


def regenerate_readme() -> None:
    """Rewrite each ``$ ocsuite ...`` block of the README and the documentation with what its
    command prints."""
    printed = {command: _ocsuite(REPO, *shlex.split(command)[1:]).stdout for command, _ in readme_transcripts()}
    for path in documented_pages():
        text = original = path.read_text()
        for command, quoted in readme_transcripts():
            text = text.replace(f"$ {command}\n{quoted}", f"$ {command}\n{printed[command]}")
        if text != original:
            path.write_text(text)


if __name__ == "__main__":
    regenerate_readme()
