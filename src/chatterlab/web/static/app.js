// chatterlab serve: the page's script.  It computes nothing: every number comes from the JSON API
// (chatterlab.web.app), which calls the same functions as the command line.
"use strict";

const PLOT_CONFIG = { responsive: true, displaylogo: false };
// Result panels beyond the lobes register here: {page: "model-page", draw(payload, element)}.
// Milling and "why" (the limiting mode and elements) add theirs; the API adds the data to its payload.
const PANELS = [];
// point[source]: an operating point was asked for on that page — judged again with every new diagram.
const state = { latencyMs: {}, lobes: {}, modelParameters: [], busy: {}, again: {}, point: {} };
window.chatterlab = state;

const $ = (root, selector) => root.querySelector(selector);
const shown = (v) => (Math.abs(v) >= 1e5 || (v !== 0 && Math.abs(v) < 1e-3) ? v.toExponential(3) : String(Number(v.toPrecision(4))));
const fmt = (x, digits) => (x === null || x === undefined ? "—" : Number(x).toFixed(digits));

function pageOf(element) { return element.closest(".page"); }

function clearMessages(page) {
  page.querySelectorAll(".msg").forEach((m) => { m.textContent = ""; m.classList.remove("warning"); });
}

function showMessage(page, field, text, warning) {
  // A model's message names its file: it belongs to the parameter just changed.
  if (page.id === "model-page" && field === "file" && state.lastChanged) field = state.lastChanged;
  let box = page.querySelector(`.msg[data-field="${CSS.escape(field || "")}"]`) || page.querySelector('.msg[data-field=""]');
  box.textContent = box.textContent ? `${box.textContent} ${text}` : text;
  box.classList.toggle("warning", Boolean(warning));
}

// POST to the API; a bad input answers {error, field}: shown next to that field, then thrown.
async function api(page, path, body, isFile) {
  const response = await fetch(path, {
    method: "POST",
    headers: isFile ? { "Content-Type": "application/octet-stream" } : { "Content-Type": "application/json" },
    body: isFile ? body : JSON.stringify(body),
  });
  const timing = /compute;dur=([\d.]+)/.exec(response.headers.get("Server-Timing") || "");
  state.computeMs = timing ? Number(timing[1]) : null;
  let data;
  try { data = await response.json(); } catch (e) { data = { error: `server answered ${response.status}`, field: "" }; }
  if (!response.ok) {
    showMessage(page, data.field, data.error);
    throw new Error(data.error);
  }
  for (const note of data.notes || []) showMessage(page, noteField(page, note), note, true);
  return data;
}

// The field a note is about: the flag it starts with, else the first flag it names that has a field
// on this page ("no cross FRF given (--frf-xy/--frf-yx): …"), else the file's.
function noteField(page, note) {
  const first = /^(--[a-z0-9-]+)[ :]/.exec(note);
  if (first) return first[1];
  for (const [flag] of note.matchAll(/--[a-z][a-z0-9-]*/g)) {
    if (page.querySelector(`.msg[data-field="${CSS.escape(flag)}"]`)) return flag;
  }
  return "file";
}

function fields(page) {
  const out = {};
  page.querySelectorAll("aside input[name], aside select[name]").forEach((el) => {
    out[el.name] = el.type === "checkbox" ? el.checked : el.value;
  });
  return out;
}

// ---------------------------------------------------------------------------------------- lobes

// The limit is named as the server names it (payload.limit): b_lim for turning, a_lim (axial depth) for milling.
function lobeTraces(payload) {
  const lobes = payload.lobes, env = payload.envelope, limit = payload.limit;
  const hover = `%{x:.0f} rpm<br>${limit.symbol} %{y:.4f} ${limit.unit}<br>%{customdata[0]:.1f} Hz, lobe N = %{customdata[1]}<extra>%{fullData.name}</extra>`;
  return [
    {
      name: "lobes", x: lobes.speed_rpm, y: lobes.b_lim_mm, mode: "lines", line: { color: "#9bb4cc", width: 1 },
      customdata: lobes.speed_rpm.map((_, i) => [lobes.chatter_freq_hz[i], lobes.N[i]]), hovertemplate: hover,
    },
    {
      name: "envelope", x: env.speed_rpm, y: env.b_lim_mm, mode: "lines", line: { color: "#24476b", width: 2.5 },
      fill: "tozeroy", fillcolor: "rgba(80, 170, 90, 0.12)",
      customdata: env.speed_rpm.map((_, i) => [env.chatter_freq_hz[i], env.N[i]]), hovertemplate: hover,
    },
    {
      name: "pockets", x: payload.pockets.map((p) => p.speed_rpm), y: payload.pockets.map((p) => p.b_lim_mm),
      mode: "markers", marker: { symbol: "triangle-down", size: 10, color: "#1b7a2b" },
      customdata: payload.pockets.map((p) => [null, p.N]), hovertemplate: `pocket %{x:.0f} rpm, ${limit.symbol} %{y:.4f} ${limit.unit}<extra></extra>`,
    },
  ];
}

function lobeLayout(payload) {
  const [lo, hi] = payload.speed_range_rpm;
  return {
    margin: { l: 60, r: 20, t: 30, b: 50 }, hovermode: "closest", showlegend: false,
    title: { text: `${payload.limit.symbol},min = ${fmt(payload.summary.b_lim_min_mm, 3)} ${payload.limit.unit} at ${fmt(payload.summary.speed_rpm_at_min, 0)} rpm`, font: { size: 14 } },
    xaxis: { title: { text: "spindle speed (rpm)" }, range: [lo, hi] },
    yaxis: { title: { text: payload.limit.axis }, range: [0, payload.top_mm] },
  };
}

async function drawLobes(page, payload, t0) {
  const source = page.dataset.source;
  const div = document.getElementById(`${source}-lobes`);
  state.lobes[source] = payload;
  nameLimit(page, payload.limit);
  if (state.point[source]) showVerdict(page, payload.operating_point);  // judged on these lobes, or none
  await redrawLobes(source);
  $(page, ".statement").textContent = payload.statement;
  const body = $(page, ".pockets tbody");
  body.innerHTML = "";
  for (const p of payload.pockets) {
    const row = body.insertRow();
    row.dataset.speedRpm = p.speed_rpm; row.dataset.bLimMm = p.b_lim_mm; row.dataset.n = p.N;
    for (const text of [fmt(p.speed_rpm, 0) + (p.edge ? " (range end)" : ""), fmt(p.b_lim_mm, 3), p.N]) row.insertCell().textContent = text;
  }
  for (const panel of PANELS) if (panel.page === page.id) panel.draw(payload, $(page, "#model-panels"));
  if (!div.dataset.wired) wireLobePlot(page, div);
  const ms = performance.now() - t0;
  state.latencyMs[source] = ms;
  div.dispatchEvent(new CustomEvent("lobes-drawn", { detail: { ms, answeredMs: state.answeredMs, computeMs: state.computeMs } }));
}

// The lobes of `source` with its operating point, if it has a verdict.
async function redrawLobes(source) {
  const payload = state.lobes[source];
  if (!payload) return;
  const traces = lobeTraces(payload);
  const op = state[`op_${source}`];
  if (op) traces.push(operatingTrace(op));
  await Plotly.react(document.getElementById(`${source}-lobes`), traces, lobeLayout(payload), PLOT_CONFIG);
}

// The labels of the page that name the limit: the pocket table's depth column, the operating point's depth,
// the hover readout (back to its hint: what it read was on the lobes before).
function nameLimit(page, limit) {
  $(page, ".pockets .limit-column").textContent = `${limit.symbol} ${limit.unit}`;
  $(page, ".point-depth").textContent = `${limit.quantity} (${limit.unit})`;
  const readout = $(page, ".readout");
  readout.dataset.hint ??= readout.textContent;
  for (const key of ["trace", "speedRpm", "bLimMm", "chatterFreqHz", "n"]) delete readout.dataset[key];
  readout.textContent = readout.dataset.hint;
  readout.dataset.symbol = limit.symbol;
}

// The verdict on the operating point (the API's answer), or none: the marker goes with it.
function showVerdict(page, result) {
  const source = page.dataset.source;
  const verdict = $(page, ".verdict");
  state[`op_${source}`] = result || null;
  for (const key of ["stable", "marginMm", "bLimMm", "speedRpm", "widthMm"]) delete verdict.dataset[key];
  verdict.classList.remove("pending");
  if (!result) { verdict.textContent = ""; verdict.className = "verdict"; return; }
  verdict.textContent = result.text;
  verdict.className = `verdict ${result.stable ? "stable" : "chatter"}`;
  Object.assign(verdict.dataset, {
    stable: result.stable, marginMm: result.margin_mm, bLimMm: result.b_lim_mm, speedRpm: result.speed_rpm, widthMm: result.width_mm,
  });
}

function operatingTrace(op) {
  return {
    name: "operating point", x: [op.speed_rpm], y: [op.width_mm], mode: "markers", hoverinfo: "skip",
    marker: { symbol: "x", size: 13, color: op.stable ? "#1b7a2b" : "#b00020", line: { width: 2 } },
  };
}

function wireLobePlot(page, div) {
  div.dataset.wired = "1";
  const readout = $(page, ".readout");
  div.on("plotly_hover", (event) => {
    const p = event.points[0];
    if (!p || p.customdata === undefined || p.customdata[0] === null) return;
    Object.assign(readout.dataset, { trace: p.data.name, speedRpm: p.x, bLimMm: p.y, chatterFreqHz: p.customdata[0], n: p.customdata[1] });
    readout.textContent = `${p.data.name}: ${fmt(p.x, 0)} rpm · ${readout.dataset.symbol} ${fmt(p.y, 4)} mm · chatter ${fmt(p.customdata[0], 1)} Hz · lobe N = ${p.customdata[1]}`;
  });
  // A click anywhere on the plot area is an operating point (Plotly's click event needs a trace under it).
  div.addEventListener("click", (event) => {
    const layout = div._fullLayout, xa = layout.xaxis, ya = layout.yaxis;
    const box = div.getBoundingClientRect();
    const px = event.clientX - box.left - xa._offset, py = event.clientY - box.top - ya._offset;
    if (px < 0 || py < 0 || px > xa._length || py > ya._length) return;
    $(page, 'input[name="--speed"]').value = xa.p2l(px).toFixed(0);
    $(page, 'input[name="--width"]').value = ya.p2l(py).toFixed(4);
    checkPoint(page);
  });
}

function pointFields(page) {
  return { "--speed": $(page, 'input[name="--speed"]').value, "--width": $(page, 'input[name="--width"]').value };
}

async function checkPoint(page) {
  const source = page.dataset.source;
  state.point[source] = true;
  // Lobes being computed: the point is judged in their answer (a check now could judge the lobes before).
  if (state.busy[source]) { state.again[source] = performance.now(); return; }
  clearMessages(page);
  try {
    showVerdict(page, await api(page, "/api/check", { source, ...pointFields(page) }));
  } catch (e) { showVerdict(page, null); }
  await redrawLobes(source);
  $(page, ".verdict").dispatchEvent(new CustomEvent("checked"));
}

// One computation at a time per page; a change during one runs again with the newest inputs.
async function computeLobes(page) {
  const source = page.dataset.source;
  const t0 = performance.now();
  if (state.busy[source]) { state.again[source] = t0; return; }
  state.busy[source] = true;
  clearMessages(page);
  if (state.point[source]) $(page, ".verdict").classList.add("pending");  // the lobes' before: greyed until judged again
  try {
    const body = fields(page);
    if (state.point[source]) Object.assign(body, pointFields(page));
    let path = "/api/frf/lobes";
    if (source === "model") {
      path = "/api/model/lobes";
      body.values = Object.fromEntries(state.modelParameters.map((p) => [p.path, p.value]));
    }
    const payload = await api(page, path, body);
    state.answeredMs = performance.now() - t0;  // the request alone: the rest of the latency is drawing
    await drawLobes(page, payload, t0);
    if (source === "model") drawTable(page, payload.table);
  } catch (e) {
    if (state.point[source]) { showVerdict(page, null); await redrawLobes(source); }  // not judged on new lobes
    page.dispatchEvent(new CustomEvent("lobes-failed"));
  } finally {
    state.busy[source] = false;
    if (state.again[source]) { state.again[source] = 0; computeLobes(page); }
  }
}

// ---------------------------------------------------------------------------------------- FRF page

function drawFrf(payload) {
  const f = payload.freq_hz;
  const reim = [], magph = [];
  for (const c of payload.curves) {
    reim.push({ name: `Re ${c.name}`, x: f, y: c.re, mode: "lines" }, { name: `Im ${c.name}`, x: f, y: c.im, mode: "lines" });
    magph.push({ name: `|G| ${c.name}`, x: f, y: c.mag, mode: "lines" }, { name: `phase ${c.name}`, x: f, y: c.phase_deg, mode: "lines", yaxis: "y2" });
  }
  const base = { margin: { l: 70, r: 20, t: 30, b: 80 }, legend: { orientation: "h", y: -0.3 } };
  Plotly.react("frf-reim", reim, { ...base, title: { text: "real / imaginary (m/N)", font: { size: 13 } }, xaxis: { title: { text: "frequency (Hz)" } } }, PLOT_CONFIG);
  Plotly.react("frf-magph", magph, {
    ...base, title: { text: "magnitude (m/N) / phase (deg)", font: { size: 13 } },
    grid: { rows: 2, columns: 1 }, xaxis: { title: { text: "frequency (Hz)" } },
    yaxis: { type: "log", domain: [0.45, 1] }, yaxis2: { domain: [0, 0.4], range: [-180, 180], anchor: "x" },
  }, PLOT_CONFIG);
}

// The cut's fields of the operation chosen; the turning channels only for an n×n FRF.
function showOperation(page) {
  const milling = $(page, 'select[name="operation"]').value === "milling";
  $(page, ".milling-fields").hidden = !milling;
  $(page, ".turning-fields").hidden = milling;
  $(page, ".channels").hidden = milling || page.dataset.pointFrf !== "nxn";
}

async function uploadFrf(page, file) {
  clearMessages(page);
  try {
    const payload = await api(page, `/api/frf?name=${encodeURIComponent(file.name)}`, file, true);
    $(page, "#frf-info").textContent = `${payload.file}: ${payload.shape.join("×")} ${payload.form}, ${payload.freq_hz.length} frequencies`;
    page.dataset.pointFrf = payload.shape[0] === 1 && payload.shape[1] === 1 ? "1x1" : "nxn";
    showOperation(page);
    for (const name of ["--normal", "--tangent"]) {
      const select = $(page, `select[name="${name}"]`);
      select.innerHTML = payload.channels.map((c) => `<option>${c}</option>`).join("");
    }
    if (payload.channels.length > 1) $(page, 'select[name="--tangent"]').selectedIndex = 1;
    drawFrf(payload);
    $(page, "#fit-modes tbody").innerHTML = "";  // the modal fit was of the file before
    Plotly.purge("fit-stab");
    await computeLobes(page);
  } catch (e) { /* the message is next to the drop zone */ }
}

// One channel of a milling tool tip given one file per channel (as --frf-yy … of chatterlab lobes).
async function uploadChannel(page, channel, file) {
  clearMessages(page);
  const box = $(page, `.channel[data-channel="${channel}"]`);
  try {
    const info = await api(page, `/api/frf/channel?channel=${channel}&name=${encodeURIComponent(file.name)}`, file, true);
    $(box, ".channel-file").textContent = `${info.file}: ${info.shape.slice(0, 2).join("×")}, ${info.shape[2]} frequencies`;
    $(box, ".remove-channel").hidden = false;
  } catch (e) { return; }  // the message is next to the channel; its previous file stays
  if (page.dataset.pointFrf) await computeLobes(page);
}

async function removeChannel(page, channel) {
  clearMessages(page);
  const box = $(page, `.channel[data-channel="${channel}"]`);
  try { await api(page, "/api/frf/channel/remove", { channel }); } catch (e) { return; }
  $(box, ".channel-file").textContent = ""; $(box, ".remove-channel").hidden = true;
  if (page.dataset.pointFrf) await computeLobes(page);
}

async function fitModes(page) {
  clearMessages(page);
  try {
    const fit = await api(page, "/api/frf/fit", { "--band": $(page, 'input[name="--band"]').value, "--modes": $(page, 'input[name="--modes"]').value });
    const body = $(page, "#fit-modes tbody");
    body.innerHTML = "";
    fit.modes.forEach((m, i) => {
      const row = body.insertRow();
      for (const text of [i + 1, fmt(m.freq_hz, 2), fmt(m.zeta, 4), m.k_n_per_m === null ? "—" : Number(m.k_n_per_m).toExponential(3)]) row.insertCell().textContent = text;
    });
    const s = fit.stabilization;
    const names = ["new", "frequency stable", "frequency and damping stable", "stable"];
    const symbols = ["circle-open", "diamond-open", "square-open", "cross"];
    const traces = names.map((name, status) => {
      const idx = s.status.map((v, i) => (v === status ? i : -1)).filter((i) => i >= 0);
      return { name, x: idx.map((i) => s.freq_hz[i]), y: idx.map((i) => s.order[i]), mode: "markers", marker: { symbol: symbols[status], size: 7 } };
    });
    traces.push({ name: "Σ |G|/rms", x: s.sum_freq_hz, y: s.sum_mag, mode: "lines", yaxis: "y2", line: { color: "#555", width: 1 } });
    Plotly.react("fit-stab", traces, {
      margin: { l: 60, r: 60, t: 30, b: 80 }, title: { text: "stabilisation diagram", font: { size: 13 } },
      xaxis: { title: { text: "frequency (Hz)" }, range: fit.band_hz }, yaxis: { title: { text: "model order" } },
      yaxis2: { overlaying: "y", side: "right", type: "log" }, legend: { orientation: "h", y: -0.2 },
      shapes: fit.modes.map((m) => ({ type: "line", xref: "x", yref: "paper", x0: m.freq_hz, x1: m.freq_hz, y0: 0, y1: 1, line: { dash: "dash", color: "green", width: 1 } })),
    }, PLOT_CONFIG);
    const fitted = fit.synthesized;
    Plotly.addTraces("frf-reim", [
      { name: "Re fit", x: fitted.freq_hz, y: fitted.re, mode: "lines", line: { dash: "dot" } },
      { name: "Im fit", x: fitted.freq_hz, y: fitted.im, mode: "lines", line: { dash: "dot" } },
    ]);
  } catch (e) { /* shown next to the field */ }
}

// ---------------------------------------------------------------------------------------- model page

function sliderToValue(p, position) {
  const t = position / 1000;
  return p.scale === "log" ? p.min * Math.pow(p.max / p.min, t) : p.min + t * (p.max - p.min);
}

function valueToSlider(p, value) {
  const t = p.scale === "log" ? Math.log(value / p.min) / Math.log(p.max / p.min) : (value - p.min) / (p.max - p.min);
  return Math.round(1000 * Math.min(1, Math.max(0, t)));
}

function drawParameters(page, info) {
  const box = $(page, "#model-parameters");
  box.innerHTML = "";
  state.modelParameters = info.parameters.map((p) => ({ ...p }));
  state.lastChanged = null;
  for (const p of state.modelParameters) {
    const div = document.createElement("div");
    div.className = "param";
    div.innerHTML = `<div>${p.label} <small>(${p.unit})</small></div>
      <input type="range" min="0" max="1000" data-path="${p.path}" value="${valueToSlider(p, p.value)}">
      <input class="value" data-path="${p.path}" value="${shown(p.value)}">
      <div class="msg" data-field="${p.path}"></div>`;
    const [slider, number] = div.querySelectorAll("input");
    slider.addEventListener("input", () => { p.value = sliderToValue(p, Number(slider.value)); number.value = shown(p.value); });
    slider.addEventListener("change", () => { state.lastChanged = p.path; computeLobes(page); });
    number.addEventListener("change", () => {
      state.lastChanged = p.path; p.value = Number(number.value); slider.value = valueToSlider(p, p.value); computeLobes(page);
    });
    box.appendChild(div);
  }
}

function drawTable(page, table) {
  $(page, "#model-table-title").textContent = table.title;
  const t = $(page, "#model-table");
  t.tHead.innerHTML = "<tr>" + table.columns.map((c) => `<th>${c}</th>`).join("") + "</tr>";
  t.tBodies[0].innerHTML = "";
  for (const row of table.rows) {
    const tr = t.tBodies[0].insertRow();
    for (const v of row) tr.insertCell().textContent = typeof v === "number" ? (Number.isInteger(v) ? v : v.toPrecision(4)) : v;
  }
}

async function loadModel(page, request) {
  clearMessages(page);
  state.lastChanged = null;
  try {
    const info = await request();
    $(page, "#model-info").textContent = `${info.name}: tool point ${info.point}, drives ${info.drives.join(", ") || "none"}`;
    $(page, 'input[name="--speed-rpm"]').value = info.speed_rpm;
    drawParameters(page, info);
    await computeLobes(page);
  } catch (e) { /* shown next to the field */ }
}

// ---------------------------------------------------------------------------------------- study page

async function uploadStudy(page, file) {
  clearMessages(page);
  try {
    const s = await api(page, `/api/study?name=${encodeURIComponent(file.name)}`, file, true);
    const sum = s.summary;
    $(page, "#study-info").textContent = `${sum.name}: ${sum.combination}, ${sum.n_finished} of ${sum.n_points} points finished, ${sum.n_failed} failed`;
    const unit = s.unit || "";
    if (s.tornado.length) {
      const bars = s.tornado.slice().reverse();
      Plotly.react("study-tornado", [
        { type: "bar", orientation: "h", name: "low end", y: bars.map((b) => b.path), x: bars.map((b) => b.low) },
        { type: "bar", orientation: "h", name: "high end", y: bars.map((b) => b.path), x: bars.map((b) => b.high) },
      ], { title: { text: `tornado: ${s.output} (${unit})`, font: { size: 13 } }, barmode: "group", margin: { l: 220, r: 20, t: 30, b: 40 } }, PLOT_CONFIG);
    }
    const n = s.sensitivity.length;
    const traces = s.sensitivity.map((p, j) => ({ name: p.path, x: p.x, y: p.y, mode: "markers", xaxis: `x${j + 1}`, yaxis: `y${j + 1}` }));
    const layout = { title: { text: `sensitivity: ${s.output} (${unit})`, font: { size: 13 } }, grid: { rows: 1, columns: n, pattern: "independent" }, margin: { t: 30 }, showlegend: false };
    s.sensitivity.forEach((p, j) => { layout[`xaxis${j + 1}`] = { title: { text: `${p.path} (${p.unit})` } }; });
    Plotly.react("study-sensitivity", traces, layout, PLOT_CONFIG);
    if (s.probability) {
      const pr = s.probability;
      Plotly.react("study-probability", [{ type: "heatmap", x: pr.speed_rpm, y: pr.width_mm, z: pr.p_stable, zmin: 0, zmax: 1, colorscale: "RdYlGn" }],
        { title: { text: "probability of a stable cut", font: { size: 13 } }, xaxis: { title: { text: "spindle speed (rpm)" } }, yaxis: { title: { text: "depth (mm)" } } }, PLOT_CONFIG);
    } else {
      Plotly.purge("study-probability");
    }
    page.dispatchEvent(new CustomEvent("study-drawn"));
  } catch (e) { /* shown at the drop zone */ }
}

// ---------------------------------------------------------------------------------------- wiring

function wireDrop(zone, input, handle) {
  const page = pageOf(zone);
  input.addEventListener("change", () => { if (input.files.length) handle(page, input.files[0]); input.value = ""; });
  zone.addEventListener("dragover", (e) => { e.preventDefault(); zone.classList.add("over"); });
  zone.addEventListener("dragleave", () => zone.classList.remove("over"));
  zone.addEventListener("drop", (e) => {
    e.preventDefault(); zone.classList.remove("over");
    if (e.dataTransfer.files.length) handle(page, e.dataTransfer.files[0]);
  });
}

// An export: saved under the server's file name, or its one-line message when there is nothing yet.
async function download(page, url) {
  clearMessages(page);
  const response = await fetch(url);
  if (!response.ok) {
    const data = await response.json();
    showMessage(page, data.field, data.error);
    return;
  }
  const name = /filename="([^"]+)"/.exec(response.headers.get("Content-Disposition") || "");
  const link = document.createElement("a");
  link.href = URL.createObjectURL(await response.blob());
  link.download = name ? name[1] : "chatterlab-export";
  document.body.appendChild(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(link.href), 10000);
}

function wire() {
  document.querySelectorAll(".tab").forEach((tab) => tab.addEventListener("click", () => {
    document.querySelectorAll(".tab, .page").forEach((el) => el.classList.remove("active"));
    tab.classList.add("active");
    document.getElementById(tab.dataset.page).classList.add("active");
    window.dispatchEvent(new Event("resize"));  // Plotly sizes a plot drawn while hidden
  }));
  wireDrop($(document, "#frf-drop"), $(document, "#frf-file"), uploadFrf);
  const frfPage = $(document, "#frf-page");
  $(frfPage, 'select[name="operation"]').addEventListener("change", () => showOperation(frfPage));
  frfPage.querySelectorAll(".channel").forEach((box) => {
    const channel = box.dataset.channel;
    wireDrop($(box, "label"), $(box, "input[type=file]"), (page, file) => uploadChannel(page, channel, file));
    $(box, ".remove-channel").addEventListener("click", () => removeChannel(frfPage, channel));
  });
  wireDrop($(document, "#study-drop"), $(document, "#study-file"), uploadStudy);
  const modelPage = $(document, "#model-page");
  wireDrop($(document, "#model-drop"), $(document, "#model-file"), (page, file) =>
    loadModel(page, () => api(page, `/api/model?name=${encodeURIComponent(file.name)}`, file, true)));
  $(modelPage, ".builtin").addEventListener("click", (e) =>
    loadModel(modelPage, () => api(modelPage, "/api/model/builtin", { model: e.target.dataset.model })));
  document.querySelectorAll("#frf-page, #model-page").forEach((page) => {
    $(page, ".compute").addEventListener("click", () => computeLobes(page));
    page.querySelectorAll("aside input[name], aside select[name]").forEach((el) => el.addEventListener("change", () => computeLobes(page)));
    $(page, ".check").addEventListener("click", () => checkPoint(page));
  });
  $(document, "#frf-page .fit").addEventListener("click", (e) => fitModes(pageOf(e.target)));
  document.querySelectorAll("[data-export]").forEach((a) => {
    a.href = `/api/export?what=${a.dataset.export}&format=${a.dataset.format}`;
    a.addEventListener("click", (event) => { event.preventDefault(); download(pageOf(a), a.href); });
  });
  document.querySelectorAll("[data-image]").forEach((b) => b.addEventListener("click", () =>
    Plotly.downloadImage(b.dataset.image, { format: b.dataset.format, filename: b.dataset.image, width: 1000, height: 500 })));
}

wire();
