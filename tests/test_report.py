"""ocsuite report: byte-identical output, the committed results, the HTML page in a browser."""

import filecmp
import html
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from tests.conftest import REPO, run_cli
from tests.test_committed_results import _assert_results_match, _regenerate

pytestmark = pytest.mark.slow  # subprocess runs of whole suites or many cases: the full tier only

# one case or a few of every problem, with arrays for the figures
CASES = [
    ["--problem", "stiffness_shaping", "--instance", "centre-max-stiffness-*", "--backend", "casadi-ipopt,casadi-sqpmethod",
     "--smoother", "none"],
    ["--problem", "inverse_accommodation", "--instance", "paper-eq20", "--backend", "osqp,qpsolvers-daqp"],
    ["--problem", "accommodation_region"],
    ["--problem", "impulse_scheduling", "--instance", "paper-step", "--backend", "pid-impulse,limit-cycle-offset"],
    ["--problem", "slider_planning", "--instance", "circle-36", "--backend", "casadi-sqpmethod", "--smoother", "none,toppra"],
]


def _smoke_with_convergence(directory: Path) -> Path:
    """The smoke suite with ``convergence = true``: the NLP rows get convergence histories."""
    text = (REPO / "benchmarks" / "running" / "smoke.toml").read_text()
    path = directory / "smoke-convergence.toml"
    path.write_text(text.replace("\nrepeats = 1\n", "\nrepeats = 1\nconvergence = true\n", 1))
    assert "convergence = true" in path.read_text()
    return path


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    suite = _smoke_with_convergence(root)
    shards = [root / f"part{index}" for index in range(len(CASES))]
    env = {**os.environ, "PYTHONPATH": str(REPO), "OCSUITE_PLUGINS": ""}
    running = [subprocess.Popen([sys.executable, "-m", "ocsuite", "run", "--suite", str(suite), *selection, "--out", str(out),
                                 "--no-report"], cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
               for selection, out in zip(CASES, shards)]  # side by side: their rows, not their times, are tested
    for proc, out in zip(running, shards):
        stdout, stderr = proc.communicate(timeout=600)
        assert proc.returncode == 0, stderr
        assert not (out / "report.md").exists() and "report: not written (--no-report" in stdout
    shards = [str(out) for out in shards]
    merged = root / "run"
    proc = run_cli("merge", str(merged), *shards)
    assert proc.returncode == 0, proc.stderr
    return merged


def _files(directory):
    return sorted(p.relative_to(directory) for p in directory.rglob("*") if p.is_file())


@pytest.fixture(scope="module")
def report_dir(run_dir, tmp_path_factory):
    """The report of ``run_dir``, written with an empty figure and model cache."""
    out = tmp_path_factory.mktemp("report") / "first"
    with pytest.MonkeyPatch.context() as env:
        env.setenv("OCSUITE_CACHE_DIR", str(out.parent / "cache"))
        proc = run_cli("report", str(run_dir), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # no progress line where stderr is no terminal (a CI log)
    return out


def test_report_twice_gives_identical_files(run_dir, report_dir, tmp_path, monkeypatch):
    first, second = report_dir, tmp_path / "second"
    monkeypatch.setenv("OCSUITE_CACHE_DIR", str(first.parent / "cache"))  # warm: the figures are read back
    proc = run_cli("report", str(run_dir), "--out", str(second))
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


def test_convergence_histories_of_the_nlp_rows(run_dir, report_dir):
    import numpy as np

    from ocsuite.benchmarks.running.store import load_results

    frame, _ = load_results(run_dir)
    with_history = frame[frame["convergence"].notna()]
    # the CasADi NLP rows of stiffness_shaping (one per case); planning's sequences and the QPs have none
    assert set(with_history["problem"]) == {"stiffness_shaping"}
    assert set(with_history["backend"]) == {"casadi-ipopt", "casadi-sqpmethod"} and (with_history["repeat"] == 0).all()
    nlp = frame[(frame["problem"] == "stiffness_shaping")]
    assert len(with_history) == len(nlp) == 4
    for row in with_history.itertuples():
        with np.load(run_dir / row.convergence) as data:
            history = {k: data[k] for k in data.files}
        # iteration 0 is the start point: a solve of n iterations has n + 1 entries, as the timed row's
        assert len(history["iteration"]) == len(history["time_s"]) == row.iterations + 1 == int(history["iterations"]) + 1
        assert history["objective"][-1] == pytest.approx(row.objective, rel=1e-9, abs=0)
        assert np.all(np.diff(history["time_s"]) > 0) and history["time_s"][0] > 0
        assert history["primal_infeasibility"][-1] < 1e-6 < history["primal_infeasibility"][0]
        assert history["dual_infeasibility"][-1] < 1e-6
    # drawn for the report: one PNG per instance and formulation, in the Markdown
    markdown = (report_dir / "report.md").read_text()
    for instance in sorted(set(with_history["instance"])):
        name = f"stiffness_shaping_{instance}_eq10_convergence.png"
        assert (report_dir / name).is_file() and f"]({name})" in markdown


def test_recording_leaves_the_timed_rows_alone(run_dir, tmp_path):
    """The same cases without ``convergence``: no history, and the same iterations and answers."""
    out = tmp_path / "plain"
    proc = run_cli("run", "--suite", "smoke", *CASES[0], "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    plain = pd.read_parquet(out / "results.parquet").set_index("case_id")
    assert "convergence" not in plain and not list((out / "artifacts").glob("*.convergence.npz"))
    recorded = pd.read_parquet(run_dir / "results.parquet").set_index("case_id").loc[plain.index]
    assert recorded["convergence"].notna().any()
    assert plain["iterations"].tolist() == recorded["iterations"].tolist()
    assert plain["objective"].tolist() == recorded["objective"].tolist()
    assert not any("convergence" in line for line in (out / "report.md").read_text().splitlines())


def test_a_bad_convergence_key_is_one_error_line(tmp_path):
    suite = tmp_path / "bad.toml"
    suite.write_text((REPO / "benchmarks" / "running" / "smoke.toml").read_text().replace("\nrepeats = 1\n", '\nrepeats = 1\nconvergence = "yes"\n', 1))
    proc = run_cli("run", "--suite", str(suite), "--out", str(tmp_path / "run"))
    assert proc.returncode == 2 and not (tmp_path / "run").exists()
    assert len(proc.stderr.strip().splitlines()) == 1 and "convergence" in proc.stderr, proc.stderr


def test_results_of_a_fresh_run_follow_the_same_rules(run_dir, tmp_path):
    """The same check on a small run laid out as results/, committed as .gitignore lets it be."""
    results = tmp_path / "results"
    shutil.copytree(run_dir, results / "baseline")
    proc = run_cli("report", str(results / "baseline"), "--out", str(results))
    assert proc.returncode == 0, proc.stderr
    names = [p for p in _files(results) if "baseline" not in p.parts]
    ignored = subprocess.run(["git", "check-ignore", "--no-index", "--stdin"], cwd=REPO, capture_output=True, text=True,
                             input="".join(f"results/{p}\n" for p in names)).stdout.split()
    committed = {p for p in names if f"results/{p}" not in ignored}
    assert ignored == ["results/report.html"]
    _assert_results_match(results, committed, _regenerate(results, tmp_path))


# Run in the page (headless Chromium, network disabled) once it has loaded: it records what
# the plots show, hovers a point of the solve-time plot, changes the problem and backend
# selectors and the URL's fragment, sorts and filters a table, then writes a JSON summary
# into the DOM for --dump-dom.
CHECK_SCRIPT = """<script>
window.__errors = [];
window.addEventListener("error", function (e) {
  window.__errors.push(e.message || ("failed to load " + (e.target && (e.target.src || e.target.href))));
}, true);
function __state() {
  var plots = {};
  document.querySelectorAll(".plot").forEach(function (div) {
    plots[div.id] = {shown: !div.parentElement.hidden, svg: div.querySelectorAll(".main-svg").length,
      title: div.layout && div.layout.title ? div.layout.title.text : null,
      backends: (div.data || []).map(function (t) { return t.meta ? t.meta.backend : null; })};
  });
  var sections = Array.prototype.filter.call(document.querySelectorAll("[data-section-problem]"),
    function (s) { return !s.hidden; }).map(function (s) { return s.getAttribute("data-section-problem"); });
  var rows = Array.prototype.filter.call(document.querySelectorAll("table[data-name=known-limitations] tbody tr, table[data-name=claims] tbody tr"),
    function (r) { return !r.hidden; }).map(function (r) { return r.getAttribute("data-problem") + "/" + (r.getAttribute("data-backend") || ""); });
  return {problem: document.getElementById("select-problem").value, backend: document.getElementById("select-backend").value,
    settings: document.getElementById("select-settings").value, plots: plots, sections: sections, rows: rows, hash: location.hash};
}
function __select(id, value) {
  var s = document.getElementById(id); s.value = value; s.dispatchEvent(new Event("change"));
}
window.addEventListener("load", function () {
  var overview = document.getElementById("overview");
  var out = {overview: {state: __state(), shown: !overview.hidden, view: !document.getElementById("problem-view").hidden,
    cells: overview.querySelectorAll("table.matrix td.cell a").length,
    settings_hidden: document.getElementById("select-settings").parentElement.hidden}};
  var options = Array.prototype.map.call(document.getElementById("select-problem").options, function (o) { return o.value; });
  out.options = options;
  __select("select-problem", options[1]);
  out.initial = __state();
  var summary = document.getElementById("claims-summary");
  out.claims = summary ? summary.textContent : null;
  var times = document.getElementById("plot-times");
  out.hovertext = times.data[0].hovertext[0];
  // the mouse over the first point drawn
  var r = times.querySelector(".trace.boxes .points path.point").getBoundingClientRect();
  times.querySelector(".nsewdrag").dispatchEvent(new MouseEvent("mousemove",
    {bubbles: true, clientX: r.left + r.width / 2, clientY: r.top + r.height / 2, view: window}));
  setTimeout(function () { __rest(out, times); }, 100);
});
function __rest(out, times) {
  out.hoverlabel = Array.prototype.map.call(times.querySelectorAll(".hoverlayer .hovertext"), function (g) { return g.textContent; });
  var problems = out.options.filter(Boolean);
  out.problems = problems;
  __select("select-problem", problems[problems.length - 1]);
  out.other_problem = __state();
  var backends = Array.prototype.map.call(document.getElementById("select-backend").options, function (o) { return o.value; });
  __select("select-backend", backends[1]);
  out.one_backend = __state();
  // a table: sort on its first column (twice: descending), filter its rows
  var table = document.querySelector("section:not([hidden]) table[data-name$=-backends]");
  var th = table.querySelector("th");
  th.click(); th.click();
  out.sorted = Array.prototype.map.call(table.tBodies[0].rows, function (r) { return r.cells[0].textContent; });
  __select("select-backend", "");
  var input = table.parentElement.querySelector("input.filter");
  input.value = out.sorted[0]; input.dispatchEvent(new Event("input"));
  out.filtered = Array.prototype.filter.call(table.tBodies[0].rows, function (r) { return !r.hidden; }).map(function (r) { return r.cells[0].textContent; });
  out.count = table.parentElement.querySelector(".count").textContent;
  window.addEventListener("hashchange", function () {
    out.from_hash = __state();
    out.from_hash.overview_hidden = document.getElementById("overview").hidden;
    out.resources = performance.getEntriesByType("resource").map(function (e) { return e.name; })
      .filter(function (n) { return n.indexOf("data:") !== 0; });
    out.errors = window.__errors;
    var pre = document.createElement("pre");
    pre.id = "ocsuite-check";
    pre.textContent = JSON.stringify(out);
    document.body.appendChild(pre);
  });
  location.hash = "#problem=" + problems[0] + "&backend=" + encodeURIComponent(out.initial.plots["plot-times"].backends[0]);
}
</script>"""


def _chromium():
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed (.ci/run installs Debian's package)")
        pytest.skip("chromium is not installed")
    return path


def test_dashboard_in_a_headless_browser(report_dir, tmp_path):
    chromium = _chromium()
    page = (report_dir / "report.html").read_text()
    # self-contained: Plotly once, inline; figures as data URIs; nothing fetched
    assert page.count("<script") == 3 and page.count("* plotly.js v") == 1 and "<link" not in page and 'src="http' not in page
    assert 'src="data:image/png;base64,' in page
    # the page alone, away from its PNGs: it must not need them
    probe = tmp_path / "alone" / "page.html"
    probe.parent.mkdir()
    probe.write_text(page.replace("<head>", "<head>\n" + CHECK_SCRIPT, 1))
    browser = subprocess.run(
        [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
         "--disable-background-networking", "--disable-component-update", "--no-first-run",
         "--host-resolver-rules=MAP * ~NOTFOUND", "--enable-logging=stderr", "--v=0",
         f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=20000", "--dump-dom", probe.as_uri()],
        capture_output=True, text=True, timeout=180)
    assert browser.returncode == 0, browser.stderr[-2000:]
    assert "Uncaught" not in browser.stderr and "CONSOLE" not in browser.stderr, browser.stderr[-3000:]
    found = re.search(r'<pre id="ocsuite-check">(.*?)</pre>', browser.stdout, re.S)
    assert found, browser.stdout[-2000:]
    check = json.loads(html.unescape(found.group(1)))
    assert check["errors"] == [] and check["resources"] == []
    # the dashboard counts the papers' claims apart from the suite's extensions
    assert check["claims"].startswith("paper claims: ") and "; suite extensions (robustness " in check["claims"]
    problems = ["accommodation_region", "impulse_scheduling", "inverse_accommodation", "slider_planning", "stiffness_shaping"]
    assert check["problems"] == problems and check["options"] == ["", *problems]
    # the page opens on the overview: no problem selected, no problem's section or plots shown
    overview = check["overview"]
    assert overview["shown"] and not overview["view"] and overview["settings_hidden"]
    assert overview["state"]["problem"] == "" and overview["state"]["sections"] == [] and overview["state"]["hash"] == ""
    assert overview["cells"] > len(problems)
    first, other, one = check["initial"], check["other_problem"], check["one_backend"]
    # every plot drawn for the first problem, and only its section of tables shown
    assert first["problem"] == problems[0] and first["sections"] == [problems[0]]
    assert all(first["plots"][f"plot-{name}"]["svg"] > 0 for name in ("times", "success", "objectives"))
    # a point's hover text names its instance, repeat and status, in the data and in the label drawn
    assert check["hovertext"].startswith("planar-coarse<br>") and "repeat 0" in check["hovertext"]
    assert any("planar-coarse" in label for label in check["hoverlabel"]), check["hoverlabel"]
    # the problem selector redraws every plot with the other problem's data
    assert other["problem"] == problems[-1] and other["sections"] == [problems[-1]]
    assert problems[-1] in other["plots"]["plot-times"]["title"]
    assert set(other["plots"]["plot-times"]["backends"]) == {"casadi-ipopt", "casadi-sqpmethod"}
    assert other["plots"]["plot-profile"]["shown"] and set(other["plots"]["plot-profile"]["backends"]) == {"casadi-ipopt", "casadi-sqpmethod"}
    assert {r.split("/")[0] for r in other["rows"]} == {problems[-1]}  # claims and limitations of that problem only
    # the backend selector keeps that backend's traces and rows
    assert one["backend"] == "casadi-ipopt" and one["hash"].endswith("backend=casadi-ipopt")
    for plot in one["plots"].values():
        assert set(plot["backends"]) <= {"casadi-ipopt", None}
    assert one["rows"] and all(r.endswith("/casadi-ipopt") or r.endswith("/") for r in one["rows"])
    # sortable and filterable tables
    assert check["sorted"] == sorted(check["sorted"], reverse=True)
    assert check["filtered"] == [check["sorted"][0]] and check["count"].startswith("1 of ")
    # convergence figures: hidden for a problem without histories, every NLP backend's for
    # stiffness_shaping, and the backend selector keeps that backend's lines
    assert not first["plots"]["plot-convergence-iteration"]["shown"]
    for axis in ("iteration", "time"):
        plot = other["plots"][f"plot-convergence-{axis}"]
        assert plot["shown"] and plot["svg"] > 0 and f"against {axis}" in plot["title"]
        assert set(plot["backends"]) == {"casadi-ipopt", "casadi-sqpmethod"}
        assert one["plots"][f"plot-convergence-{axis}"]["shown"]
        assert set(one["plots"][f"plot-convergence-{axis}"]["backends"]) == {"casadi-ipopt"}
    # a link's fragment selects the view
    from_hash = check["from_hash"]
    assert from_hash["problem"] == problems[0] and from_hash["backend"] == "scipy-highs" and from_hash["sections"] == [problems[0]]
    assert from_hash["overview_hidden"]


def test_markdown_escapes_what_input_can_hold():
    from ocsuite.benchmarks.reporting import document
    from ocsuite.benchmarks.reporting.document import Figure, Heading, Text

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
    page = (out / "report.html").read_text()  # the names reach the page's tables, data and selectors inert
    assert "<img src=x" not in page and page.count("<script") == 3 and "<b>" not in page


def test_every_backend_keeps_its_own_colour():
    """Each bundled backend declares its colour (its family's COLOURS); none shares one, none
    takes a spare entry, and an undeclared backend gets a spare entry by its name."""
    from ocsuite.plotting import PALETTE, SPARE_FROM, backend_colour
    from ocsuite.registry import backends

    bundled = [b for b in backends().values() if not b.name.startswith("test-")]
    colours = [b.colour for b in bundled]
    assert all(colours), [b.name for b in bundled if not b.colour]
    assert len(set(colours)) == len(colours) == SPARE_FROM and set(colours) <= set(PALETTE[:SPARE_FROM])
    assert len(set(PALETTE)) == len(PALETTE) >= 40
    assert backend_colour("casadi-bonmin") == "#1f77b4" and backend_colour("casadi-fatrop") == "#ff7f0e"
    assert backend_colour("a-plugin") == backend_colour("a-plugin") in PALETTE[SPARE_FROM:]
