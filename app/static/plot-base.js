/* Shared pieces of the result plots: colours, labels, number formats, layout helpers, and
 * draw() (Plotly is the vendored basic bundle, window.Plotly). */

export const WHEEL_COLORS = ["#1d5bbf", "#d9480f", "#2b8a3e", "#862e9c", "#0b7285", "#c2255c", "#5c940d", "#e67700"];
export const DASHES = ["solid", "dot", "dash", "longdash", "dashdot", "longdashdot"];
export const SYMBOLS = ["circle", "square", "diamond", "triangle-up", "cross", "x"];
export const SHADE = "rgba(240, 160, 0, 0.18)";
export const STABLE = "#1d5bbf";
export const UNSTABLE = "#d9480f";
/** Straight running's own colour (distinct from the cycles' blue and orange). */
export const STRAIGHT = "#343a40";
/** Speeds where straight running is unstable with friction excluded. */
export const NOFRICTION = "rgba(90, 100, 115, 0.16)";
export const CONFIG = {
  responsive: true, displaylogo: false, scrollZoom: false, displayModeBar: "hover",
  modeBarButtonsToRemove: ["select2d", "lasso2d"],
  toImageButtonOptions: { format: "png", scale: 2 },
};

export function wheelLabel(w) {
  const m = /^theta_?(.*)$/.exec(w);
  return m ? "θ" + m[1] : w;
}
export function axleLabel(a) {
  const m = /^axle_?(\d+)$/.exec(a);
  return m ? "axle " + m[1] : a.replace(/_/g, " ");
}
export function num(x, digits) {
  if (x === null || x === undefined || !Number.isFinite(x)) return "–";
  const d = digits || 4;
  const a = Math.abs(x);
  if (a !== 0 && (a >= 1e6 || a < 1e-3)) return x.toExponential(Math.max(0, d - 2)).replace("e+", "e");
  return String(+x.toPrecision(d));
}
/** Kingpin amplitudes below the resolution (deg; the sweep protocol's tolerance) print as 0. */
export const AMP_RESOLUTION = 1e-3;
/** Like num, but amplitudes below the resolution (numerically zero) print as "0". */
export function amp(x, digits, resolution) {
  const res = resolution || AMP_RESOLUTION;
  if (x !== null && x !== undefined && Number.isFinite(x) && Math.abs(x) < res) return "0";
  return num(x, digits);
}
/** Speed intervals [[lo, hi], ...] as "14.5–54.2 km/h, ..." ("none" when empty). */
export function kmhIntervals(ivs, digits) {
  const list = (ivs || []).map(([a, b]) => num(a, digits || 3) + "–" + num(b, digits || 3));
  return list.length ? list.join(", ") + " km/h" : "none";
}
export function muLabel(mu) {
  if (!Array.isArray(mu)) return "μ " + num(mu, 3);
  if (mu.every((v) => v === mu[0])) return "μ " + num(mu[0], 3);
  return "μ " + mu.map((v) => num(v, 3)).join("/");
}
/** Axle -> wheels of the model that the result has data for (one group if unknown). */
export function axleGroups(model, wheels) {
  const groups = [];
  const axles = (model && model.axles) || {};
  for (const [axle, ws] of Object.entries(axles)) {
    const mine = ws.filter((w) => wheels.includes(w));
    if (mine.length) groups.push([axle, mine]);
  }
  const covered = new Set(groups.flatMap((g) => g[1]));
  const rest = wheels.filter((w) => !covered.has(w));
  if (rest.length) groups.push(["other", rest]);
  return groups;
}
/** Vertical domains for n stacked rows (top first) with a gap. */
export function rows(n, gap, weights) {
  const w = weights || Array(n).fill(1);
  const total = w.reduce((a, b) => a + b, 0);
  const span = 1 - gap * (n - 1);
  const out = [];
  let top = 1;
  for (let i = 0; i < n; i++) {
    const h = (span * w[i]) / total;
    out.push([Math.max(0, top - h), top]);
    top -= h + gap;
  }
  return out;
}
export function yname(k) { return k === 0 ? "y" : "y" + (k + 1); }
export function ykey(k) { return k === 0 ? "yaxis" : "yaxis" + (k + 1); }
export function baseLayout(extra) {
  return Object.assign({
    margin: { l: 64, r: 44, t: 28, b: 48 },
    modebar: { orientation: "v" },
    font: { family: "system-ui, -apple-system, Segoe UI, Roboto, DejaVu Sans, sans-serif", size: 12, color: "#1b2430" },
    paper_bgcolor: "#ffffff", plot_bgcolor: "#ffffff",
    hovermode: "closest",
    legend: { orientation: "h", x: 0, y: -0.12, yanchor: "top", font: { size: 11 } },
  }, extra || {});
}
export function axisStyle(extra) {
  return Object.assign({ showline: true, linecolor: "#8c98a8", gridcolor: "#e6eaf0", zeroline: false, ticks: "outside" }, extra || {});
}
export function shade(intervals, yref, pad) {
  return (intervals || []).map(([lo, hi]) => ({
    type: "rect", xref: "x", yref: yref + " domain", x0: lo - (pad || 0), x1: hi + (pad || 0), y0: 0, y1: 1,
    fillcolor: SHADE, line: { width: 0 }, layer: "below",
  }));
}
export function intervalsText(iv) {
  if (!iv || !iv.length) return "none";
  return iv.map(([a, b]) => (a === b ? num(a, 4) : num(a, 4) + "–" + num(b, 4))).join(", ") + " km/h";
}
/** Room for the horizontal legend below the x-axis title, from the div's width. */
export function fitLegend(fig, width) {
  const L = fig.layout;
  const names = fig.data.filter((t) => t.showlegend !== false).map((t) => String(t.name || ""));
  if (!names.length) return;
  const itemW = Math.min(260, 46 + 6.6 * Math.max(...names.map((n) => n.length)));
  const perRow = Math.max(1, Math.floor((width - L.margin.l) / itemW));
  const legendH = Math.ceil(names.length / perRow) * 20 + 6;
  const xTitle = 62;
  L.margin = Object.assign({}, L.margin, { b: xTitle + legendH + 6 });
  L.height = (L.height || 450) + legendH;
  const plotH = L.height - L.margin.t - L.margin.b;
  L.legend = Object.assign({}, L.legend, { orientation: "h", x: 0, xanchor: "left", y: -(xTitle - 6) / plotH, yanchor: "top" });
}
export function draw(div, fig) {
  if (!window.Plotly) throw new Error("the plotting library did not load");
  fitLegend(fig, div.clientWidth || 700);
  return window.Plotly.react(div, fig.data, fig.layout, CONFIG);
}
