"""ocsuite report: byte-identical output, the committed results, the HTML page in a browser."""

import filecmp
import html
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from tests.conftest import REPO, run_cli

# one case or a few of every problem, with arrays for the figures
CASES = [
    ["--problem", "stiffness_shaping", "--instance", "centre-max-stiffness-*", "--backend", "casadi-ipopt,casadi-sqpmethod",
     "--smoother", "none"],
    ["--problem", "inverse_accommodation", "--instance", "paper-eq20", "--backend", "osqp,qpsolvers-daqp"],
    ["--problem", "accommodation_region"],
    ["--problem", "impulse_scheduling", "--instance", "paper-step", "--backend", "pid-impulse,limit-cycle-offset"],
    ["--problem", "slider_planning", "--instance", "circle-36", "--backend", "casadi-sqpmethod", "--smoother", "none,toppra"],
]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    shards = []
    for index, selection in enumerate(CASES):
        out = root / f"part{index}"
        proc = run_cli("run", "--suite", "smoke", *selection, "--out", str(out))
        assert proc.returncode == 0, proc.stderr
        shards.append(str(out))
    merged = root / "run"
    proc = run_cli("merge", str(merged), *shards)
    assert proc.returncode == 0, proc.stderr
    return merged


def _files(directory):
    return sorted(p.relative_to(directory) for p in directory.rglob("*") if p.is_file())


def test_report_twice_gives_identical_files(run_dir, tmp_path):
    first, second = tmp_path / "first", tmp_path / "second"
    for out in (first, second):
        proc = run_cli("report", str(run_dir), "--out", str(out))
        assert proc.returncode == 0, proc.stderr
    names = _files(first)
    assert names == _files(second)
    kinds = {p.suffix for p in names}
    assert {".md", ".csv", ".html", ".png"} <= kinds
    match, mismatch, errors = filecmp.cmpfiles(first, second, [str(p) for p in names], shallow=False)
    assert mismatch == [] and errors == []
    markdown = (first / "report.md").read_text()
    for section in ("## accommodation_region", "## impulse_scheduling", "## inverse_accommodation",
                    "## slider_planning", "## stiffness_shaping", "## Claims of the papers", "## Environment"):
        assert section in markdown
    # every table of the Markdown has its CSV
    assert (first / "tables" / "claims.csv").is_file() and (first / "tables" / "stiffness_shaping-backends.csv").is_file()


def test_committed_results_match_the_committed_baseline(tmp_path):
    baseline = REPO / "results" / "baseline"
    assert (baseline / "run.json").is_file(), "results/baseline is the committed run the results are made from"
    out = tmp_path / "results"
    shutil.copy(REPO / "results" / "history.csv", tmp_path / "history.csv")
    shutil.copytree(baseline, tmp_path / "baseline")  # the history table sits beside the run, as in results/
    proc = run_cli("report", str(tmp_path / "baseline"), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    generated = [p for p in _files(out) if p.suffix in (".md", ".csv")]
    assert len(generated) > 10
    # the committed files only: whatever else lies in results/ (a run of the Quickstart) is not ours to judge
    listed = subprocess.run(["git", "ls-files", "-z", "results"], cwd=REPO, capture_output=True, text=True, check=True)
    committed = {Path(name).relative_to("results") for name in listed.stdout.split("\0")
                 if name and Path(name).suffix in (".csv", ".md") and "baseline" not in Path(name).parts}
    assert committed, "git lists no committed results"
    for name in generated:
        assert name in committed, f"results/{name} is generated but not committed"
        assert (out / name).read_bytes() == (REPO / "results" / name).read_bytes(), f"results/{name} differs"
    assert committed - set(generated) <= {Path("README.md"), Path("history.csv")}


CHECK_SCRIPT = """<script>
window.__errors = [];
window.addEventListener("error", function (e) {
  window.__errors.push(e.message || ("failed to load " + (e.target && (e.target.src || e.target.href))));
}, true);
window.addEventListener("load", function () {
  var images = Array.prototype.slice.call(document.images);
  var shown = images.filter(function (i) {
    return i.complete && i.naturalWidth > 0 && i.getBoundingClientRect().width > 0;
  });
  var out = document.createElement("pre");
  out.id = "ocsuite-check";
  out.textContent = JSON.stringify({images: images.length, shown: shown.length,
    tables: document.querySelectorAll("table").length, rows: document.querySelectorAll("tbody tr").length,
    headings: document.querySelectorAll("h2").length, errors: window.__errors});
  document.body.appendChild(out);
});
</script>"""


def _chromium():
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed (.ci/run installs Debian's package)")
        pytest.skip("chromium is not installed")
    return path


def test_html_report_loads_in_a_headless_browser(run_dir, tmp_path):
    chromium = _chromium()
    out = tmp_path / "report"
    proc = run_cli("report", str(run_dir), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    page = (out / "report.html").read_text()
    assert "src=\"data:image/png;base64," in page and "<link" not in page  # self-contained
    # the page alone, away from its PNGs: it must not need them
    probe = tmp_path / "alone" / "page.html"
    probe.parent.mkdir()
    probe.write_text(page.replace("<head>", "<head>\n" + CHECK_SCRIPT, 1))
    browser = subprocess.run(
        [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
         "--disable-background-networking", "--disable-component-update", "--no-first-run",
         f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=10000", "--dump-dom", probe.as_uri()],
        capture_output=True, text=True, timeout=120)
    assert browser.returncode == 0, browser.stderr[-2000:]
    found = re.search(r'<pre id="ocsuite-check">(.*?)</pre>', browser.stdout, re.S)
    assert found, browser.stdout[-2000:]
    check = json.loads(html.unescape(found.group(1)))
    assert check["errors"] == []
    assert check["images"] == page.count("<img ") and check["images"] >= 5
    assert check["shown"] == check["images"]
    assert check["tables"] == page.count("<table ") and check["tables"] >= 15 and check["rows"] > 40
    assert check["headings"] >= 7


def test_markdown_escapes_what_input_can_hold():
    from ocsuite.benchmarks import document
    from ocsuite.benchmarks.document import Figure, Heading, Text

    nasty = "<img src=x onerror=alert(1)> <script>x</script> a|b c\\|d & e\nf"
    text = document.to_markdown([Heading(2, nasty), Text(nasty), document.table("t", ["name"], [[nasty]]),
                                 Figure(f"{nasty} [x]", Path("a b.png"))])
    assert "<img" not in text and "<script" not in text and "& e" not in text
    assert "&lt;img src=x onerror=alert(1)&gt;" in text and "&lt;script&gt;x&lt;/script&gt;" in text
    row = "| &lt;img src=x onerror=alert(1)&gt; &lt;script&gt;x&lt;/script&gt; a\\|b c\\\\\\|d &amp; e f |"
    assert row in text.splitlines()
    assert "![&lt;img" in text and "\\[x\\]](a%20b.png)" in text
    # comparisons and arrows, as the committed report has them, are left alone
    assert document.to_markdown([Text("a < b, c <= d, e > f, g >= h, i -> j")]) == "a < b, c <= d, e > f, g >= h, i -> j\n"


def test_report_of_a_run_with_html_in_its_names(tmp_path):
    text = (REPO / "problems" / "cable_robot" / "stiffness_shaping.toml").read_text()
    text = text.replace('name = "centre-max-stiffness-full"', 'name = "<img src=x onerror=alert(1)>|<script>"')
    bad = tmp_path / "<b>names&.toml"
    bad.write_text(text)
    out = tmp_path / "run"
    proc = run_cli("run", "--problem-file", str(bad), "--instance", "<img*", "--backend", "casadi-ipopt",
                   "--smoother", "none", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    report = (out / "report.md").read_text()
    assert "&lt;img src=x onerror=alert(1)&gt;\\|&lt;script&gt;" in report
    assert "<img" not in report and "<script" not in report and "<b>" not in report
