// granulard web app: runs table, run page with live plots, compare view, submit form.
// Uses only the daemon's public HTTP/JSON API (docs/api.md), from the same origin.
"use strict";

// ---------- API access ----------
const TOKEN_KEY = "granulard.token";

class ApiError extends Error {
  constructor(status, problem) {
    super((problem && (problem.detail || problem.title)) || ("HTTP " + status));
    this.status = status;
    this.problem = problem || {};
  }
}

let tokenPromise = null;
function askToken() {
  // One dialog at a time; every request that met a 401 waits for the same answer.
  if (tokenPromise) return tokenPromise;
  const dialog = document.getElementById("token-dialog");
  const input = document.getElementById("token-input");
  tokenPromise = new Promise((resolve) => {
    dialog.addEventListener("close", () => {
      const t = input.value.trim();
      if (t) sessionStorage.setItem(TOKEN_KEY, t);
      input.value = "";
      tokenPromise = null;
      resolve(t);
    }, { once: true });
    dialog.showModal();
    input.focus();
  });
  return tokenPromise;
}

function authHeaders(extra) {
  const h = Object.assign({}, extra || {});
  const t = sessionStorage.getItem(TOKEN_KEY);
  if (t) h["Authorization"] = "Bearer " + t;
  return h;
}

async function rawFetch(path, opts, retried) {
  const o = Object.assign({}, opts || {});
  o.headers = authHeaders(o.headers);
  const res = await fetch(path, o);
  if (res.status === 401 && !retried) {
    sessionStorage.removeItem(TOKEN_KEY);
    if (await askToken()) return rawFetch(path, opts, true);
  }
  return res;
}

async function api(path, opts) {
  const res = await rawFetch(path, opts);
  if (res.status === 304) return null;
  const type = res.headers.get("Content-Type") || "";
  const body = type.includes("json") ? await res.json() : await res.text();
  if (!res.ok) throw new ApiError(res.status, typeof body === "object" ? body : { detail: body });
  return body;
}

function postJson(path, body) {
  return api(path, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
}

// Server-Sent Events over fetch, so that the token travels in a header (EventSource cannot set one).
// Calls onEvent({id, type, data}) per event; resolves when the stream ends; abort with controller.
async function streamEvents(path, onEvent, controller) {
  const res = await rawFetch(path, { headers: { Accept: "text/event-stream" }, signal: controller.signal });
  if (!res.ok) throw new ApiError(res.status, await res.json().catch(() => ({})));
  const reader = res.body.getReader();
  const decoder = new TextDecoder();
  let buffer = "", ev = { data: [] };
  for (;;) {
    const { value, done } = await reader.read();
    if (done) break;
    buffer += decoder.decode(value, { stream: true });
    let nl;
    while ((nl = buffer.indexOf("\n")) >= 0) {
      const line = buffer.slice(0, nl).replace(/\r$/, "");
      buffer = buffer.slice(nl + 1);
      if (line === "") {
        if (ev.data.length) onEvent({ id: ev.id, type: ev.type || "message", data: JSON.parse(ev.data.join("\n")) });
        ev = { data: [] };
      } else if (line.startsWith(":")) {
        // heartbeat comment
      } else {
        const colon = line.indexOf(":");
        const field = colon < 0 ? line : line.slice(0, colon);
        const val = colon < 0 ? "" : line.slice(colon + 1).replace(/^ /, "");
        if (field === "data") ev.data.push(val);
        else if (field === "event") ev.type = val;
        else if (field === "id") ev.id = val;
      }
    }
  }
}

// ---------- small helpers ----------
function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k === "class") e.className = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else if (k === "text") e.textContent = v;
    else e.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children.flat()) if (c !== null && c !== undefined && c !== false) e.append(c instanceof Node ? c : String(c));
  return e;
}

function fmt(v, digits) {
  if (v === null || v === undefined || v === "") return "";
  if (typeof v !== "number") return String(v);
  if (!isFinite(v)) return String(v);
  const a = Math.abs(v);
  if (a !== 0 && (a < 1e-3 || a >= 1e6)) return v.toExponential(Math.max(1, (digits || 4) - 1));
  return Number(v.toPrecision(digits || 4)).toString();
}

function fmtSeconds(s) {
  if (s === null || s === undefined || !isFinite(s)) return "";
  if (s < 60) return fmt(s, 3) + " s";
  if (s < 3600) return fmt(s / 60, 3) + " min";
  if (s < 86400 * 2) return fmt(s / 3600, 3) + " h";
  return fmt(s / 86400, 3) + " d";
}

function fmtBytes(b) {
  if (!isFinite(b)) return "";
  const u = ["B", "KB", "MB", "GB", "TB"];
  let i = 0;
  while (b >= 1000 && i < u.length - 1) { b /= 1000; ++i; }
  return fmt(b, 3) + " " + u[i];
}

function statusBadge(s) { return el("span", { class: "status " + s, text: s }); }

function progressBar(fraction, label) {
  const pct = Math.max(0, Math.min(1, fraction || 0)) * 100;
  const bar = el("div", { class: "progress", role: "progressbar", "aria-valuemin": "0", "aria-valuemax": "100",
                          "aria-valuenow": pct.toFixed(0), "aria-label": label || "progress" });
  const inner = el("div");
  inner.style.width = pct.toFixed(1) + "%";
  bar.append(inner);
  return bar;
}

function get(obj, dotted) {
  return dotted.split(".").reduce((o, k) => (o && typeof o === "object" ? o[k] : undefined), obj);
}

function flatten(obj, prefix, out) {
  out = out || {};
  for (const [k, v] of Object.entries(obj || {})) {
    const key = prefix ? prefix + "." + k : k;
    if (v && typeof v === "object" && !Array.isArray(v)) flatten(v, key, out);
    else out[key] = v;
  }
  return out;
}

function errorBox(err) {
  return el("div", { class: "error-box", role: "alert", text: err instanceof ApiError ? err.message : String(err) });
}

function parseHashQuery(q) {
  const out = {};
  new URLSearchParams(q || "").forEach((v, k) => { out[k] = v; });
  return out;
}

// Saves a download through fetch when a token must travel with it; plain link otherwise.
function downloadLink(path, filename, text) {
  const a = el("a", { href: path, download: filename, class: "button secondary", text });
  a.addEventListener("click", async (e) => {
    if (!sessionStorage.getItem(TOKEN_KEY)) return;
    e.preventDefault();
    const res = await rawFetch(path);
    if (!res.ok) { alertLive("download failed: HTTP " + res.status); return; }
    const url = URL.createObjectURL(await res.blob());
    const tmp = el("a", { href: url, download: filename });
    document.body.append(tmp);
    tmp.click();
    tmp.remove();
    setTimeout(() => URL.revokeObjectURL(url), 10000);
  });
  return a;
}

function alertLive(msg) {
  const h = document.getElementById("health");
  h.textContent = msg;
}

// ---------- plots ----------
// One Dygraph per series; points arrive in batches and redraws are throttled.
class LivePlot {
  constructor(container, name, unit, opts) {
    this.name = name;
    this.data = [];
    this.pending = false;
    this.div = el("div", { class: "plot", role: "img", "aria-label": "plot of " + name });
    container.append(this.div);
    this.graph = null;
    this.opts = Object.assign({
      labels: ["t", name], xlabel: "t (T)", ylabel: unit ? name + " (" + unit + ")" : name,
      drawPoints: false, strokeWidth: 1.2, legend: "follow", labelsKMB: false, colors: ["#1f5fa8"],
    }, opts || {});
  }
  points() { return this.data.length; }
  set(points) { this.data = points.slice(); this.schedule(); }
  append(points) {
    for (const p of points) this.data.push(p);
    this.schedule();
  }
  schedule() {
    if (this.pending) return;
    this.pending = true;
    setTimeout(() => { this.pending = false; this.draw(); }, 250);
  }
  draw() {
    if (this.dead) return;
    this.div.dataset.points = String(this.data.length);
    if (!this.data.length) return;
    if (!this.graph) this.graph = new Dygraph(this.div, this.data, this.opts);
    else this.graph.updateOptions({ file: this.data });
  }
  destroy() {
    this.dead = true;
    if (this.graph) this.graph.destroy();
  }
}

async function seriesPoints(runId, name, maxPoints) {
  const r = await api(`/runs/${runId}/observables/${encodeURIComponent(name)}?max_points=${maxPoints}`);
  if (r.points) return r.points.map((p) => [p.t, p.value]);
  return (r.buckets || r.points || []).map((b) => [0.5 * (b.t_start + b.t_end), b.mean]);
}

// ---------- views ----------
let teardown = [];
function onLeave(fn) { teardown.push(fn); }

const RESULT_KEYS = { drum: "theta_mean_deg", heap: "phi_deg" };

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
    sel("grain_model", "grain model", [["", "any"], ["composite", "composite"], ["sphere", "sphere"]]));
  // One numeric range over any parameter or summary value.
  const numeric = new Set();
  for (const s of scenarios) for (const p of s.parameters) if (p.type === "number" || p.type === "integer") numeric.add(p.pointer.slice(1).replace(/\//g, "."));
  const rangeField = Object.keys(q).find((k) => k.startsWith("min.") || k.startsWith("max."));
  const currentRange = rangeField ? rangeField.slice(4) : "";
  const fields = [["", "(none)"], ...[...numeric].sort().map((f) => [f, f]),
                  ["summary.theta_mean_deg", "summary.theta_mean_deg"], ["summary.phi_deg", "summary.phi_deg"]];
  form.append(
    el("div", {}, el("label", { for: "flt-range", text: "range of" }),
       el("select", { id: "flt-range" }, fields.map(([v, t]) => el("option", { value: v, text: t, selected: v === currentRange })))),
    el("div", {}, el("label", { for: "flt-min", text: "min" }), el("input", { id: "flt-min", type: "text", size: "8", value: currentRange ? (q["min." + currentRange] || "") : "" })),
    el("div", {}, el("label", { for: "flt-max", text: "max" }), el("input", { id: "flt-max", type: "text", size: "8", value: currentRange ? (q["max." + currentRange] || "") : "" })),
    el("div", {}, el("label", { for: "flt-page", text: "per page" }),
       el("select", { id: "flt-page", name: "page_size" }, ["20", "50", "100", "200"].map((n) => el("option", { value: n, text: n, selected: (q.page_size || "50") === n })))),
    el("button", { type: "submit", text: "Apply" }));
  form.addEventListener("submit", (e) => {
    e.preventDefault();
    const next = {};
    for (const name of ["scenario", "status", "grain_model", "page_size"]) {
      const v = form.querySelector(`[name="${name}"]`).value;
      if (v) next[name] = v;
    }
    const f = form.querySelector("#flt-range").value;
    const lo = form.querySelector("#flt-min").value.trim(), hi = form.querySelector("#flt-max").value.trim();
    if (f && lo) next["min." + f] = lo;
    if (f && hi) next["max." + f] = hi;
    location.hash = "#/runs?" + new URLSearchParams(next).toString();
  });
  main.append(form);

  const box = el("div", { class: "panel" });
  main.append(box);
  const params = new URLSearchParams();
  for (const [k, v] of Object.entries(q)) if (k !== "page_token" && k !== "prev") params.set(k, v);
  if (q.page_token) params.set("page_token", q.page_token);
  let list;
  try {
    list = await api("/runs?" + params.toString());
  } catch (err) {
    box.append(errorBox(err));
    return;
  }
  const selected = new Set((sessionStorage.getItem("granulard.compare") || "").split(",").filter(Boolean));
  const compareButton = el("button", { type: "button", class: "secondary", disabled: selected.size < 2,
    onclick: () => { location.hash = "#/compare?ids=" + [...selected].join(","); } });
  const updateCompare = () => {
    compareButton.textContent = `Compare selected (${selected.size})`;
    compareButton.disabled = selected.size < 2;
    sessionStorage.setItem("granulard.compare", [...selected].join(","));
  };
  updateCompare();
  const table = el("table", { "aria-label": "runs" },
    el("thead", {}, el("tr", {},
      el("th", {}, el("span", { class: "muted", text: "compare" })),
      el("th", { text: "run" }), el("th", { text: "scenario" }), el("th", { text: "status" }),
      el("th", { text: "model" }), el("th", { text: "friction" }), el("th", { class: "num", text: "grains" }),
      el("th", { class: "num", text: "Ω or P" }), el("th", { text: "result" }),
      el("th", { text: "progress" }), el("th", { text: "created" }))));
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
      el("td", { class: "num", text: fmt(scene.omega !== undefined ? scene.omega : scene.platform_length) }),
      el("td", { class: "num", text: result !== undefined ? fmt(result) + (resultKey ? "°" : "") : "" }),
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
  if (list.runs.some((r) => r.status === "running" || r.status === "queued")) {
    const timer = setTimeout(() => { if (location.hash.startsWith("#/runs")) route(); }, 5000);
    onLeave(() => clearTimeout(timer));
  }
}

const TERMINAL = new Set(["completed", "failed", "cancelled"]);

async function viewRun(main, id) {
  let run;
  try { run = await api("/runs/" + id); } catch (err) { main.append(el("h1", { text: "Run " + id }), errorBox(err)); return; }
  const head = el("div", { class: "row" });
  main.append(el("h1", {}, "Run ", el("span", { class: "mono", text: id }), " ", statusBadge(run.status)));
  main.append(head);
  const progressSlot = el("div", { class: "panel" });
  const cancelButton = el("button", { type: "button", class: "danger", text: "Cancel run", onclick: async () => {
    cancelButton.disabled = true;
    try { run = await api(`/runs/${id}/cancel`, { method: "POST" }); renderProgress(); }
    catch (err) { progressSlot.append(errorBox(err)); cancelButton.disabled = false; }
  } });
  const renderProgress = () => {
    const p = run.progress || {};
    progressSlot.replaceChildren(
      el("div", { class: "row" },
        el("div", {}, el("label", { text: "status" }), statusBadge(run.status)),
        el("div", { style: "flex: 1 1 300px" }, el("label", { text: `progress${p.phase ? " (" + p.phase + ")" : ""}` }),
           progressBar(run.status === "succeeded" ? 1 : p.fraction, "run progress")),
        el("div", {}, el("label", { text: "done" }), el("span", { id: "fraction", text: fmt(100 * (run.status === "succeeded" ? 1 : (p.fraction || 0)), 3) + " %" })),
        el("div", {}, el("label", { text: "time left" }), el("span", { id: "eta", text: run.status === "running" ? fmtSeconds(p.eta_seconds) : "–" })),
        el("div", {}, el("label", { text: "sim time" }), el("span", { text: fmt(p.sim_time) + (p.sim_time_end ? " / " + fmt(p.sim_time_end) : "") + " T" })),
        el("div", {}, el("label", { text: "speed" }), el("span", { text: p.sphere_steps_per_second ? fmt(p.sphere_steps_per_second, 3) + " sphere-steps/s" : "" })),
        (run.status === "queued" || run.status === "running") ? cancelButton : ""),
      run.failure_reason ? el("div", { class: "error-box", text: run.failure_reason }) : "");
  };
  renderProgress();
  main.append(progressSlot);

  const grid = el("div", { class: "grid2" });
  const left = el("div"), right = el("div");
  grid.append(left, right);
  main.append(grid);

  // Observables: a plot each, growing with the stream.
  const obs = (await api(`/runs/${id}/observables`)).observables;
  const plotsPanel = el("div", { class: "panel" }, el("h2", { text: "Observables" }));
  const plotsGrid = el("div", { class: "plots" });
  plotsPanel.append(plotsGrid);
  left.append(plotsPanel);
  const plots = {};
  for (const o of obs) {
    const box = el("div", { class: "plot-box" }, el("h3", {}, o.name + (o.unit ? " (" + o.unit + ")" : ""), " ",
      el("span", { class: "muted", title: o.description, text: "– " + o.description })));
    plotsGrid.append(box);
    plots[o.name] = new LivePlot(box, o.name, o.unit);
    box.append(downloadLink(`/runs/${id}/observables/${encodeURIComponent(o.name)}?format=csv`, `${id}_${o.name}.csv`, "CSV"));
    onLeave(() => plots[o.name].destroy());
  }

  // Picture of the grains, refreshed while the run goes on.
  const snapPanel = el("div", { class: "panel snapshot" }, el("h2", { text: "Grains" }));
  const img = el("img", { alt: "snapshot of the grains of run " + id, hidden: true });
  const snapNote = el("p", { class: "muted" });
  snapPanel.append(img, snapNote);
  right.append(snapPanel);
  let lastUrl = null;
  const refreshSnapshot = async () => {
    const res = await rawFetch(`/runs/${id}/snapshot.svg`, { cache: "no-store" });
    if (!res.ok) { img.hidden = true; snapNote.textContent = "no picture yet (it appears with the first saved state)"; return; }
    img.hidden = false;
    const url = URL.createObjectURL(await res.blob());
    img.src = url;
    if (lastUrl) URL.revokeObjectURL(lastUrl);
    lastUrl = url;
    snapNote.textContent = "latest saved state";
  };
  // A picture exists once a state was saved (a checkpoint, or the end of the run); asking
  // earlier would only answer 404.
  let hasPicture = run.status === "succeeded";
  if (hasPicture) refreshSnapshot();
  else { img.hidden = true; snapNote.textContent = "no picture yet (it appears with the first saved state)"; }
  onLeave(() => { if (lastUrl) URL.revokeObjectURL(lastUrl); });

  const dl = el("div", { class: "panel" }, el("h2", { text: "Downloads" }), el("div", { class: "buttons" },
    downloadLink(`/runs/${id}/snapshot.svg`, id + ".svg", "snapshot.svg"),
    downloadLink(`/runs/${id}/snapshot.xyz`, id + ".xyz", "snapshot.xyz"),
    downloadLink(`/runs/${id}`, id + ".json", "run.json")));
  right.append(dl);

  const summaryPanel = el("div", { class: "panel" }, el("h2", { text: "Summary" }));
  const renderSummary = () => {
    const s = run.summary || {};
    summaryPanel.replaceChildren(el("h2", { text: "Summary" }),
      Object.keys(s).length ? el("dl", { class: "kv" }, Object.entries(s).flatMap(([k, v]) => [el("dt", { text: k }), el("dd", { class: "mono", text: fmt(v, 6) })]))
                            : el("p", { class: "muted", text: "when the run has ended" }));
  };
  renderSummary();
  right.append(summaryPanel);

  const paramsPanel = el("div", { class: "panel" }, el("h2", { text: "Parameters as resolved" }),
    el("dl", { class: "kv" }, Object.entries(flatten(run.params)).flatMap(([k, v]) => [el("dt", { text: k }), el("dd", { class: "mono", text: String(v) })])),
    el("p", { class: "muted" }, "hash ", el("span", { class: "mono hash", text: run.param_hash || "" })));
  right.append(paramsPanel);

  const eventsBody = el("tbody");
  const eventsPanel = el("div", { class: "panel" }, el("h2", { text: "Events" }),
    el("div", { class: "events" }, el("table", { "aria-label": "events" }, el("thead", {}, el("tr", {}, el("th", { text: "seq" }), el("th", { text: "type" }), el("th", { text: "time" }), el("th", { text: "payload" }))), eventsBody)));
  left.append(eventsPanel);
  const addEventRow = (e) => {
    const payload = e.payload || {};
    const text = e.type === "progress" ? `step ${payload.step}, t = ${fmt(payload.sim_time)}, ${fmt(100 * (payload.fraction || 0), 3)} %` : JSON.stringify(payload);
    eventsBody.prepend(el("tr", {}, el("td", { class: "mono", text: e.seq }), el("td", { text: e.type }),
      el("td", { class: "muted", text: (e.timestamp || "").replace("T", " ").replace(/Z$/, "") }), el("td", { class: "mono", text: text.length > 200 ? text.slice(0, 200) + "…" : text })));
    while (eventsBody.children.length > 300) eventsBody.lastChild.remove();
  };

  const live = run.status === "running" || run.status === "queued" || run.status === "interrupted";
  if (!live) {
    // A finished run: the stored series, bucketed, and its event log without sample batches.
    await Promise.all(obs.map(async (o) => { plots[o.name].set(await seriesPoints(id, o.name, 2000)); }));
    const ev = await api(`/runs/${id}/events?limit=1000&types=${encodeURIComponent("submitted,started,progress,warning,checkpoint,cancel_requested,completed,failed,cancelled,interrupted,resumed,avalanche")}`);
    for (const e of ev.events) addEventRow(e);
    if (!hasPicture && ev.events.some((e) => e.type === "checkpoint")) { hasPicture = true; refreshSnapshot(); }
    return;
  }
  // A live run: replay from the start (every sample batch so far), then follow.
  const controller = new AbortController();
  onLeave(() => controller.abort());
  let lastProgressDraw = 0, lastSnapshot = Date.now();
  const onEvent = ({ type, data }) => {
    const payload = data.payload || {};
    if (type === "samples") {
      for (const [name, pts] of Object.entries(payload.series || {})) if (plots[name]) plots[name].append(pts);
      if (hasPicture && Date.now() - lastSnapshot > 3000) { lastSnapshot = Date.now(); refreshSnapshot(); }
      return;
    }
    addEventRow(data);
    if (type === "progress") {
      run.progress = Object.assign({}, run.progress, payload);
      if (run.status !== "running") run.status = "running";
      if (Date.now() - lastProgressDraw > 500) { lastProgressDraw = Date.now(); renderProgress(); }
    } else if (type === "resumed") {
      // The resumed run recomputes what came after its checkpoint.
      for (const p of Object.values(plots)) p.set(p.data.filter((pt) => pt[0] <= (payload.sim_time || 0)));
    } else if (type === "checkpoint") {
      hasPicture = true;
      refreshSnapshot();
    }
    if (TERMINAL.has(type)) {
      api("/runs/" + id).then((r) => {
        run = r;
        renderProgress();
        renderSummary();
        if (r.status === "succeeded") hasPicture = true;  // a finished run saves its final state
        if (hasPicture) refreshSnapshot();
      });
    }
  };
  streamEvents(`/runs/${id}/events?after=0`, onEvent, controller).catch((err) => {
    if (err.name !== "AbortError") eventsPanel.append(errorBox(err));
  });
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
    plotPanel.append(div);
    if (rows.length) {
      const g = new Dygraph(div, rows, { labels: ["t", ...ids], xlabel: "t (T)", ylabel: unit ? name + " (" + unit + ")" : name,
        connectSeparatedPoints: true, strokeWidth: 1.2, legend: "always", colors: colors.slice(0, ids.length), labelsSeparateLines: true });
      onLeave(() => g.destroy());
    } else plotPanel.append(el("p", { class: "muted", text: "No samples yet." }));
  }
  // The parameters in which the runs differ.
  const flat = runs.map((r) => Object.assign({ scenario: r.scenario, seed: r.params && r.params.seed }, flatten(r.params)));
  const keys = [...new Set(flat.flatMap((f) => Object.keys(f)))].sort();
  const differing = keys.filter((k) => new Set(flat.map((f) => JSON.stringify(f[k]))).size > 1);
  const summaryKeys = [...new Set(runs.flatMap((r) => Object.keys(r.summary || {})))].filter((k) => /^(theta_mean_deg|theta_sd_deg|phi_deg|phi_err_deg|v_bar_mean|avalanches)$/.test(k));
  const table = el("table", { "aria-label": "differing parameters" },
    el("thead", {}, el("tr", {}, el("th", { text: "parameter" }), runs.map((r, k) => el("th", {}, el("span", { style: `color:${colors[k % colors.length]}`, text: "■ " }), el("a", { href: "#/run/" + r.id, class: "mono", text: r.id }))))),
    el("tbody", {},
      differing.map((k) => el("tr", {}, el("td", { class: "mono", text: k }), flat.map((f) => el("td", { class: "mono", text: f[k] === undefined ? "–" : String(f[k]) })))),
      summaryKeys.map((k) => el("tr", {}, el("td", { class: "mono", text: "summary." + k }), runs.map((r) => el("td", { class: "mono", text: fmt((r.summary || {})[k], 5) }))))));
  main.append(el("div", { class: "panel" }, el("h2", { text: differing.length ? "Where they differ" : "The runs have the same parameters" }), table));
}

function fieldId(pointer) { return "f" + pointer.replace(/[^A-Za-z0-9]/g, "_"); }

async function viewSubmit(main, q) {
  main.append(el("h1", { text: "Submit a run" }));
  const scenarios = (await api("/scenarios")).scenarios;
  const scenarioName = q.scenario && scenarios.some((s) => s.name === q.scenario) ? q.scenario : scenarios[0].name;
  const scene = await api("/scenarios/" + scenarioName);
  const presetName = q.preset !== undefined ? q.preset : "quick";
  const preset = (scene.presets || []).find((p) => p.name === presetName);
  const effective = (p) => (preset && preset.overrides && p.pointer in preset.overrides) ? preset.overrides[p.pointer] : p.default;

  const top = el("div", { class: "panel row" },
    el("div", {}, el("label", { for: "sub-scenario", text: "scenario" }),
      el("select", { id: "sub-scenario", onchange: (e) => { location.hash = "#/submit?" + new URLSearchParams({ scenario: e.target.value, preset: presetName }); } },
        scenarios.map((s) => el("option", { value: s.name, text: s.name, selected: s.name === scenarioName })))),
    el("div", {}, el("label", { for: "sub-preset", text: "start from preset" }),
      el("select", { id: "sub-preset", onchange: (e) => { location.hash = "#/submit?" + new URLSearchParams({ scenario: scenarioName, preset: e.target.value }); } },
        (scene.presets || []).map((p) => el("option", { value: p.name, text: p.name, selected: p.name === presetName })))),
    el("p", { class: "muted", style: "flex: 1 1 400px; margin: 0", text: preset ? preset.description : "" }));
  main.append(top);

  const form = el("form", { novalidate: true, "aria-label": "run parameters" });
  const groups = new Map();
  for (const p of scene.parameters) {
    if (p.pointer === "/preset") continue;
    const parts = p.pointer.split("/").filter(Boolean);
    const group = parts.length > 1 ? parts[0] : "run";
    if (!groups.has(group)) groups.set(group, []);
    groups.get(group).push(p);
  }
  for (const [group, params] of groups) {
    const fields = el("div", { class: "fields" });
    for (const p of params) {
      const id = fieldId(p.pointer);
      const def = effective(p);
      const bounds = (p.type === "number" || p.type === "integer") && p.min !== undefined ? ` in [${fmt(p.min)}, ${fmt(p.max)}]` : "";
      let input;
      if (p.type === "choice" || p.type === "boolean") {
        const options = p.type === "boolean" ? ["true", "false"] : p.choices;
        input = el("select", { id, name: p.pointer, "data-type": p.type, "aria-describedby": id + "-hint " + id + "-err" },
          el("option", { value: "", text: `default (${String(def)})` }), options.map((c) => el("option", { value: c, text: c })));
      } else {
        input = el("input", { id, name: p.pointer, type: "text", inputmode: p.type === "text" ? undefined : "decimal",
          placeholder: def === undefined ? "" : String(def), "data-type": p.type, "aria-describedby": id + "-hint " + id + "-err", size: "10" });
      }
      fields.append(el("div", { class: "field" },
        el("label", { for: id, text: p.pointer.split("/").pop() + (p.unit ? ` (${p.unit})` : "") }), input,
        el("div", { class: "hint", id: id + "-hint", text: p.description + bounds }),
        el("div", { class: "field-error", id: id + "-err", role: "alert" })));
    }
    form.append(el("fieldset", {}, el("legend", { text: group }), fields));
  }
  const estimateBox = el("div", { class: "panel estimate", "aria-live": "polite", id: "estimate" }, "Estimate: –");
  const errorSlot = el("div");
  const submitButton = el("button", { type: "submit", text: "Submit run" });
  const estimateButton = el("button", { type: "button", class: "secondary", text: "Estimate (dry run)" });
  form.append(errorSlot, el("div", { class: "buttons" }, estimateButton, submitButton));
  main.append(estimateBox, el("div", { class: "panel" }, form));

  const body = () => {
    const out = { scenario: scenarioName };
    if (presetName) out.preset = presetName;
    for (const input of form.querySelectorAll("[name]")) {
      const raw = input.value.trim();
      if (raw === "") continue;
      let v = raw;
      const type = input.dataset.type;
      if (type === "boolean") v = raw === "true";
      else if (type === "number" || type === "integer") v = isFinite(Number(raw)) ? Number(raw) : raw;  // the API names a non-number
      const parts = input.name.split("/").filter(Boolean);
      let o = out;
      for (const k of parts.slice(0, -1)) o = o[k] = o[k] || {};
      o[parts[parts.length - 1]] = v;
    }
    return out;
  };
  const clearErrors = () => {
    errorSlot.replaceChildren();
    for (const e of form.querySelectorAll(".field-error")) e.textContent = "";
    for (const e of form.querySelectorAll("[aria-invalid]")) e.removeAttribute("aria-invalid");
  };
  // Focus moves to the first bad field only on an explicit action, not while typing.
  const showErrors = (err, focusFirst) => {
    const problems = (err.problem && err.problem.errors && err.problem.errors.length) ? err.problem.errors
                    : [{ pointer: err.problem && err.problem.pointer, detail: err.message }];
    let first = null, unplaced = [];
    for (const p of problems) {
      const input = p.pointer ? document.getElementById(fieldId(p.pointer)) : null;
      if (input) {
        input.setAttribute("aria-invalid", "true");
        document.getElementById(input.id + "-err").textContent = p.detail;
        first = first || input;
      } else unplaced.push((p.pointer ? p.pointer + ": " : "") + p.detail);
    }
    if (unplaced.length) errorSlot.append(el("div", { class: "error-box", role: "alert", text: unplaced.join("\n") }));
    if (first && focusFirst) first.focus();
  };
  let estimateSeq = 0;
  const estimate = async (focusErrors) => {
    if (!form.isConnected) return;  // the view was left (a blur on leaving fires change)
    const mine = ++estimateSeq;
    estimateBox.textContent = "Estimate: computing…";
    try {
      const r = await postJson("/runs?dry_run=true", body());
      if (mine !== estimateSeq) return;
      clearErrors();
      const e = r.estimate || {};
      estimateBox.replaceChildren(el("strong", { text: "Estimate: " }),
        `${fmt(e.steps, 3)} steps, about ${fmtSeconds(e.wall_seconds)} of wall time on one thread; `,
        `dt = ${fmt(e.dt)} T (${e.dt_source}, ${fmt(e.dt_over_limit, 3)} of the stability limit), `,
        `${fmt(e.spheres)} spheres, ${fmtBytes(e.memory_bytes)} of memory.`);
    } catch (err) {
      if (mine !== estimateSeq) return;
      estimateBox.textContent = "Estimate: not available until the parameters are valid.";
      clearErrors();
      if (err instanceof ApiError) showErrors(err, focusErrors); else errorSlot.append(errorBox(err));
    }
  };
  let debounce = null;
  form.addEventListener("input", () => { clearTimeout(debounce); debounce = setTimeout(() => estimate(false), 500); });
  form.addEventListener("change", () => { clearTimeout(debounce); debounce = setTimeout(() => estimate(false), 200); });
  estimateButton.addEventListener("click", () => estimate(true));
  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    submitButton.disabled = true;
    try {
      const r = await postJson("/runs", body());
      location.hash = "#/run/" + r.id;
    } catch (err) {
      clearErrors();
      if (err instanceof ApiError) showErrors(err, true); else errorSlot.append(errorBox(err));
      submitButton.disabled = false;
    }
  });
  onLeave(() => clearTimeout(debounce));
  estimate(false);
}

// ---------- router ----------
async function route() {
  for (const fn of teardown.splice(0)) { try { fn(); } catch (e) { /* leaving a view must not stop the next */ } }
  const main = document.getElementById("main");
  main.replaceChildren();
  const hash = location.hash || "#/runs";
  const [path, query] = hash.slice(1).split("?");
  const q = parseHashQuery(query);
  const parts = path.split("/").filter(Boolean);
  const section = parts[0] || "runs";
  for (const a of document.querySelectorAll("[data-nav]")) {
    if (a.dataset.nav === section) a.setAttribute("aria-current", "page"); else a.removeAttribute("aria-current");
  }
  try {
    if (section === "run" && parts[1]) await viewRun(main, parts[1]);
    else if (section === "compare") await viewCompare(main, q);
    else if (section === "submit") await viewSubmit(main, q);
    else await viewRuns(main, q);
  } catch (err) {
    main.append(errorBox(err));
  }
}

async function pollHealth() {
  try {
    const h = await api("/health");
    const s = h.scheduler || {};
    document.getElementById("health").textContent = `${s.running || 0} running, ${s.queued || 0} queued · ${(h.engine_version || "").split(" (")[0]}`;
  } catch (err) {
    document.getElementById("health").textContent = "daemon not reachable";
  }
}

window.addEventListener("hashchange", () => { route(); document.getElementById("main").focus(); });
window.addEventListener("DOMContentLoaded", () => {
  route();
  pollHealth();
  setInterval(pollHealth, 10000);
});
