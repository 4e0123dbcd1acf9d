// The dashboard of report.html: it opens on the overview across the run (no problem
// selected); the problem, settings and backend selectors redraw every plot and filter every table; tables sort on a click on their header and filter on the
// text typed above them. The selection is kept in the URL's fragment
// (#problem=...&settings=...&backend=...), so a link opens the same view.
(function () {
  "use strict";
  var D = JSON.parse(document.getElementById("ocsuite-data").textContent);
  var select = {problem: byId("select-problem"), settings: byId("select-settings"), backend: byId("select-backend"),
                convergence: byId("select-convergence")};
  var CONFIG = {displaylogo: false, responsive: true};

  function byId(id) { return document.getElementById(id); }

  function fill(element, values, first) {
    var keep = element.value;
    element.textContent = "";
    (first ? [first] : []).concat(values).forEach(function (v) {
      var option = document.createElement("option");
      option.value = v === first ? "" : v;
      option.textContent = v;
      element.appendChild(option);
    });
    element.value = values.indexOf(keep) >= 0 ? keep : (first ? "" : values[0]);
  }

  function fragment() {
    var out = {};
    location.hash.replace(/^#/, "").split("&").forEach(function (part) {
      var kv = part.split("=");
      if (kv.length === 2) out[decodeURIComponent(kv[0])] = decodeURIComponent(kv[1]);
    });
    return out;
  }

  function copy(value) { return JSON.parse(JSON.stringify(value)); }

  // no problem selected: the overview across the run (its cells link to a problem's view)
  function drawOverview() {
    byId("overview").hidden = false;
    byId("problem-view").hidden = true;
    select.settings.parentElement.hidden = select.backend.parentElement.hidden = true;
    document.querySelectorAll("[data-section-problem]").forEach(function (section) { section.hidden = true; });
    document.querySelectorAll("table[data-name]").forEach(filterRows);
    if (location.hash) history.replaceState(null, "", location.pathname + location.search);
  }

  function draw() {
    if (!select.problem.value) return drawOverview();
    byId("overview").hidden = true;
    byId("problem-view").hidden = false;
    select.settings.parentElement.hidden = select.backend.parentElement.hidden = false;
    var problem = D.problems[select.problem.value];
    var figures = problem.settings[select.settings.value] || {};
    var backend = select.backend.value;
    D.plots.forEach(function (name) {
      var div = byId("plot-" + name);
      var figure = figures[name];
      var data = figure ? figure.data.filter(function (t) { return !backend || !t.meta || t.meta.backend === backend; }) : [];
      div.parentElement.hidden = !figure;
      if (figure) Plotly.react(div, copy(data), copy(figure.layout), CONFIG);
      else Plotly.purge(div);
    });
    linkTrend();
    drawConvergence(figures.convergence, backend);
    document.querySelectorAll("[data-section-problem]").forEach(function (section) {
      section.hidden = section.getAttribute("data-section-problem") !== select.problem.value;
    });
    document.querySelectorAll("table[data-name]").forEach(filterRows);
    var state = ["problem", "settings", "backend"].map(function (k) {
      return k + "=" + encodeURIComponent(select[k].value);
    }).join("&");
    if (location.hash !== "#" + state) history.replaceState(null, "", "#" + state);
  }

  // the convergence figures (against iteration and time) of the instance and formulation
  // chosen in their own selector; hidden where the selected problem and settings have none
  function drawConvergence(cases, backend) {
    var choice = byId("convergence-choice");
    if (!choice) return;
    choice.hidden = !cases;
    if (cases) fill(select.convergence, Object.keys(cases).sort());
    ["iteration", "time"].forEach(function (axis) {
      var div = byId("plot-convergence-" + axis);
      var figure = cases && cases[select.convergence.value] ? cases[select.convergence.value][axis] : null;
      div.parentElement.hidden = !figure;
      if (figure) {
        var data = figure.data.filter(function (t) { return !backend || t.meta.backend === backend; });
        Plotly.react(div, copy(data), copy(figure.layout), CONFIG);
      } else Plotly.purge(div);
    });
  }

  function onProblem() {
    var problem = D.problems[select.problem.value];
    if (!problem) return;
    fill(select.settings, Object.keys(problem.settings).sort());
    fill(select.backend, problem.backends, "all backends");
  }

  // a row is shown when it matches the selectors (where the table has their columns) and the filter text
  function filterRows(table) {
    var input = table.parentElement.querySelector("input.filter");
    var words = input ? input.value.toLowerCase().split(/\s+/).filter(Boolean) : [];
    var shown = 0, rows = table.tBodies[0] ? table.tBodies[0].rows : [];
    Array.prototype.forEach.call(rows, function (row) {
      var ok = ["problem", "settings", "backend"].every(function (k) {
        var v = row.getAttribute("data-" + k);
        return v === null || !select[k].value || v === select[k].value;
      });
      var text = ok && words.length ? row.textContent.toLowerCase() : "";
      ok = ok && words.every(function (w) { return text.indexOf(w) >= 0; });
      row.hidden = !ok;
      if (ok) shown++;
    });
    var count = table.parentElement.querySelector(".count");
    if (count) count.textContent = shown + " of " + rows.length + " rows";
  }

  function sortBy(table, column, th) {
    var ascending = th.getAttribute("aria-sort") !== "ascending";
    table.querySelectorAll("th").forEach(function (h) { h.removeAttribute("aria-sort"); });
    th.setAttribute("aria-sort", ascending ? "ascending" : "descending");
    var body = table.tBodies[0];
    var rows = Array.prototype.slice.call(body.rows);
    var key = function (row) { return row.cells[column] ? row.cells[column].textContent : ""; };
    rows.sort(function (a, b) {
      var x = key(a), y = key(b), nx = parseFloat(x), ny = parseFloat(y);
      var order = !isNaN(nx) && !isNaN(ny) ? nx - ny : x.localeCompare(y, undefined, {numeric: true});
      return ascending ? order : -order;
    });
    rows.forEach(function (row) { body.appendChild(row); });
  }

  document.querySelectorAll("table[data-name]").forEach(function (table) {
    table.querySelectorAll("th").forEach(function (th, column) {
      th.addEventListener("click", function () { sortBy(table, column, th); });
    });
    var input = table.parentElement.querySelector("input.filter");
    if (input) input.addEventListener("input", function () { filterRows(table); });
  });

  // the selection a fragment names (#problem=...&settings=...&backend=...); missing or unknown parts keep the default
  function apply(wanted) {
    select.problem.value = wanted.problem in D.problems ? wanted.problem : "";
    onProblem();
    if ("settings" in wanted) select.settings.value = wanted.settings;
    if ("backend" in wanted) select.backend.value = wanted.backend;
    if (select.settings.selectedIndex < 0) select.settings.selectedIndex = 0;
    if (select.backend.selectedIndex < 0) select.backend.selectedIndex = 0;
    draw();
  }

  // on the published nightly site every run's page sits beside this one as <run_id>.html:
  // a click on a point of the trend opens that run's page (a page opened from a file has none)
  function linkTrend() {
    var trend = byId("plot-trend");
    if (!trend || !trend.on || trend.__linked || !/^https?:$/.test(location.protocol)) return;
    trend.on("plotly_click", function (event) {
      var point = event.points && event.points[0];
      if (point && point.customdata) location.href = encodeURIComponent(point.customdata) + ".html";
    });
    trend.__linked = true;
  }

  fill(select.problem, Object.keys(D.problems).sort(), "overview");
  select.problem.addEventListener("change", function () { onProblem(); draw(); });
  select.settings.addEventListener("change", draw);
  select.backend.addEventListener("change", draw);
  if (select.convergence) select.convergence.addEventListener("change", draw);
  window.addEventListener("hashchange", function () {
    var wanted = fragment();
    if (wanted.problem || !location.hash) apply(wanted);
  });
  apply(fragment());
})();
