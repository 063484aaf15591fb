// granulard web app: the submit form built from GET /scenarios/{name}, with the dry run's estimate and field errors.
"use strict";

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
        `${fmt(e.spheres)} spheres, ${fmtBytes(e.memory_bytes)} of memory`,
        e.trajectory && e.trajectory.frames ? `; trajectory: ${fmt(e.trajectory.frames)} frames, ${fmtBytes(e.trajectory.bytes)}.` : ".");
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

