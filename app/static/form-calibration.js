/* The calibration tab: upload a CSV of measurements, run the calibration job (progress,
 * cancel), show the two plots (data over the fitted model; profile likelihoods) and the
 * fitted values, and "Use these values", which writes the fitted parameters into the design
 * form's parameter fields. Route paths come from the page (#shimmy-api). */
import { $, API, TERMINAL, jobPath, state } from "./form-state.js";
import { paramInputs, markChanged } from "./form-model.js";
import { setInput } from "./form-request.js";
import { apiFetch, openEvents } from "./form-auth.js";
import { CONFIG, WHEEL_COLORS, baseLayout, draw, num, wheelLabel } from "./plot-base.js";

const cal = { job: null, result: null, es: null };
const el = (id) => document.getElementById(id);
const status = (t) => { el("cal-status").textContent = t; };

function problem(d) { return (d.field ? d.field + ": " : "") + (d.msg || "invalid"); }

async function submit(ev) {
  ev.preventDefault();
  const file = el("cal-file").files[0];
  el("cal-errors").textContent = "";
  if (!file) { el("cal-errors").textContent = "Choose a CSV file of measurements."; return; }
  const fit = el("cal-fit").value.split(",").map((s) => s.trim()).filter(Boolean);
  const body = { model: state.model, fit, csv: await file.text(), starts: +el("cal-starts").value || 20 };
  const mu = el("cal-mu").value.trim();
  if (mu) body.mu = mu.includes(",") ? mu.split(",").map(Number) : Number(mu);
  const bounds = el("cal-bounds").value.trim();
  if (bounds) {
    body.bounds = {};
    bounds.split(",").forEach((p) => { const [n, r] = p.split("="); if (r) body.bounds[n.trim()] = r.split(":").map(Number); });
  }
  const r = await apiFetch(API.kinds.calibration, { method: "POST", headers: { "Content-Type": "application/json", Accept: "application/json" }, body: JSON.stringify(body) });
  const j = await r.json().catch(() => ({}));
  if (r.status !== 202) {
    el("cal-errors").textContent = "Not run: " + (Array.isArray(j.detail) ? j.detail.map(problem).join("; ") : j.detail || r.statusText);
    return;
  }
  follow(j.id);
}

function follow(id) {
  cal.job = id;
  el("cal-cancel").disabled = false;
  el("cal-run").disabled = true;
  status("Calibration queued as job " + id.slice(0, 8) + "…");
  if (cal.es) cal.es.close();
  // with the API key (an EventSource cannot send it): form-auth.js's reader
  const es = openEvents(jobPath("events", id), {
    onEvent(type, data) {
      let d;
      try { d = JSON.parse(data); } catch (err) { return; }
      if (typeof d.progress === "number") {
        el("cal-progress").value = Math.round(100 * d.progress);
        status("Calibration running: " + Math.round(100 * d.progress) + " %");
      }
      if (type === "state" && TERMINAL.includes(d.state)) { es.close(); finish(id, d.state, d.message); }
    },
    onError(r) {
      if (cal.es !== es) return;
      cal.es = null;
      el("cal-cancel").disabled = true;
      el("cal-run").disabled = false;
      status("Calibration job " + id.slice(0, 8) + ": lost its event stream" + (r ? " (HTTP " + r.status + ")" : "") + "; reload the page to follow it.");
    },
  });
  cal.es = es;
}

async function finish(id, st, message) {
  el("cal-cancel").disabled = true;
  el("cal-run").disabled = false;
  if (st !== "done") { status("Calibration " + st + (message ? ": " + message : "") + "."); return; }
  const r = await apiFetch(jobPath("result", id), { headers: { Accept: "application/json" } });
  cal.result = (await r.json()).result;
  show(cal.result);
  status("Calibration done: " + cal.result.message);
}

function show(res) {
  const rows = Object.entries(res.parameters).map(([n, p]) => {
    const ci = (c) => (c ? "[" + num(c[0]) + ", " + num(c[1]) + "]" : "–");
    return "<tr><th>" + n + "</th><td>" + num(p.value, 5) + " " + p.unit + "</td><td>" + ci(p.ci95) + "</td><td>" +
      ci(p.ci95_profile) + "</td><td>" + (p.identifiable ? "yes" : "no (" + p.flat_side + " side flat)") + "</td></tr>";
  });
  el("cal-table").innerHTML = "<table><thead><tr><th>parameter</th><th>fitted</th><th>Wald 95 %</th><th>profile 95 %</th><th>identifiable</th></tr></thead><tbody>" +
    rows.join("") + "</tbody></table><p class=\"caption\">χ² " + num(res.chi2) + ", dof " + res.dof + ", p " + num(res.p_value) +
    "; multistart: " + res.multistart.converged + "/" + res.multistart.starts + " converged, best share " + num(res.multistart.best_share, 3) + "</p>";
  el("cal-results").hidden = false;
  el("cal-use").disabled = false;
  const traces = [];
  const colour = {};
  const pick = (k) => (colour[k] = colour[k] || WHEEL_COLORS[Object.keys(colour).length % WHEEL_COLORS.length]);
  res.curves.filter((c) => c.kind === "amplitude_deg").forEach((c) => {
    const k = c.condition + " " + c.excitation_deg + "° " + c.wheel;
    traces.push({ x: c.speeds_kmh, y: c.values, mode: "lines", name: "model " + wheelLabel(c.wheel) + " (" + c.condition + ")", line: { color: pick(k) } });
  });
  res.residuals.filter((r) => r.quantity === "amplitude_deg").forEach((r) => {
    const c = res.curves.find((cv) => cv.kind === "amplitude_deg" && cv.wheel === r.wheel && cv.excitation_deg === r.excitation_deg);
    const k = c ? c.condition + " " + c.excitation_deg + "° " + c.wheel : r.wheel;
    traces.push({ x: [r.speed_kmh], y: [r.value], mode: "markers", showlegend: false, marker: { color: pick(k) },
      error_y: { type: "data", array: [r.sigma] }, name: "row " + r.row });
  });
  res.residuals.filter((r) => r.quantity === "fold_kmh").forEach((r) => {
    traces.push({ x: [r.value], y: [0], mode: "markers", marker: { symbol: "triangle-down", color: "#c92a2a", size: 10 },
      error_x: { type: "data", array: [r.sigma] }, name: "measured fold " + r.row });
    if (r.model !== null) traces.push({ x: [r.model, r.model], y: [0, 1], mode: "lines", line: { color: "#c92a2a", dash: "dot" }, name: "model fold", showlegend: false });
  });
  draw(el("cal-plot-data"), { data: traces, layout: baseLayout({ xaxis: { title: { text: "speed (km/h)" } }, yaxis: { title: { text: "amplitude max |θ| (deg)" } } }), config: CONFIG });
  const prof = Object.entries(res.profiles).map(([n, p], i) => ({ x: p.values, y: p.delta_chi2, mode: "lines+markers", name: n, line: { color: WHEEL_COLORS[i % WHEEL_COLORS.length] } }));
  const xs = prof.flatMap((t) => t.x);
  if (xs.length) prof.push({ x: [Math.min(...xs), Math.max(...xs)], y: [3.841, 3.841], mode: "lines", name: "χ²(0.95, 1)", line: { color: "#333", dash: "dash" } });
  draw(el("cal-plot-profile"), { data: prof, layout: baseLayout({ xaxis: { title: { text: "parameter value" } }, yaxis: { title: { text: "Δχ² (others re-fitted)" } } }), config: CONFIG });
}

function useValues() {
  if (!cal.result) return;
  const fitted = Object.fromEntries(Object.entries(cal.result.parameters).map(([n, p]) => [n, p.value]));
  let n = 0;
  paramInputs().forEach((inp) => { if (inp.name in fitted) { setInput(inp, fitted[inp.name]); n += 1; } });
  markChanged();
  status(n + " fitted value" + (n === 1 ? "" : "s") + " copied into the design parameters.");
}

async function cancel() {
  if (cal.job) await apiFetch(jobPath("cancel", cal.job), { method: "DELETE" });
}

/** A calibration job named by ?job=ID: follow it, or show its result. */
export function openCalibrationJob(id, st) {
  el("calibration").scrollIntoView();
  if (TERMINAL.includes(st)) finish(id, st);
  else follow(id);
}

export function initCalibration() {
  const f = el("cal-form");
  if (!f) return;
  f.addEventListener("submit", submit);
  el("cal-use").addEventListener("click", useValues);
  el("cal-cancel").addEventListener("click", cancel);
  window.ShimmyCalibration = { cal, show, useValues };
}
