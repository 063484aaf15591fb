// granulard web app: the run page (progress, live plots over SSE, the grains' live frame, trajectory player, downloads).
"use strict";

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
    // Redrawn on each progress event: the cancel button keeps the focus it had.
    const focused = document.activeElement === cancelButton;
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
    if (focused && cancelButton.isConnected) cancelButton.focus();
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
  // The scene's domain events (from GET /scenarios/{name}: a heap's avalanches) that recur get
  // a plot of points, each at its time with its first payload field's value (an avalanche's
  // size), beside the scene's first observable (a heap's m_h(t)); a one-off event (the drum's
  // rotation_started) is a row of the events log only.
  const eventPlots = {};
  for (const t of (await api("/scenarios/" + run.scenario)).events || []) {
    const field = (t.fields || [])[0];
    if (field) eventPlots[t.type] = { field, description: t.description, points: [], plot: null };
  }
  const addEventPoints = (type, points, final) => {
    const ep = eventPlots[type];
    if (ep.plot) return ep.plot.append(points);
    ep.points.push(...points);
    if (ep.points.length < 2) return;
    const box = el("div", { class: "plot-box" }, el("h3", {}, `${type} events: ${ep.field}`, " ",
      el("span", { class: "muted", title: ep.description, text: "– " + ep.description })));
    plotsGrid.insertBefore(box, plotsGrid.children[1] || null);
    ep.plot = new LivePlot(box, `${type}.${ep.field}`, "", { ylabel: ep.field, drawPoints: true, strokeWidth: 0, pointSize: 3, xlabel: "t (T) at its start" });
    ep.plot.set(ep.points, final);
    onLeave(() => ep.plot.destroy());
  };
  const eventPoint = (e) => [e.payload.t, e.payload[eventPlots[e.type].field]];

  // Picture of the grains: the daemon's live frame while the run runs, its saved state after.
  const snapPanel = el("div", { class: "panel snapshot" }, el("h2", { text: "Grains" }));
  right.append(snapPanel);
  const picture = new LiveFrame(snapPanel, id);
  onLeave(() => picture.destroy());
  // A picture exists while the run runs (the live frame) and once a state was saved (always at
  // success; a failed or cancelled run may have none): asking earlier would only answer 404.
  if (run.status === "running" || run.status === "succeeded") picture.refresh(true);
  else picture.note.textContent = run.status === "queued" ? "no picture yet: the run has not started" : "";

  // The recorded trajectory (if the run asked for one), played here and downloadable.
  const trajPanel = el("div", { class: "panel", id: "trajectory" }, el("h2", { text: "Trajectory" }));
  right.append(trajPanel);
  let player = null;
  onLeave(() => { if (player) player.destroy(); });
  const showTrajectory = async () => {
    const info = await api(`/runs/${id}/trajectory`);
    if (player) { player.destroy(); player = null; }
    trajPanel.replaceChildren(el("h2", { text: "Trajectory" }));
    if (!info.frames) {
      trajPanel.append(el("p", { class: "muted", text: info.interval > 0 ? "no frame recorded yet" :
        "not recorded: submit with /output/trajectory_interval above 0" }));
      return;
    }
    trajPanel.append(el("p", { class: "muted", text: `${info.frames} frames every ${fmt(info.interval)} T, ${fmtBytes(info.bytes)} stored` }));
    player = new TrajectoryPlayer(trajPanel, id, info);
    trajPanel.append(el("div", { class: "buttons" },
      downloadLink(`/runs/${id}/trajectory.xyz`, id + "_trajectory.xyz", "trajectory.xyz"),
      downloadLink(`/runs/${id}/trajectory.lammpstrj`, id + ".lammpstrj", "trajectory.lammpstrj")));
  };
  showTrajectory().catch((err) => trajPanel.append(errorBox(err)));

  const dl = el("div", { class: "panel" }, el("h2", { text: "Downloads" }), el("div", { class: "buttons" },
    downloadLink(`/runs/${id}/snapshot.svg`, id + ".svg", "snapshot.svg"),
    downloadLink(`/runs/${id}/snapshot.xyz`, id + ".xyz", "snapshot.xyz"),
    downloadLink(`/runs/${id}/frame.json`, id + "_frame.json", "frame.json"),
    downloadLink(`/runs/${id}`, id + ".json", "run.json")),
    el("p", { class: "muted", text: "CSV of each observable: under its plot." }));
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
    await Promise.all(obs.map(async (o) => { plots[o.name].set(await seriesPoints(id, o.name, 2000), true); }));
    await Promise.all(Object.keys(eventPlots).map(async (type) => addEventPoints(type, (await allEvents(id, type)).map(eventPoint), true)));
    const ev = await api(`/runs/${id}/events?limit=1000&types=${encodeURIComponent("submitted,started,progress,warning,checkpoint,cancel_requested,completed,failed,cancelled,interrupted,resumed,avalanche")}`);
    for (const e of ev.events) addEventRow(e);
    if (run.status !== "succeeded") {
      if (ev.events.some((e) => e.type === "checkpoint")) picture.refresh(true);
      else picture.note.textContent = "no picture: the run ended before a state was saved";
    }
    return;
  }
  // A live run: replay from the start (every sample batch so far), then follow.
  const controller = new AbortController();
  onLeave(() => controller.abort());
  let lastProgressDraw = 0;
  const onEvent = ({ type, data }) => {
    const payload = data.payload || {};
    if (type === "samples") {
      for (const [name, pts] of Object.entries(payload.series || {})) if (plots[name]) plots[name].append(pts);
      picture.refresh(false);  // a new sample interval: the daemon's live frame moved on
      return;
    }
    addEventRow(data);
    if (eventPlots[type]) addEventPoints(type, [eventPoint(data)]);
    if (type === "progress") {
      run.progress = Object.assign({}, run.progress, payload);
      if (run.status !== "running") run.status = "running";
      if (Date.now() - lastProgressDraw > 500) { lastProgressDraw = Date.now(); renderProgress(); }
      picture.refresh(false);
    } else if (type === "resumed") {
      // The resumed run recomputes what came after its checkpoint.
      const keep = (pt) => pt[0] <= (payload.sim_time || 0);
      for (const p of Object.values(plots)) p.set(p.data.filter(keep));
      for (const ep of Object.values(eventPlots)) { ep.points = ep.points.filter(keep); if (ep.plot) ep.plot.set(ep.plot.data.filter(keep)); }
    }
    if (TERMINAL.has(type)) {
      api("/runs/" + id).then((r) => {
        run = r;
        renderProgress();
        renderSummary();
        // The saved final state replaces the live frame; a run stopped before any save keeps
        // the last live frame shown.
        if (r.status === "succeeded") picture.refresh(true);
        else if (picture.refreshes) picture.note.textContent += " - the last one before the run ended";
        showTrajectory().catch((err) => trajPanel.append(errorBox(err)));
      });
    }
  };
  streamEvents(`/runs/${id}/events?after=0`, onEvent, controller).catch((err) => {
    if (err.name !== "AbortError") eventsPanel.append(errorBox(err));
  });
}

