// granulard web app: the runs table (filters, sort headers, pages, selection) and the compare view.
"use strict";

function choicesOf(scenarios, pointer) {
  const out = new Set();
  for (const s of scenarios) for (const p of s.parameters) if (p.pointer === pointer) for (const c of p.choices || []) out.add(c);
  return [...out];
}

async function viewRuns(main, q) {
  main.append(el("h1", { text: "Runs" }));
  const scenarios = (await api("/scenarios")).scenarios;
  const form = el("form", { class: "panel row", "aria-label": "filters" });
  const sel = (name, label, options) => el("div", {},
    el("label", { for: "flt-" + name, text: label }),
    el("select", { id: "flt-" + name, name }, options.map(([v, t]) => el("option", { value: v, text: t, selected: q[name] === v }))));
  form.append(
    sel("scenario", "scenario", [["", "any"], ...scenarios.map((s) => [s.name, s.name])]),
    sel("status", "status", [["", "any"], ...["queued", "running", "succeeded", "failed", "cancelled", "interrupted"].map((s) => [s, s])]),
    sel("grain_model", "grain model", [["", "any"], ...choicesOf(scenarios, "/grains/model").map((c) => [c, c])]),
    sel("grains.friction", "friction law", [["", "any"], ...choicesOf(scenarios, "/grains/friction").map((c) => [c, c])]));
  // Ranges (min. and max.) over any numeric parameter or summary value, as many as asked for:
  // a row for each range in the query and an empty one to add the next.
  const numeric = new Set();
  for (const s of scenarios) for (const p of s.parameters) if (p.type === "number" || p.type === "integer") numeric.add(p.pointer.slice(1).replace(/\//g, "."));
  const fields = [["", "(none)"], ...[...numeric].sort().map((f) => [f, f]),
                  ...Object.values(RESULT_KEYS).map((k) => ["summary." + k, "summary." + k])];
  const ranged = [...new Set(Object.keys(q).filter((k) => k.startsWith("min.") || k.startsWith("max.")).map((k) => k.slice(4)))];
  const ranges = el("div", { class: "row ranges" });
  const addRange = (field) => {
    const n = ranges.children.length;
    ranges.append(el("div", { class: "row range", "data-range": String(n) },
      el("div", {}, el("label", { for: "flt-range-" + n, text: "range of" }),
         el("select", { id: "flt-range-" + n, class: "range-field" }, fields.map(([v, t]) => el("option", { value: v, text: t, selected: v === field })))),
      el("div", {}, el("label", { for: "flt-min-" + n, text: "min." }), el("input", { id: "flt-min-" + n, class: "range-min", type: "text", size: "8", inputmode: "decimal", value: field ? (q["min." + field] || "") : "" })),
      el("div", {}, el("label", { for: "flt-max-" + n, text: "max." }), el("input", { id: "flt-max-" + n, class: "range-max", type: "text", size: "8", inputmode: "decimal", value: field ? (q["max." + field] || "") : "" }))));
  };
  for (const f of ranged) addRange(f);
  addRange("");
  form.append(ranges,
    el("button", { type: "button", class: "secondary", id: "flt-add-range", text: "+ range", onclick: () => { addRange(""); ranges.lastChild.querySelector("select").focus(); } }),
    el("div", {}, el("label", { for: "flt-page", text: "per page" }),
       el("select", { id: "flt-page", name: "page_size" }, ["20", "50", "100", "200"].map((n) => el("option", { value: n, text: n, selected: (q.page_size || "50") === n })))),
    el("button", { type: "submit", text: "Apply" }));
  form.addEventListener("submit", (e) => {
    e.preventDefault();
    const next = {};
    if (q.sort) next.sort = q.sort;
    for (const name of ["scenario", "status", "grain_model", "grains.friction", "page_size"]) {
      const v = form.querySelector(`[name="${name}"]`).value;
      if (v) next[name] = v;
    }
    for (const row of ranges.children) {
      const f = row.querySelector(".range-field").value;
      const lo = row.querySelector(".range-min").value.trim(), hi = row.querySelector(".range-max").value.trim();
      if (f && lo) next["min." + f] = lo;
      if (f && hi) next["max." + f] = hi;
    }
    location.hash = "#/runs?" + new URLSearchParams(next).toString();
  });
  main.append(form);

  const box = el("div", { class: "panel" });
  main.append(box);
  const params = new URLSearchParams();
  for (const [k, v] of Object.entries(q)) if (k !== "page_token" && k !== "prev") params.set(k, v);
  if (q.page_token) params.set("page_token", q.page_token);
  // While runs are queued or running the list is fetched again every 5 s: the table only, so
  // the filters being edited stay, and not while the focus is in the table (a keyboard user
  // would lose their place).
  let timer = null;
  onLeave(() => clearTimeout(timer));
  const again = () => {
    timer = setTimeout(() => {
      if (!box.isConnected) return;
      if (box.contains(document.activeElement)) again(); else renderList(true);
    }, 5000);
  };
  const renderList = async (refresh) => {
    let list;
    try {
      list = await api("/runs?" + params.toString());
    } catch (err) {
      box.replaceChildren(errorBox(err));
      return;
    }
    if (!box.isConnected) return;
    if (refresh && box.contains(document.activeElement)) return again();  // focused while fetching
    box.replaceChildren();
    const selected = new Set((sessionStorage.getItem("granulard.compare") || "").split(",").filter(Boolean));
    const compareButton = el("button", { type: "button", class: "secondary", disabled: selected.size < 2,
      onclick: () => { location.hash = "#/compare?ids=" + [...selected].join(","); } });
    const updateCompare = () => {
      compareButton.textContent = `Compare selected (${selected.size})`;
      compareButton.disabled = selected.size < 2;
      sessionStorage.setItem("granulard.compare", [...selected].join(","));
    };
    updateCompare();
    // Column headers sort through the API (?sort=key, -key descending); a second press reverses.
    const current = q.sort || "-created";
    const sortHeader = (text, key, cls) => {
      const on = current === key || current === "-" + key;
      const desc = current === "-" + key;
      const next = on ? (desc ? key : "-" + key) : (key === "created" ? "-created" : key);
      const th = el("th", { class: cls, "aria-sort": on ? (desc ? "descending" : "ascending") : "none" },
        el("button", { type: "button", class: "sort", "data-sort": key, "aria-pressed": on ? "true" : "false",
          title: "sort by " + key, onclick: () => {
            const n = Object.assign({}, q, { sort: next });
            delete n.page_token; delete n.prev;
            location.hash = "#/runs?" + new URLSearchParams(n);
          } }, text + (on ? (desc ? " ▼" : " ▲") : "")));
      return th;
    };
    const resultKey = q.scenario && RESULT_KEYS[q.scenario];
    const table = el("table", { "aria-label": "runs" },
      el("thead", {}, el("tr", {},
        el("th", {}, el("span", { class: "muted", text: "compare" })),
        el("th", { text: "run" }), sortHeader("scenario", "scenario"), sortHeader("status", "status"),
        sortHeader("model", "grain_model"), sortHeader("friction", "grains.friction"), sortHeader("grains", "grains.count", "num"),
        el("th", { text: "scene parameter" }),
        resultKey ? sortHeader("result", "summary." + resultKey) : el("th", { text: "result" }),
        sortHeader("progress", "progress.fraction"), sortHeader("created", "created"))));
    const tbody = el("tbody");
    for (const r of list.runs) {
      const p = r.params || {};
      const resultKey = RESULT_KEYS[r.scenario];
      const result = resultKey && r.summary ? r.summary[resultKey] : undefined;
      const check = el("input", { type: "checkbox", "aria-label": "select " + r.id + " for comparison", checked: selected.has(r.id) });
      check.addEventListener("change", () => { if (check.checked) selected.add(r.id); else selected.delete(r.id); updateCompare(); });
      const scene = p[r.scenario] || {};
      tbody.append(el("tr", { "data-run": r.id },
        el("td", {}, check),
        el("td", {}, el("a", { href: "#/run/" + r.id, class: "mono", text: r.id })),
        el("td", { text: r.scenario }), el("td", {}, statusBadge(r.status)),
        el("td", { text: r.grain_model }), el("td", { text: get(p, "grains.friction") || "" }),
        el("td", { class: "num", text: fmt(get(p, "grains.count")) }),
        el("td", { class: "mono", text: SCENE_KEYS[r.scenario] && scene[SCENE_KEYS[r.scenario]] !== undefined ? `${SCENE_KEYS[r.scenario]} ${fmt(scene[SCENE_KEYS[r.scenario]])}` : "" }),
        el("td", { class: "num", text: result !== undefined ? fmt(result) + (resultKey.endsWith("_deg") ? "°" : "") : "" }),
        el("td", {}, r.status === "running" ? progressBar(r.progress && r.progress.fraction, "progress of " + r.id) : ""),
        el("td", { class: "muted", text: (r.created || "").replace("T", " ").replace(/\.\d+Z$/, "") })));
    }
    table.append(tbody);
    if (!list.runs.length) box.append(el("p", { class: "muted", text: "No runs match." }));
    else box.append(table);
    const pager = el("div", { class: "pager" });
    const prevStack = (q.prev || "").split(",").filter(Boolean);
    if (q.page_token) {
      pager.append(el("button", { type: "button", class: "secondary", text: "← Previous page", onclick: () => {
        const n = Object.assign({}, q);
        const back = prevStack.pop();
        if (back && back !== "first") n.page_token = back; else delete n.page_token;
        n.prev = prevStack.join(",");
        if (!n.prev) delete n.prev;
        location.hash = "#/runs?" + new URLSearchParams(n);
      } }));
    }
    if (list.next_page_token) {
      pager.append(el("button", { type: "button", class: "secondary", text: "Next page →", onclick: () => {
        const n = Object.assign({}, q, { page_token: list.next_page_token, prev: [...prevStack, q.page_token || "first"].join(",") });
        location.hash = "#/runs?" + new URLSearchParams(n);
      } }));
    }
    pager.append(compareButton);
    box.append(pager);
    if (list.runs.some((r) => r.status === "running" || r.status === "queued")) again();
  };
  await renderList();
}

async function viewCompare(main, q) {
  main.append(el("h1", { text: "Compare runs" }));
  const ids = (q.ids || sessionStorage.getItem("granulard.compare") || "").split(",").filter(Boolean);
  if (ids.length < 1) {
    main.append(el("p", {}, "Select runs in the ", el("a", { href: "#/runs", text: "runs table" }), " and press Compare."));
    return;
  }
  let runs;
  try { runs = await Promise.all(ids.map((id) => api("/runs/" + id))); } catch (err) { main.append(errorBox(err)); return; }
  const obsLists = await Promise.all(ids.map((id) => api(`/runs/${id}/observables`).then((r) => r.observables)));
  const common = obsLists[0].filter((o) => obsLists.every((l) => l.some((x) => x.name === o.name)));
  const choose = el("select", { id: "cmp-obs" }, common.map((o) => el("option", { value: o.name, text: o.name + (o.unit ? " (" + o.unit + ")" : ""), selected: o.name === q.obs })));
  main.append(el("div", { class: "panel row" }, el("div", {}, el("label", { for: "cmp-obs", text: "observable" }), choose)));
  choose.addEventListener("change", () => { location.hash = "#/compare?" + new URLSearchParams({ ids: ids.join(","), obs: choose.value }); });
  const name = choose.value;
  const unit = (common.find((o) => o.name === name) || {}).unit;
  const colors = ["#1f5fa8", "#b3261e", "#1d7a3a", "#8a5a00", "#6a3fb5", "#00838f", "#ad1457", "#37474f"];
  const plotPanel = el("div", { class: "panel" });
  main.append(plotPanel);
  if (name) {
    const series = await Promise.all(ids.map((id) => seriesPoints(id, name, 1000)));
    // Dygraph wants one x column: the union of the times, gaps where a run has no point.
    const byT = new Map();
    series.forEach((pts, k) => { for (const [t, v] of pts) { if (!byT.has(t)) byT.set(t, new Array(ids.length).fill(null)); byT.get(t)[k] = v; } });
    const rows = [...byT.entries()].sort((a, b) => a[0] - b[0]).map(([t, vs]) => [t, ...vs]);
    const div = el("div", { class: "plot", style: "height: 360px", role: "img", "aria-label": "overlay of " + name });
    const legend = el("div", { class: "legend-list" });
    plotPanel.append(div, legend);
    if (!div.isConnected) return;  // the view was left while the series loaded
    if (rows.length) {
      // The legend below the plot, so it never covers a line.
      const g = new Dygraph(div, rows, { labels: ["t", ...ids], xlabel: "t (T)", ylabel: axisLabel(name, unit),
        connectSeparatedPoints: true, strokeWidth: 1.2, legend: "always", labelsDiv: legend, colors: colors.slice(0, ids.length),
        labelsSeparateLines: false });
      onLeave(() => g.destroy());
    } else plotPanel.append(el("p", { class: "muted", text: "No samples yet." }));
  }
  // The parameters in which the runs differ.
  const flat = runs.map((r) => Object.assign({ scenario: r.scenario, seed: r.params && r.params.seed }, flatten(r.params)));
  const keys = [...new Set(flat.flatMap((f) => Object.keys(f)))].sort();
  const differing = keys.filter((k) => new Set(flat.map((f) => JSON.stringify(f[k]))).size > 1);
  const summaryKeys = [...new Set(runs.flatMap((r) => Object.keys(r.summary || {})))].filter((k) => /^(theta_mean_deg|theta_sd_deg|phi_deg|phi_err_deg|v_bar_mean|avalanches|flow_rate_mean|flow_rate_err|discharged_mass|clogs)$/.test(k));
  const table = el("table", { "aria-label": "differing parameters" },
    el("thead", {}, el("tr", {}, el("th", { text: "parameter" }), runs.map((r, k) => el("th", {}, el("span", { style: `color:${colors[k % colors.length]}`, text: "■ " }), el("a", { href: "#/run/" + r.id, class: "mono", text: r.id }))))),
    el("tbody", {},
      differing.map((k) => el("tr", {}, el("td", { class: "mono", text: k }), flat.map((f) => el("td", { class: "mono", text: f[k] === undefined ? "–" : String(f[k]) })))),
      summaryKeys.map((k) => el("tr", {}, el("td", { class: "mono", text: "summary." + k }), runs.map((r) => el("td", { class: "mono", text: fmt((r.summary || {})[k], 5) }))))));
  main.append(el("div", { class: "panel" }, el("h2", { text: differing.length ? "Where they differ" : "The runs have the same parameters" }), table));
}

