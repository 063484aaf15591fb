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
// The y axis has room for about 22 characters; the plot's heading names it in full.
function axisLabel(name, unit) {
  const full = unit ? name + " (" + unit + ")" : name;
  return full.length <= 22 || !unit ? full : unit;
}

// One Dygraph per series; points arrive in batches and redraws are throttled.
class LivePlot {
  constructor(container, name, unit, opts) {
    this.name = name;
    this.data = [];
    this.pending = false;
    // The note stays until the first point: Dygraph empties the div when it draws.
    this.div = el("div", { class: "plot", role: "img", "aria-label": "plot of " + name },
      el("p", { class: "muted plot-empty", text: "no points yet" }));
    container.append(this.div);
    this.graph = null;
    this.opts = Object.assign({
      labels: ["t", name], xlabel: "t (T)", ylabel: axisLabel(name, unit),
      drawPoints: false, strokeWidth: 1.2, legend: "follow", labelsKMB: false, colors: ["#1f5fa8"],
    }, opts || {});
  }
  points() { return this.data.length; }
  // A finished run's whole series: an empty one stays empty.
  set(points, final) {
    this.data = points.slice();
    if (final && !this.data.length && !this.graph) this.div.firstChild.textContent = "none recorded";
    this.schedule();
  }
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
    // A view left while it still loaded leaves plots in a detached div (Dygraph would complain).
    if (this.dead || !this.div.isConnected) return;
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

// Every stored event of these types, page after page (the API gives at most 1000 at a time).
async function allEvents(runId, types) {
  const out = [];
  for (let after = 0, more = true; more;) {
    const r = await api(`/runs/${runId}/events?limit=1000&after=${after}&types=${encodeURIComponent(types)}`);
    out.push(...r.events);
    more = r.more && r.events.length > 0;
    after = r.next_after;
  }
  return out;
}

async function seriesPoints(runId, name, maxPoints) {
  const r = await api(`/runs/${runId}/observables/${encodeURIComponent(name)}?max_points=${maxPoints}`);
  if (r.points) return r.points.map((p) => [p.t, p.value]);
  return (r.buckets || r.points || []).map((b) => [0.5 * (b.t_start + b.t_end), b.mean]);
}

// ---------- views ----------
let teardown = [];
function onLeave(fn) { teardown.push(fn); }

// Per scene the summary value the table shows as its result, and the parameter that tells its
// runs apart at a glance.
const RESULT_KEYS = { drum: "theta_mean_deg", heap: "phi_deg", silo: "flow_rate_mean" };
const SCENE_KEYS = { drum: "omega", heap: "platform_length", silo: "orifice" };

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
