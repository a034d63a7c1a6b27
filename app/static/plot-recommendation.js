/* The recommendation's table, figure and caption. */
import { STABLE, NOFRICTION, axleLabel, num, amp, kmhIntervals, muLabel, baseLayout, axisStyle } from "./plot-base.js";

// ------------------------------------------------------------------ recommendation
export function el(tag, attrs, ...kids) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === "class") e.className = v; else if (k === "text") e.textContent = v; else e.setAttribute(k, v);
  }
  kids.flat().forEach((c) => e.append(c instanceof Node ? c : document.createTextNode(String(c))));
  return e;
}
export const STATUS = {
  ok: ["ok", "goals met"], nominal_ok: ["ok", "nominal already meets the goals"],
  margin_unreachable: ["warn", "Hopf margin not reachable"],
  shimmy_goal_unreachable: ["bad", "shimmy goal not reachable"], verification_failed: ["bad", "verification failed"],
};
export function unitOf(model, name) { const u = (model && model.units && model.units[name]) || ""; return u; }
export function sumSwing(rep) { return rep ? Object.values(rep.max_swing_deg || {}).reduce((a, b) => Math.max(a, b), 0) : null; }

/** Coexistence intervals of a design report from the sweep protocol (all axles merged). */
export function coexText(rep) {
  if (!rep) return "–";
  const seen = new Map();
  Object.values(rep.protocol_coexistence_kmh || {}).forEach((ivs) => ivs.forEach((iv) => seen.set(iv.join(","), iv)));
  return kmhIntervals([...seen.values()].sort((x, y) => x[0] - y[0]));
}
const badgeOf = (st) => (st === "ok" ? "ok" : st === "partial" ? "warn" : "bad");

/** The table of recommended values (one row per adhesion case): both Hopf margins, the max
 *  swing and the coexistence intervals before and after; below it, per case, the warnings, the
 *  margin's definition, the margin-first alternative and the message. */
export function recommendationTable(container, res, model) {
  const recs = (res.result && res.result.recommendations) || [];
  const dvs = recs.length ? recs[0].design_variables : [];
  const th = (text, sub) => el("th", { scope: "col" }, text, sub ? el("span", { class: "before", text: sub }) : "");
  const head = el("tr", {}, th("Adhesion case"),
    dvs.map((d) => th(d, unitOf(model, d) || "–")),
    th("Hopf margin", "1/s, nominal → new"), th("Max swing", "deg"), th("Coexistence", "km/h, sweep protocol"));
  const cell = (label, attrs, ...kids) => el("td", Object.assign({ "data-label": label }, attrs), el("div", { class: "v" }, ...kids));
  const unitText = (d) => d + (unitOf(model, d) ? " (" + unitOf(model, d) + ")" : "");
  const body = recs.map((r, i) => {
    const [cls, txt] = STATUS[r.status] || ["warn", r.status];
    const hm = r.hopf_margin || {};
    const res0 = r.amplitude_resolution_deg;
    const was = (text) => el("span", { class: "before", text: "was " + text });
    const stab = ((r.after || {}).stability_report || {}).status;
    return el("tr", { "data-case": String(i), "data-status": r.status },
      el("th", { scope: "row" }, muLabel(r.mu), el("br"), el("span", { class: "badge " + cls, text: txt }),
        stab && stab !== "ok" ? el("span", { class: "badge " + badgeOf(stab), "data-role": "stability-status", text: "stability report " + stab }) : ""),
      dvs.map((d) => cell(unitText(d), { "data-var": d }, was(num((r.nominal || {})[d], 4)), el("strong", { text: num((r.recommended || {})[d], 4) }))),
      cell("Hopf margin (1/s)", { "data-col": "hopf-margin" },
        el("span", { class: "before", "data-role": "margin-nominal", text: "nominal " + num(hm.nominal, 3) }),
        el("strong", { "data-role": "margin-new", text: num(hm.achieved, 3) }),
        el("span", { class: "before", text: "need ≥ " + num(hm.required, 3) }),
        el("span", { class: "badge " + (hm.met ? "ok" : "bad"), text: hm.met ? "met" : "not met" })),
      cell("Max swing (deg)", { "data-col": "swing" }, was(amp(sumSwing(r.before), 3, res0)), el("strong", { text: amp(sumSwing(r.after), 3, res0) })),
      cell("Coexistence (km/h)", { "data-col": "coexistence" }, was(coexText(r.before)), el("strong", { text: coexText(r.after) })));
  });
  const table = el("table", { class: "rec", id: "rec-values" },
    el("caption", { class: "visually-hidden", text: "Recommended design values per adhesion case, with the Hopf margin" }),
    el("thead", {}, head), el("tbody", {}, body));
  container.replaceChildren(table, ...recs.map((r, i) => explainCase(r, i, model)));
}

/** What one case says beyond the table, in words. */
export function explainCase(r, i, model) {
  const hm = r.hopf_margin || {};
  const box = el("div", { class: "rec-explain", "data-case": String(i) }, el("h3", { text: "Case " + (i + 1) + ": " + muLabel(r.mu) }));
  (r.warnings || []).forEach((w) => box.append(el("p", { class: "warn", role: "note", "data-role": "warning" }, el("strong", { text: "Warning: " }), w)));
  if (hm.definition) box.append(el("p", { class: "definition", "data-role": "margin-definition", text: hm.definition }));
  const folds = (rep) => (rep && rep.fold_coexistence_kmh ? kmhIntervals(rep.fold_coexistence_kmh) : "not computed");
  box.append(el("p", { class: "rec-msg", "data-role": "coexistence" },
    "Coexisting attractors from the stability report (folds of cycles): nominal " + folds(r.before) + ", recommended " + folds(r.after) +
    "; from the sweep protocol: nominal " + coexText(r.before) + ", recommended " + coexText(r.after) + "."));
  const mf = r.margin_first;
  if (mf) {
    const vals = Object.entries(mf.design || {}).map(([k, v]) => k + " " + num(v, 4) + (unitOf(model, k) ? " " + unitOf(model, k) : "")).join(", ");
    box.append(el("p", { class: "margin-first", "data-role": "margin-first" }, el("strong", { text: "Margin-first alternative: " }),
      vals + "; Hopf margin " + num(mf.achieved, 3) + " 1/s, max swing " + amp(mf.report && mf.report.max_amplitude_deg, 3, r.amplitude_resolution_deg) +
      " deg, coexistence " + coexText(mf.report) + ". " + (mf.message || "")));
  }
  box.append(el("p", { class: "rec-msg" }, r.message || ""));
  return box;
}

/** Before/after per adhesion case: coexistence intervals and Hopf points on the speed axis,
 *  and the largest swing per axle. */
export function recommendationFigure(res, model) {
  const recs = (res.result && res.result.recommendations) || [];
  const data = [];
  const cats = [];
  const line = { before: { xs: [], ys: [] }, after: { xs: [], ys: [] } };
  const hopf = { before: { xs: [], ys: [], t: [], sym: [] }, after: { xs: [], ys: [], t: [], sym: [] } };
  const nofr = [];
  const bars = { before: { x: [], y: [] }, after: { x: [], y: [] } };
  let lo = Infinity, hi = -Infinity;
  recs.forEach((r) => {
    const m = muLabel(r.mu);
    const range = r.speeds_kmh || [];
    if (range.length) { lo = Math.min(lo, range[0]); hi = Math.max(hi, range[range.length - 1]); }
    ["before", "after"].forEach((w) => {
      const rep = r[w];
      const cat = m + " · " + w;
      cats.push(cat);
      if (!rep) return;
      const ivs = [];
      Object.values(rep.protocol_coexistence_kmh || {}).forEach((iv) => iv.forEach((x) => ivs.push(x)));
      ivs.forEach(([a, b]) => { line[w].xs.push(a, b, null); line[w].ys.push(cat, cat, null); });
      (rep.hopf_points || []).forEach((h) => {
        hopf[w].xs.push(h.speed_kmh); hopf[w].ys.push(cat); hopf[w].t.push(h.direction.replace(/_/g, " "));
        hopf[w].sym.push(h.direction === "stability_lost" ? "triangle-up" : "triangle-down");
      });
      ((rep.margin || {}).unstable_kmh || []).forEach(([a, b]) => nofr.push({ x0: a, x1: b, cat }));
      Object.entries(rep.max_swing_deg || {}).forEach(([axle, v]) => { bars[w].x.push(m + " · " + axleLabel(axle)); bars[w].y.push(v); });
    });
  });
  const color = { before: "#8c98a8", after: STABLE };
  ["before", "after"].forEach((w) => {
    data.push({
      type: "scatter", mode: "lines", x: line[w].xs, y: line[w].ys, name: "coexistence, " + w, legendgroup: w,
      line: { color: w === "before" ? "#d9480f" : color.after, width: 9 }, xaxis: "x", yaxis: "y",
      hovertemplate: "coexistence " + w + "<br>%{x:.4g} km/h<extra></extra>",
    });
    data.push({
      type: "scatter", mode: "markers", x: hopf[w].xs, y: hopf[w].ys, customdata: hopf[w].t, name: "Hopf points, " + w,
      legendgroup: w, marker: { symbol: hopf[w].sym, size: 11, color: w === "before" ? "#5b6675" : "#2b8a3e" },
      xaxis: "x", yaxis: "y", hovertemplate: "Hopf " + w + " (friction excluded): %{x:.4g} km/h, %{customdata}<extra></extra>",
    });
  });
  ["before", "after"].forEach((w) => {
    data.push({
      type: "bar", x: bars[w].x, y: bars[w].y, name: "max swing, " + w, legendgroup: w,
      marker: { color: w === "before" ? "#d9480f" : color.after }, xaxis: "x2", yaxis: "y2",
      text: bars[w].y.map((v) => amp(v, 3) + "°"), textposition: "outside", cliponaxis: false,
      hovertemplate: "%{x}<br>max swing " + w + ": %{y:.4g}°<extra></extra>",
    });
  });
  const height = 380 + 34 * cats.length;
  const layout = baseLayout({ height, barmode: "group" });
  layout.xaxis = axisStyle({ domain: [0, 1], anchor: "y", title: { text: "speed (km/h)" }, rangemode: "tozero" });
  layout.yaxis = axisStyle({ domain: [0.56, 1], type: "category", categoryorder: "array", categoryarray: cats.slice().reverse(), automargin: true, showgrid: false });
  layout.xaxis2 = axisStyle({ domain: [0, 1], anchor: "y2", type: "category", automargin: true });
  layout.yaxis2 = axisStyle({ domain: [0, 0.3], anchor: "x2", title: { text: "max swing (deg)" }, rangemode: "tozero" });
  layout.shapes = Number.isFinite(lo) ? [{ type: "rect", xref: "x", yref: "y domain", x0: lo, x1: hi, y0: 0, y1: 1, fillcolor: "rgba(29, 91, 191, 0.06)", line: { width: 0 }, layer: "below" }] : [];
  // speeds where the design is unstable with friction excluded: a grey band on its row
  const order = cats.slice().reverse();
  nofr.forEach(({ x0, x1, cat }) => {
    const k = order.indexOf(cat);
    layout.shapes.push({ type: "rect", xref: "x", yref: "y", x0, x1, y0: k - 0.42, y1: k + 0.42, fillcolor: NOFRICTION, line: { width: 0 }, layer: "below" });
  });
  if (nofr.length) data.push({ type: "scatter", mode: "markers", x: [null], y: [null], xaxis: "x", yaxis: "y", name: "unstable without friction",
    marker: { symbol: "square", size: 12, color: NOFRICTION }, hoverinfo: "skip" });
  layout.annotations = [
    { xref: "paper", yref: "y domain", x: 0, y: 1.02, xanchor: "left", yanchor: "bottom", showarrow: false,
      text: "<b>Before / after per μ</b> on the speed axis" },
    { xref: "paper", yref: "y2 domain", x: 0, y: 1.04, xanchor: "left", yanchor: "bottom", showarrow: false,
      text: "<b>Largest kingpin swing per axle</b>" },
  ];
  return { data, layout };
}

export function recommendationCaption(res) {
  const recs = (res.result && res.result.recommendations) || [];
  const r = recs[0];
  const range = r && r.speeds_kmh ? num(r.speeds_kmh[0], 4) + "–" + num(r.speeds_kmh[r.speeds_kmh.length - 1], 4) + " km/h" : "";
  return recs.length + " adhesion case" + (recs.length === 1 ? "" : "s") + (range ? ", operating range " + range : "") +
    ". Table: recommended values in bold, nominal above. Plot: coexistence intervals (thick bars), Hopf points with friction " +
    "excluded (▲ stability lost, ▼ regained) and the speeds where straight running is unstable without friction (grey) before and " +
    "after on the speed axis (tinted: operating range), and the largest swing per axle.";
}
