/* A robust recommendation: the uncertain box, the critical manifold, the closest critical point
 * and the audit points in scaled coordinates s = (α − c)/h; the audit counts side by side. */
import { STABLE, UNSTABLE, num, amp, baseLayout, axisStyle } from "./plot-base.js";
import { el } from "./plot-recommendation.js";

/** The box [−1, 1]², the circle of radius √n, the manifold, the closest point with its normal,
 *  the nominal point s = 0 and the flagged audit points of both designs (n = 2). */
export function robustFigure(rec) {
  const rb = rec.robust || {};
  const labels = Object.keys(rb.box || {});
  const data = [];
  const layout = baseLayout({ height: 460 });
  if (labels.length !== 2) return { data, layout };
  const [a, b] = labels;
  const R = rb.required_distance || Math.SQRT2;
  const t = Array.from({ length: 121 }, (_, i) => (2 * Math.PI * i) / 120);
  data.push({ type: "scatter", mode: "lines", x: [-1, 1, 1, -1, -1], y: [-1, -1, 1, 1, -1], name: "uncertain box",
    line: { color: "#5b6675", width: 2 }, hoverinfo: "skip" });
  data.push({ type: "scatter", mode: "lines", x: t.map((v) => R * Math.cos(v)), y: t.map((v) => R * Math.sin(v)),
    name: "required distance √n = " + num(R, 4), line: { color: "#8c98a8", dash: "dot" }, hoverinfo: "skip" });
  const man = rb.manifold;
  if (man && man.scaled && man.scaled.length) {
    data.push({ type: "scatter", mode: "lines", x: man.scaled.map((p) => p[0]), y: man.scaled.map((p) => p[1]),
      customdata: man.speed_kmh, name: "critical manifold (" + man.kind + ")", line: { color: UNSTABLE, width: 3 },
      hovertemplate: "s = (%{x:.3f}, %{y:.3f})<br>tip speed %{customdata:.3g} km/h<extra></extra>" });
  }
  const flagged = (audit, name, color, symbol) => {
    const pts = (audit && audit.flagged_scaled) || [];
    if (!pts.length) return;
    data.push({ type: "scatter", mode: "markers", x: pts.map((p) => p[0]), y: pts.map((p) => p[1]),
      customdata: pts.map((p) => p[2]), name: name + ": shimmy or coexistence (" + pts.length + ")",
      marker: { color, symbol, size: 7, opacity: 0.7 }, hovertemplate: "%{customdata:.3g} km/h<extra>" + name + "</extra>" });
  };
  flagged(rb.nominal_audit, "nominal per-μ design", "#e67700", "x");
  flagged(rb.audit, "robust design", UNSTABLE, "circle-open");
  data.push({ type: "scatter", mode: "markers", x: [0], y: [0], name: "nominal point (box centre)",
    marker: { color: STABLE, size: 11, symbol: "cross" } });
  const cc = rb.closest_critical;
  const annotations = [];
  if (cc && cc.scaled) {
    const s = [cc.scaled[a], cc.scaled[b]];
    data.push({ type: "scatter", mode: "markers", x: [s[0]], y: [s[1]], name: "closest critical point",
      marker: { color: UNSTABLE, size: 12, symbol: "diamond" },
      hovertemplate: a + " = " + num(cc.parameters[a], 4) + ", " + b + " = " + num(cc.parameters[b], 4) +
        "<br>" + num(cc.speed_kmh, 4) + " km/h<extra>closest</extra>" });
    data.push({ type: "scatter", mode: "lines", x: [0, s[0]], y: [0, s[1]], name: "distance " + num(rb.distance, 4),
      line: { color: STABLE, dash: "dash" }, hoverinfo: "skip" });
    const nv = rb.normal && rb.normal.scaled;
    if (nv) {
      const head = [s[0] + 0.5 * nv[a], s[1] + 0.5 * nv[b]];
      annotations.push({ x: head[0], y: head[1], ax: s[0], ay: s[1], xref: "x", yref: "y",
        axref: "x", ayref: "y", showarrow: true, arrowhead: 3, arrowcolor: UNSTABLE, text: "" });
      annotations.push({ x: head[0], y: head[1], xref: "x", yref: "y", showarrow: false, xanchor: "left",
        yanchor: "top", text: "normal (to coexistence)", font: { size: 11 } });
    }
  }
  layout.xaxis = axisStyle({ title: { text: "s(" + a + ") = (" + a + " − centre) / half-width" }, zeroline: true, scaleanchor: "y" });
  layout.yaxis = axisStyle({ title: { text: "s(" + b + ")" }, zeroline: true });
  layout.annotations = annotations;
  return { data, layout };
}

/** Distance and audit counts: robust design beside the nominal per-μ design. */
export function robustTable(container, rec) {
  const rb = rec.robust || {};
  const A = rb.audit || {}, N = rb.nominal_audit || {};
  const design = (d) => Object.entries(d || {}).map(([k, v]) => k + " " + num(v, 4)).join(", ");
  const row = (label, f) => el("tr", {}, el("th", { scope: "row", text: label }), el("td", { text: f(A) }), el("td", { text: f(N) }));
  const perMu = N.per_mu && N.per_mu.mu ? " (μ " + N.per_mu.mu.map((v) => num(v, 3)).join("/") + ")" : "";
  const table = el("table", { class: "rec", id: "robust-audit" },
    el("caption", { class: "visually-hidden", text: "Brute-force audit of the robust and the nominal per-adhesion designs" }),
    el("thead", {}, el("tr", {}, el("th", { scope: "col", text: "" }), el("th", { scope: "col", text: "Robust design" }),
      el("th", { scope: "col", text: "Nominal per-μ design" + perMu }))),
    el("tbody", {},
      row("Design", (x) => design(x.design)),
      row("Points audited", (x) => String((x.samples || 0) + (x.corner_points || 0))),
      row("Shimmy", (x) => String(x.shimmy)),
      row("Coexistence", (x) => String(x.coexistence)),
      row("Worst amplitude (deg)", (x) => amp(x.worst_amplitude_deg, 3))));
  const cc = rb.closest_critical;
  const msg = "Distance " + num(rb.distance, 4) + " (required √n = " + num(rb.required_distance, 4) + ", " +
    (rb.met ? "met" : "not met") + ")" + (cc ? "; closest critical point: " + cc.kind + " at " +
    Object.entries(cc.parameters).map(([k, v]) => k + " = " + num(v, 4)).join(", ") + ", " + num(cc.speed_kmh, 4) + " km/h" : "") + ".";
  container.replaceChildren(el("p", { class: "rec-msg", text: msg }), table);
}

export function robustCaption(rec) {
  const box = (rec.robust && rec.robust.box) || {};
  return "Box: " + Object.entries(box).map(([k, v]) => k + " " + num(v.lo, 4) + "–" + num(v.hi, 4) + (v.unit && v.unit !== "-" ? " " + v.unit : "")).join(", ") +
    ". Plot in scaled coordinates: the box is [−1, 1]², the dotted circle the required distance √n; the manifold is where " +
    "coexisting attractors appear inside the operating speed range.";
}
