/* Shimmy results: Plotly figures, the recommendation table and CSV export (ES modules, no
 * build step; Plotly is the vendored basic bundle, window.Plotly). Data shapes: SweepReport
 * (dynamics/sweep.py), AnalysisReport (dynamics/analysis.py), Recommendation
 * (optimizer/result.py), as returned by the API in edge units. */
import {
  WHEEL_COLORS, DASHES, SYMBOLS, STABLE, wheelLabel, axleLabel, num, amp, muLabel, axleGroups, rows, yname, ykey,
  baseLayout, axisStyle, shade, intervalsText,
} from "./plot-base.js";

export { draw, muLabel, num } from "./plot-base.js";
export { analysisFigure, analysisCaption, analysisExplanation } from "./plot-analysis.js";
export { recommendationTable, recommendationFigure, recommendationCaption } from "./plot-recommendation.js";
export { robustFigure, robustTable, robustCaption } from "./plot-robust.js";
export { CSV } from "./csv.js";

// ------------------------------------------------------------------ sweep
/** Amplitude vs speed, one row per axle; one trace per wheel and excitation. */
export function sweepFigure(res, model) {
  const r = res.result;
  const wheels = Object.keys(r.amplitude_deg || {});
  const groups = axleGroups(model, wheels);
  const doms = rows(groups.length, 0.1);
  const speeds = r.speeds_kmh || [];
  const step = speeds.length > 1 ? Math.abs(speeds[1] - speeds[0]) : 1;
  const data = [];
  const shapes = [];
  const annotations = [];
  const height = 90 + 250 * groups.length;
  const layout = baseLayout({ height });
  groups.forEach(([axle, ws], k) => {
    ws.forEach((w) => {
      const wi = wheels.indexOf(w);
      (r.excitations_deg || []).forEach((a0, j) => {
        data.push({
          type: "scatter", mode: "lines+markers", x: speeds,
          y: r.amplitude_deg[w].map((row) => (row ? row[j] : null)),
          name: wheelLabel(w) + ", A₀ " + num(a0, 3) + "°", legendgroup: w,
          xaxis: "x", yaxis: yname(k),
          line: { color: WHEEL_COLORS[wi % WHEEL_COLORS.length], dash: DASHES[j % DASHES.length], width: 1.8 },
          marker: { symbol: SYMBOLS[j % SYMBOLS.length], size: 5 },
          connectgaps: false,
          hovertemplate: wheelLabel(w) + ", A₀ = " + num(a0, 3) + "°<br>%{x:.4g} km/h: %{y:.4g}°<extra></extra>",
        });
      });
    });
    const iv = (r.protocol_coexistence_kmh || {})[axle] || [];
    shapes.push(...shade(iv, yname(k), step / 2));
    layout[ykey(k)] = axisStyle({ domain: doms[k], title: { text: "amplitude (deg)" }, rangemode: "tozero", anchor: "x" });
    const swing = (r.max_swing_deg || {})[axle];
    annotations.push({
      xref: "paper", yref: yname(k) + " domain", x: 0, y: 1.02, xanchor: "left", yanchor: "bottom", showarrow: false,
      text: "<b>" + axleLabel(axle) + "</b>  max swing " + amp(swing, 3) + "°  ·  coexistence " + intervalsText(iv),
      font: { size: 12 },
    });
  });
  layout.xaxis = axisStyle({ title: { text: "speed (km/h)" }, anchor: yname(groups.length - 1) });
  layout.shapes = shapes;
  layout.annotations = annotations;
  return { data, layout };
}
/** Amplitude vs speed of two sweeps (nominal and recommended design) per axle: one trace
 *  per design and excitation, amplitude of the largest wheel of the axle. */
export function compareFigure(before, after, model, mu) {
  const wheels = Object.keys(before.amplitude_deg || {});
  const groups = axleGroups(model, wheels);
  const doms = rows(groups.length, 0.12);
  const data = [];
  const annotations = [];
  const height = 90 + 220 * groups.length;
  const layout = baseLayout({ height });
  groups.forEach(([axle, ws], k) => {
    [["before", before, "#d9480f"], ["after", after, STABLE]].forEach(([which, rep, color]) => {
      (rep.excitations_deg || []).forEach((a0, j) => {
        const y = rep.speeds_kmh.map((_, i) => {
          let best = null;
          ws.forEach((w) => { const v = ((rep.amplitude_deg[w] || [])[i] || [])[j]; if (v !== null && v !== undefined && (best === null || v > best)) best = v; });
          return best;
        });
        data.push({
          type: "scatter", mode: "lines+markers", x: rep.speeds_kmh, y, xaxis: "x", yaxis: yname(k),
          name: which + ", A₀ " + num(a0, 3) + "°", legendgroup: which + j, showlegend: k === 0,
          line: { color, dash: DASHES[j % DASHES.length], width: which === "after" ? 2.4 : 1.6 },
          marker: { size: 4, symbol: SYMBOLS[j % SYMBOLS.length] },
          hovertemplate: which + ", " + axleLabel(axle) + ", A₀ = " + num(a0, 3) + "°<br>%{x:.4g} km/h: %{y:.4g}°<extra></extra>",
        });
      });
    });
    layout[ykey(k)] = axisStyle({ domain: doms[k], title: { text: "amplitude (deg)" }, rangemode: "tozero", anchor: "x" });
    annotations.push({ xref: "paper", yref: yname(k) + " domain", x: 0, y: 1.02, xanchor: "left", yanchor: "bottom",
      showarrow: false, text: "<b>" + axleLabel(axle) + "</b>  " + muLabel(mu) + ", largest wheel" });
  });
  layout.xaxis = axisStyle({ title: { text: "speed (km/h)" }, anchor: yname(groups.length - 1) });
  layout.annotations = annotations;
  return { data, layout };
}
export function sweepCaption(res) {
  const r = res.result;
  const n = (r.speeds_kmh || []).length;
  const fails = (r.failures || []).length;
  return n + " speeds × " + (r.excitations_deg || []).length + " excitations (" + r.cases + " cases), " + muLabel(r.mu) +
    ", amplitude " + (r.amplitude_measure || "") + (fails ? "; " + fails + " cases failed (gaps)" : "") +
    ". Colour: wheel; line style: initial excitation A₀; shaded: speeds where the excitations end on different attractors (coexisting limit cycles).";
}
