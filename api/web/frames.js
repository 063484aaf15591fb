// granulard web app: frames of the grains drawn on a canvas - the run's live frame
// (GET /runs/{id}/frame.json, refreshed while it runs) and a player over its recorded
// trajectory (GET /runs/{id}/trajectory/frames/{k}).
"use strict";

const GRAIN_COLORS = ["#1f5fa8", "#2f7fc4", "#174a84", "#3b8ed0", "#285f99"];

// Draws a frame ({x, y, radius, grain, kind}) into a canvas, y up, fitted with a margin.
function drawFrame(canvas, f) {
  const ctx = canvas.getContext("2d");
  const w = canvas.width, h = canvas.height;
  ctx.fillStyle = "#fff";
  ctx.fillRect(0, 0, w, h);
  const n = f.x.length;
  if (!n) return;
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (let i = 0; i < n; ++i) {
    const r = f.radius[i];
    x0 = Math.min(x0, f.x[i] - r); x1 = Math.max(x1, f.x[i] + r);
    y0 = Math.min(y0, f.y[i] - r); y1 = Math.max(y1, f.y[i] + r);
  }
  const s = Math.min((w - 8) / Math.max(x1 - x0, 1e-9), (h - 8) / Math.max(y1 - y0, 1e-9));
  const ox = (w - s * (x1 - x0)) / 2, oy = (h - s * (y1 - y0)) / 2;
  for (const wall of [true, false]) {
    for (let i = 0; i < n; ++i) {
      if ((f.kind[i] === "wall") !== wall) continue;
      ctx.fillStyle = wall ? "#9aa3ab" : GRAIN_COLORS[((f.grain[i] % 5) + 5) % 5];
      ctx.beginPath();
      ctx.arc(ox + s * (f.x[i] - x0), h - oy - s * (f.y[i] - y0), Math.max(0.6, s * f.radius[i]), 0, 2 * Math.PI);
      ctx.fill();
    }
  }
}

function frameCanvas(label) {
  const c = el("canvas", { width: "640", height: "480", role: "img", "aria-label": label, class: "frame" });
  return c;
}

// The live picture: refreshed at most every `minMs` while the run runs (the daemon keeps one
// frame per running run, replaced at the sampling interval), then once more at the end.
class LiveFrame {
  constructor(container, runId) {
    this.runId = runId;
    this.canvas = frameCanvas("picture of the grains of run " + runId);
    this.note = el("p", { class: "muted", id: "frame-note" });
    this.canvas.hidden = true;
    container.append(this.canvas, this.note);
    this.busy = false;
    this.last = 0;
    this.refreshes = 0;
  }
  async refresh(force) {
    if (this.dead || this.busy || (!force && Date.now() - this.last < 700)) return;
    this.busy = true;
    this.last = Date.now();
    try {
      const res = await rawFetch(`/runs/${this.runId}/frame.json`, { cache: "no-store" });
      if (!res.ok) {
        if (!this.refreshes) this.note.textContent = "no picture: nothing of this run was saved";
        return;
      }
      const f = await res.json();
      if (this.dead) return;
      this.canvas.hidden = false;
      drawFrame(this.canvas, f);
      this.refreshes += 1;
      this.canvas.dataset.t = String(f.t);
      this.canvas.dataset.refreshes = String(this.refreshes);
      this.note.textContent = `t = ${fmt(f.t)} T, ${f.spheres} spheres (${{ live: "live frame", saved: "saved state", last: "the last live frame" }[f.source] || f.source})`;
    } finally { this.busy = false; }
  }
  destroy() { this.dead = true; }
}

// A player over the recorded frames: play/pause, a slider, the frame's time.
class TrajectoryPlayer {
  constructor(container, runId, info) {
    this.runId = runId;
    this.count = info.frames;
    this.k = 0;
    this.timer = null;
    this.canvas = frameCanvas("trajectory frame of run " + runId);
    this.slider = el("input", { type: "range", min: "0", max: String(Math.max(0, this.count - 1)), value: "0", step: "1",
                                "aria-label": "trajectory frame", id: "traj-slider" });
    this.label = el("span", { class: "muted mono", id: "traj-label" });
    this.play = el("button", { type: "button", class: "secondary", id: "traj-play", text: "▶ Play" });
    this.play.addEventListener("click", () => this.toggle());
    this.slider.addEventListener("input", () => { this.stop(); this.show(Number(this.slider.value)); });
    container.append(this.canvas, el("div", { class: "row player" }, this.play, this.slider, this.label));
    this.cache = new Map();
    this.show(0);
  }
  async frame(k) {
    if (this.cache.has(k)) return this.cache.get(k);
    const f = await api(`/runs/${this.runId}/trajectory/frames/${k}`);
    if (this.cache.size > 64) this.cache.delete(this.cache.keys().next().value);  // bounded
    this.cache.set(k, f);
    return f;
  }
  async show(k) {
    this.k = k;
    const f = await this.frame(k);
    if (this.dead || this.k !== k) return;
    drawFrame(this.canvas, f);
    this.slider.value = String(k);
    this.canvas.dataset.frame = String(k);
    this.label.textContent = `frame ${k + 1} / ${this.count}, t = ${fmt(f.t)} T, ${f.spheres} spheres`;
  }
  toggle() { if (this.timer) this.stop(); else this.start(); }
  start() {
    this.play.textContent = "❚❚ Pause";
    const tick = async () => {
      if (this.dead) return;
      await this.show((this.k + 1) % this.count);
      this.timer = setTimeout(tick, 120);
    };
    this.timer = setTimeout(tick, 0);
  }
  stop() {
    clearTimeout(this.timer);
    this.timer = null;
    this.play.textContent = "▶ Play";
  }
  destroy() { this.dead = true; this.stop(); }
}
