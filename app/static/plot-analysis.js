/* The stability report's figure and caption. */
import {
  STABLE, UNSTABLE, STRAIGHT, NOFRICTION, axleLabel, num, muLabel, axleGroups, rows, yname, ykey, baseLayout, axisStyle,
  shade, intervalsText,
} from "./plot-base.js";

/** Speed intervals (km/h) within [lo, hi] where straight running is unstable with `friction`. */
export function unstableIntervals(r, friction, lo, hi) {
  // as dynamics.explain.unstable_kmh: from the Hopf points that change straight running's
  // stability (lost opens, regained closes), else the complement of the curve's stable intervals
  const eq = (r.equilibrium || []).find((e) => e.friction === friction);
  if (!eq) return [];
  const pts = (r.hopf_points || []).filter((h) => h.friction === friction && !h.other_unstable && h.speed_kmh >= lo && h.speed_kmh <= hi)
    .sort((a, b) => a.speed_kmh - b.speed_kmh);
  const out = [];
  if (pts.length && pts.every((h) => h.direction === "stability_lost" || h.direction === "stability_regained")) {
    let start = pts[0].direction === "stability_regained" ? lo : null;
    pts.forEach((h) => {
      if (h.direction === "stability_lost" && start === null) start = h.speed_kmh;
      else if (h.direction === "stability_regained" && start !== null) { if (h.speed_kmh > start) out.push([start, h.speed_kmh]); start = null; }
    });
    if (start !== null && hi > start) out.push([start, hi]);
    return out;
  }
  let cur = lo;
  (eq.stable_kmh || []).slice().sort((a, b) => a[0] - b[0]).forEach(([a, b]) => {
    if (a > cur) out.push([cur, Math.min(a, hi)]);
    cur = Math.max(cur, b);
  });
  if (cur < hi) out.push([cur, hi]);
  return out.filter(([a, b]) => b > a);
}

// ------------------------------------------------------------------ analysis
export function axleAmp(amps, ws) {
  let best = null;
  for (const w of ws) {
    const v = amps ? amps[w] : null;
    if (v !== null && v !== undefined && (best === null || v > best)) best = v;
  }
  return best;
}
/** Cycle branches (stable solid, unstable dashed) per axle with folds and Hopf points; the
 *  trigger threshold vs speed in the last row. */
export function analysisFigure(res, model) {
  const r = res.result;
  const wheels = (model && model.wheels) || [];
  let present = wheels.filter((w) => (r.cycle_branches || []).some((b) => b.points.some((p) => p.amplitude_deg && w in p.amplitude_deg)));
  if (!present.length) present = wheels;
  const groups = axleGroups(model, present);
  const nrows = groups.length + 1;
  const doms = rows(nrows, 0.09, groups.map(() => 1.3).concat([1]));
  const data = [];
  const shapes = [];
  const annotations = [];
  const height = 90 + 230 * groups.length + 190;
  const layout = baseLayout({ height });
  const shown = new Set();
  const once = (key) => { if (shown.has(key)) return false; shown.add(key); return true; };
  const eq = (r.equilibrium || []).find((e) => e.friction === "included") || (r.equilibrium || [])[0];
  const [vlo, vhi] = r.speed_range_kmh || [0, 0];
  groups.forEach(([axle, ws], k) => {
    const ya = yname(k);
    // straight running (amplitude 0): stable solid, unstable dashed
    if (eq) {
      const st = eq.stable_kmh || [];
      const xs = [], ys = [];
      st.forEach(([a, b]) => { xs.push(a, b, null); ys.push(0, 0, null); });
      data.push({
        type: "scatter", mode: "lines", x: xs, y: ys, xaxis: "x", yaxis: ya,
        name: "straight running, stable", legendgroup: "eq-stable", showlegend: once("eq-stable"),
        line: { color: STRAIGHT, width: 3 }, hovertemplate: "straight running stable<br>%{x:.4g} km/h<extra></extra>",
      });
      const ux = [], uy = [];
      let cur = vlo;
      st.concat([[vhi, vhi]]).forEach(([a, b]) => { if (a > cur) { ux.push(cur, a, null); uy.push(0, 0, null); } cur = Math.max(cur, b); });
      if (ux.length) {
        data.push({
          type: "scatter", mode: "lines", x: ux, y: uy, xaxis: "x", yaxis: ya,
          name: "straight running, unstable", legendgroup: "eq-unstable", showlegend: once("eq-unstable"),
          line: { color: STRAIGHT, width: 3, dash: "dot" }, hovertemplate: "straight running unstable<br>%{x:.4g} km/h<extra></extra>",
        });
      }
    }
    const ends = [];
    (r.cycle_branches || []).forEach((b) => {
      const xs = b.points.map((p) => p.speed_kmh);
      const ys = b.points.map((p) => axleAmp(p.amplitude_deg, ws));
      if (b.points.length) {
        ends.push([xs[0], ys[0]], [xs[xs.length - 1], ys[ys.length - 1]]);
      }
      const key = b.stable ? "stable" : "unstable";
      data.push({
        type: "scatter", mode: "lines", x: xs, y: ys, xaxis: "x", yaxis: ya,
        customdata: b.points.map((p) => (p.period_s > 0 ? 1 / p.period_s : null)),
        name: b.stable ? "stable limit cycles" : "unstable limit cycles", legendgroup: key, showlegend: once(key),
        line: { color: b.stable ? STABLE : UNSTABLE, dash: b.stable ? "solid" : "dash", width: 2.2 },
        hovertemplate: (b.stable ? "stable" : "unstable") + " cycle (branch " + b.branch + ")<br>%{x:.4g} km/h: %{y:.4g}° at %{customdata:.3g} Hz<extra></extra>",
      });
    });
    // folds of cycles and other special points, at the nearest branch end (the junction)
    const specials = (r.special_points || []).length ? r.special_points
      : (r.folds_kmh || []).map((v) => ({ kind: "LPC", speed_kmh: v }));
    const byKind = {};
    specials.forEach((s) => {
      let best = null;
      ends.forEach(([x, y]) => { if (y !== null && (best === null || Math.abs(x - s.speed_kmh) < Math.abs(best[0] - s.speed_kmh))) best = [x, y]; });
      (byKind[s.kind] = byKind[s.kind] || []).push([s.speed_kmh, best ? best[1] : 0]);
    });
    Object.entries(byKind).forEach(([kind, pts]) => {
      const fold = kind === "LPC";
      data.push({
        type: "scatter", mode: "markers", x: pts.map((p) => p[0]), y: pts.map((p) => p[1]), xaxis: "x", yaxis: ya,
        name: fold ? "fold of cycles (LPC)" : kind, legendgroup: "sp-" + kind, showlegend: once("sp-" + kind),
        marker: { symbol: fold ? "square" : "triangle-up", size: 10, color: "#111", line: { color: "#fff", width: 1 } },
        hovertemplate: (fold ? "fold" : kind) + " at %{x:.4g} km/h<extra></extra>",
      });
    });
    // Hopf points of straight running (amplitude 0): ▲ stability lost, ▼ regained
    ["excluded", "included"].forEach((fr) => {
      ["stability_lost", "stability_regained"].forEach((dir) => {
        const hp = (r.hopf_points || []).filter((h) => h.friction === fr && h.direction === dir && h.speed_kmh >= vlo && h.speed_kmh <= vhi);
        if (!hp.length) return;
        const lost = dir === "stability_lost";
        const key = "hopf-" + fr + "-" + dir;
        data.push({
          type: "scatter", mode: "markers", x: hp.map((h) => h.speed_kmh), y: hp.map(() => 0), xaxis: "x", yaxis: ya,
          name: "Hopf, friction " + fr + ", stability " + (lost ? "lost ▲" : "regained ▼"), legendgroup: key, showlegend: once(key),
          customdata: hp.map((h) => [h.frequency_hz, h.direction.replace(/_/g, " "), h.kind || "?"]),
          marker: { symbol: (lost ? "triangle-up" : "triangle-down") + (fr === "excluded" ? "-open" : ""), size: 12, color: "#2b8a3e", line: { width: 1.8, color: "#2b8a3e" } },
          hovertemplate: "Hopf (friction " + fr + ") %{x:.4g} km/h<br>%{customdata[0]:.3g} Hz, %{customdata[1]}, %{customdata[2]}<extra></extra>",
          cliponaxis: false,
        });
      });
    });
    const exEq = (r.equilibrium || []).find((e) => e.friction === "excluded");
    unstableIntervals(r, "excluded", vlo, vhi).forEach(([a, b]) => shapes.push({
      type: "rect", xref: "x", yref: ya + " domain", x0: a, x1: b, y0: 0, y1: 0.08, fillcolor: NOFRICTION, line: { width: 0 }, layer: "below",
    }));
    if (exEq && once("nofriction")) {
      data.push({ type: "scatter", mode: "markers", x: [null], y: [null], xaxis: "x", yaxis: ya, name: "unstable without friction (grey band)",
        marker: { symbol: "square", size: 12, color: NOFRICTION }, hoverinfo: "skip" });
    }
    shapes.push(...shade(r.coexistence_kmh, ya, 0));
    layout[ykey(k)] = axisStyle({ domain: doms[k], title: { text: "amplitude (deg)" }, rangemode: "tozero", anchor: "x" });
    annotations.push({
      xref: "paper", yref: ya + " domain", x: 0, y: 1.02, xanchor: "left", yanchor: "bottom", showarrow: false,
      text: "<b>" + axleLabel(axle) + "</b>  largest wheel  ·  coexistence " + intervalsText(r.coexistence_kmh),
    });
  });
  // trigger threshold: smallest disturbance that starts shimmy (saddle-cycle amplitude)
  const kt = groups.length;
  const thr = r.trigger_threshold_deg || [];
  groups.forEach(([axle, ws], g) => {
    data.push({
      type: "scatter", mode: "lines", x: thr.map((t) => t.speed_kmh), y: thr.map((t) => axleAmp(Object.fromEntries(ws.map((w) => [w, t[w + "_deg"]])), ws)),
      xaxis: "x", yaxis: yname(kt), name: "trigger threshold, " + axleLabel(axle), legendgroup: "thr-" + axle,
      line: { color: ["#862e9c", "#0b7285", "#5c940d", "#c2255c"][g % 4], width: 2 },
      hovertemplate: "trigger, " + axleLabel(axle) + "<br>%{x:.4g} km/h: %{y:.4g}°<extra></extra>",
    });
  });
  layout[ykey(kt)] = axisStyle({ domain: doms[kt], title: { text: "threshold (deg)" }, rangemode: "tozero", anchor: "x" });
  annotations.push({
    xref: "paper", yref: yname(kt) + " domain", x: 0, y: 1.02, xanchor: "left", yanchor: "bottom", showarrow: false,
    text: "<b>Trigger threshold</b>" + (thr.length ? "" : " (none in range)"),
  });
  layout.xaxis = axisStyle({ title: { text: "speed (km/h)" }, anchor: yname(kt), range: [vlo, vhi] });
  layout.shapes = shapes;
  layout.annotations = annotations;
  return { data, layout };
}
export function analysisCaption(res) {
  const r = res.result;
  const h = (r.hopf_points || []).filter((p) => p.friction === "excluded").map((p) => num(p.speed_kmh, 4) + (p.direction === "stability_lost" ? " ▲" : " ▼"));
  return muLabel(r.mu) + ", " + num(r.speed_range_kmh[0], 4) + "–" + num(r.speed_range_kmh[1], 4) + " km/h. Folds at " +
    ((r.folds_kmh || []).map((v) => num(v, 4)).join(", ") || "none") + " km/h; Hopf (friction excluded) at " +
    (h.join(", ") || "none") + " km/h (▲ stability lost, ▼ regained). Cycles: stable solid, unstable dashed, amplitude of the largest wheel " +
    "per axle; straight running dark grey at 0; red shading: coexistence; grey band: unstable without friction. " +
    "Trigger threshold: smallest kingpin disturbance that starts shimmy. Status: " + r.status + ".";
}
/** The report in plain sentences (AnalysisReport.explanation). */
export function analysisExplanation(res) {
  return (res.result && res.result.explanation) || [];
}
