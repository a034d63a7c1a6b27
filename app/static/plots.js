/* Shimmy results: Plotly figures, the recommendation table and CSV export.
 * Plain script, no build step; Plotly is the vendored basic bundle (window.Plotly).
 * Data shapes: SweepReport (dynamics/sweep.py), AnalysisReport (dynamics/analysis.py),
 * Recommendation (optimizer/result.py), as returned by the API in edge units. */
(function () {
  "use strict";

  const WHEEL_COLORS = ["#1d5bbf", "#d9480f", "#2b8a3e", "#862e9c", "#0b7285", "#c2255c", "#5c940d", "#e67700"];
  const DASHES = ["solid", "dot", "dash", "longdash", "dashdot", "longdashdot"];
  const SYMBOLS = ["circle", "square", "diamond", "triangle-up", "cross", "x"];
  const SHADE = "rgba(240, 160, 0, 0.18)";
  const STABLE = "#1d5bbf";
  const UNSTABLE = "#d9480f";
  const CONFIG = {
    responsive: true, displaylogo: false, scrollZoom: false,
    modeBarButtonsToRemove: ["select2d", "lasso2d"],
    toImageButtonOptions: { format: "png", scale: 2 },
  };

  function wheelLabel(w) {
    const m = /^theta_?(.*)$/.exec(w);
    return m ? "θ" + m[1] : w;
  }
  function axleLabel(a) {
    const m = /^axle_?(\d+)$/.exec(a);
    return m ? "axle " + m[1] : a.replace(/_/g, " ");
  }
  function num(x, digits) {
    if (x === null || x === undefined || !Number.isFinite(x)) return "–";
    const d = digits || 4;
    const a = Math.abs(x);
    if (a !== 0 && (a >= 1e6 || a < 1e-3)) return x.toExponential(Math.max(0, d - 2)).replace("e+", "e");
    return String(+x.toPrecision(d));
  }
  /** Like num, but amplitudes below 1e-6 (numerically zero) read "≈0". */
  function amp(x, digits) {
    if (x !== null && x !== undefined && Number.isFinite(x) && Math.abs(x) < 1e-6) return "≈0";
    return num(x, digits);
  }
  function muLabel(mu) {
    if (!Array.isArray(mu)) return "μ " + num(mu, 3);
    if (mu.every((v) => v === mu[0])) return "μ " + num(mu[0], 3);
    return "μ " + mu.map((v) => num(v, 3)).join("/");
  }
  /** Axle -> wheels of the model that the result has data for (one group if unknown). */
  function axleGroups(model, wheels) {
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
  function rows(n, gap, weights) {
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
  function yname(k) { return k === 0 ? "y" : "y" + (k + 1); }
  function ykey(k) { return k === 0 ? "yaxis" : "yaxis" + (k + 1); }
  function baseLayout(extra) {
    return Object.assign({
      margin: { l: 64, r: 16, t: 28, b: 48 },
      font: { family: "system-ui, -apple-system, Segoe UI, Roboto, DejaVu Sans, sans-serif", size: 12, color: "#1b2430" },
      paper_bgcolor: "#ffffff", plot_bgcolor: "#ffffff",
      hovermode: "closest",
      legend: { orientation: "h", x: 0, y: -0.12, yanchor: "top", font: { size: 11 } },
    }, extra || {});
  }
  function axisStyle(extra) {
    return Object.assign({ showline: true, linecolor: "#8c98a8", gridcolor: "#e6eaf0", zeroline: false, ticks: "outside" }, extra || {});
  }
  function shade(intervals, yref, pad) {
    return (intervals || []).map(([lo, hi]) => ({
      type: "rect", xref: "x", yref: yref + " domain", x0: lo - (pad || 0), x1: hi + (pad || 0), y0: 0, y1: 1,
      fillcolor: SHADE, line: { width: 0 }, layer: "below",
    }));
  }
  function intervalsText(iv) {
    if (!iv || !iv.length) return "none";
    return iv.map(([a, b]) => (a === b ? num(a, 4) : num(a, 4) + "–" + num(b, 4))).join(", ") + " km/h";
  }

  // ------------------------------------------------------------------ sweep
  /** Amplitude vs speed, one row per axle; one trace per wheel and excitation. */
  function sweepFigure(res, model) {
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

  // ------------------------------------------------------------------ analysis
  function axleAmp(amps, ws) {
    let best = null;
    for (const w of ws) {
      const v = amps ? amps[w] : null;
      if (v !== null && v !== undefined && (best === null || v > best)) best = v;
    }
    return best;
  }
  /** Cycle branches (stable solid, unstable dashed) per axle with folds and Hopf points; the
   *  trigger threshold vs speed in the last row. */
  function analysisFigure(res, model) {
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
          line: { color: STABLE, width: 3 }, hovertemplate: "straight running stable<br>%{x:.4g} km/h<extra></extra>",
        });
        const ux = [], uy = [];
        let cur = vlo;
        st.concat([[vhi, vhi]]).forEach(([a, b]) => { if (a > cur) { ux.push(cur, a, null); uy.push(0, 0, null); } cur = Math.max(cur, b); });
        if (ux.length) {
          data.push({
            type: "scatter", mode: "lines", x: ux, y: uy, xaxis: "x", yaxis: ya,
            name: "straight running, unstable", legendgroup: "eq-unstable", showlegend: once("eq-unstable"),
            line: { color: UNSTABLE, width: 3, dash: "dash" }, hovertemplate: "straight running unstable<br>%{x:.4g} km/h<extra></extra>",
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
          name: b.stable ? "stable limit cycles" : "unstable limit cycles", legendgroup: key, showlegend: once(key),
          line: { color: b.stable ? STABLE : UNSTABLE, dash: b.stable ? "solid" : "dash", width: 2.2 },
          hovertemplate: (b.stable ? "stable" : "unstable") + " cycle (branch " + b.branch + ")<br>%{x:.4g} km/h: %{y:.4g}°<extra></extra>",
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
      // Hopf points of straight running (amplitude 0)
      ["excluded", "included"].forEach((fr) => {
        const hp = (r.hopf_points || []).filter((h) => h.friction === fr && h.speed_kmh >= vlo && h.speed_kmh <= vhi);
        if (!hp.length) return;
        data.push({
          type: "scatter", mode: "markers", x: hp.map((h) => h.speed_kmh), y: hp.map(() => 0), xaxis: "x", yaxis: ya,
          name: "Hopf, friction " + fr, legendgroup: "hopf-" + fr, showlegend: once("hopf-" + fr),
          customdata: hp.map((h) => [h.frequency_hz, h.direction.replace(/_/g, " "), h.kind || "?"]),
          marker: { symbol: fr === "excluded" ? "diamond" : "diamond-open", size: 11, color: "#2b8a3e", line: { width: 1.5, color: "#2b8a3e" } },
          hovertemplate: "Hopf (friction " + fr + ") %{x:.4g} km/h<br>%{customdata[0]:.3g} Hz, %{customdata[1]}, %{customdata[2]}<extra></extra>",
          cliponaxis: false,
        });
      });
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

  // ------------------------------------------------------------------ recommendation
  function el(tag, attrs, ...kids) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (k === "class") e.className = v; else if (k === "text") e.textContent = v; else e.setAttribute(k, v);
    }
    kids.flat().forEach((c) => e.append(c instanceof Node ? c : document.createTextNode(String(c))));
    return e;
  }
  const STATUS = {
    ok: ["ok", "goals met"], nominal_ok: ["ok", "nominal already meets the goals"],
    margin_unreachable: ["warn", "Hopf margin not reachable"],
    shimmy_goal_unreachable: ["bad", "shimmy goal not reachable"], verification_failed: ["bad", "verification failed"],
  };
  function unitOf(model, name) { const u = (model && model.units && model.units[name]) || ""; return u; }
  function sumSwing(rep) { return rep ? Object.values(rep.max_swing_deg || {}).reduce((a, b) => Math.max(a, b), 0) : null; }

  /** The table of recommended values (one row per adhesion case) with the Hopf margin. */
  function recommendationTable(container, res, model) {
    const recs = (res.result && res.result.recommendations) || [];
    const dvs = recs.length ? recs[0].design_variables : [];
    const th = (text, sub) => el("th", { scope: "col" }, text, sub ? el("span", { class: "before", text: sub }) : "");
    const head = el("tr", {}, th("Adhesion case"),
      dvs.map((d) => th(d, unitOf(model, d) || "–")),
      th("Hopf margin", "1/s"), th("Max swing", "deg"), th("Coexistence", "km/h"));
    const cell = (label, attrs, ...kids) => el("td", Object.assign({ "data-label": label }, attrs), el("div", { class: "v" }, ...kids));
    const unitText = (d) => d + (unitOf(model, d) ? " (" + unitOf(model, d) + ")" : "");
    const body = recs.map((r, i) => {
      const [cls, txt] = STATUS[r.status] || ["warn", r.status];
      const hm = r.hopf_margin || {};
      const was = (text) => el("span", { class: "before", text: "was " + text });
      return el("tr", { "data-case": String(i), "data-status": r.status },
        el("th", { scope: "row" }, muLabel(r.mu), el("br"), el("span", { class: "badge " + cls, text: txt })),
        dvs.map((d) => cell(unitText(d), { "data-var": d }, was(num((r.nominal || {})[d], 4)), el("strong", { text: num((r.recommended || {})[d], 4) }))),
        cell("Hopf margin (1/s)", { "data-col": "hopf-margin" },
          el("span", { class: "before", text: "need ≥ " + num(hm.required, 3) }),
          el("strong", { text: num(hm.achieved, 3) }), el("br"),
          el("span", { class: "badge " + (hm.met ? "ok" : "bad"), text: hm.met ? "met" : "not met" })),
        cell("Max swing (deg)", { "data-col": "swing" }, was(amp(sumSwing(r.before), 3)), el("strong", { text: amp(sumSwing(r.after), 3) })),
        cell("Coexistence (km/h)", { "data-col": "coexistence" }, was(num(r.before && r.before.coexistence_length_kmh, 3)),
          el("strong", { text: num(r.after && r.after.coexistence_length_kmh, 3) })));
    });
    const table = el("table", { class: "rec", id: "rec-values" },
      el("caption", { class: "visually-hidden", text: "Recommended design values per adhesion case, with the Hopf margin" }),
      el("thead", {}, head), el("tbody", {}, body));
    container.replaceChildren(table, ...recs.map((r) => el("p", { class: "rec-msg" }, el("strong", { text: muLabel(r.mu) + ": " }), r.message || "")));
  }

  /** Before/after per adhesion case: coexistence intervals and Hopf points on the speed axis,
   *  and the largest swing per axle. */
  function recommendationFigure(res, model) {
    const recs = (res.result && res.result.recommendations) || [];
    const data = [];
    const cats = [];
    const line = { before: { xs: [], ys: [] }, after: { xs: [], ys: [] } };
    const hopf = { before: { xs: [], ys: [], t: [] }, after: { xs: [], ys: [], t: [] } };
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
        (rep.hopf_points || []).forEach((h) => { hopf[w].xs.push(h.speed_kmh); hopf[w].ys.push(cat); hopf[w].t.push(h.direction.replace(/_/g, " ")); });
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
        legendgroup: w, marker: { symbol: "diamond", size: 10, color: w === "before" ? "#5b6675" : "#2b8a3e" },
        xaxis: "x", yaxis: "y", hovertemplate: "Hopf " + w + ": %{x:.4g} km/h, %{customdata}<extra></extra>",
      });
    });
    ["before", "after"].forEach((w) => {
      data.push({
        type: "bar", x: bars[w].x, y: bars[w].y, name: "max swing, " + w, legendgroup: w,
        marker: { color: w === "before" ? "#d9480f" : color.after }, xaxis: "x2", yaxis: "y2",
        text: bars[w].y.map((v) => amp(v, 3) + (amp(v, 3) === "≈0" ? "" : "°")), textposition: "outside", cliponaxis: false,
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
    layout.annotations = [
      { xref: "paper", yref: "y domain", x: 0, y: 1.02, xanchor: "left", yanchor: "bottom", showarrow: false,
        text: "<b>Before / after per μ</b> on the speed axis" },
      { xref: "paper", yref: "y2 domain", x: 0, y: 1.04, xanchor: "left", yanchor: "bottom", showarrow: false,
        text: "<b>Largest kingpin swing per axle</b>" },
    ];
    return { data, layout };
  }

  /** Amplitude vs speed of two sweeps (nominal and recommended design) per axle: one trace
   *  per design and excitation, amplitude of the largest wheel of the axle. */
  function compareFigure(before, after, model, mu) {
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

  // ------------------------------------------------------------------ CSV
  function csvCell(v) {
    if (v === null || v === undefined) return "";
    const s = typeof v === "number" ? String(v) : String(v);
    return /[",\n\r]/.test(s) ? '"' + s.replace(/"/g, '""') + '"' : s;
  }
  function csv(rowsOut) { return rowsOut.map((r) => r.map(csvCell).join(",")).join("\r\n") + "\r\n"; }

  const CSV = {
    sweep(res) {
      const r = res.result;
      const wheels = Object.keys(r.amplitude_deg || {});
      const out = [["speed_kmh", "excitation_deg", ...wheels.map((w) => w + "_deg"), "converged", "status"]];
      (r.speeds_kmh || []).forEach((v, i) => (r.excitations_deg || []).forEach((a, j) => {
        out.push([v, a, ...wheels.map((w) => (r.amplitude_deg[w][i] || [])[j]),
          r.converged && r.converged[i] ? r.converged[i][j] : "", r.status && r.status[i] ? r.status[i][j] : ""]);
      }));
      return csv(out);
    },
    analysis(res, model) {
      const r = res.result;
      const wheels = (model && model.wheels) || [];
      const out = [["branch", "segment", "stable", "speed_kmh", "period_s", "floquet_max_abs", ...wheels.map((w) => w + "_deg")]];
      (r.cycle_branches || []).forEach((b, s) => b.points.forEach((p) => {
        out.push([b.branch, s, b.stable, p.speed_kmh, p.period_s, p.floquet_max_abs, ...wheels.map((w) => (p.amplitude_deg || {})[w])]);
      }));
      return csv(out);
    },
    recommendation(res) {
      const recs = (res.result && res.result.recommendations) || [];
      if (!recs.length) return csv([["mu"]]);
      const dvs = recs[0].design_variables || [];
      const axles = Object.keys((recs[0].before && recs[0].before.max_swing_deg) || {});
      const head = ["mu", "status", ...dvs.flatMap((d) => [d + "_nominal", d + "_recommended"]),
        "hopf_margin_achieved_per_s", "hopf_margin_required_per_s", "hopf_margin_met",
        ...axles.flatMap((a) => ["max_swing_" + a + "_before_deg", "max_swing_" + a + "_after_deg"]),
        "coexistence_before_kmh", "coexistence_after_kmh", "message"];
      const out = [head];
      recs.forEach((r) => out.push([
        (r.mu || []).join(" "), r.status, ...dvs.flatMap((d) => [(r.nominal || {})[d], (r.recommended || {})[d]]),
        r.hopf_margin && r.hopf_margin.achieved, r.hopf_margin && r.hopf_margin.required, r.hopf_margin && r.hopf_margin.met,
        ...axles.flatMap((a) => [r.before && r.before.max_swing_deg[a], r.after && r.after.max_swing_deg[a]]),
        r.before && r.before.coexistence_length_kmh, r.after && r.after.coexistence_length_kmh, r.message,
      ]));
      return csv(out);
    },
  };

  /** Room for the horizontal legend below the x-axis title, from the div's width. */
  function fitLegend(fig, width) {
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
  function draw(div, fig) {
    if (!window.Plotly) throw new Error("the plotting library did not load");
    fitLegend(fig, div.clientWidth || 700);
    return window.Plotly.react(div, fig.data, fig.layout, CONFIG);
  }

  function sweepCaption(res) {
    const r = res.result;
    const n = (r.speeds_kmh || []).length;
    const fails = (r.failures || []).length;
    return n + " speeds × " + (r.excitations_deg || []).length + " excitations (" + r.cases + " cases), " + muLabel(r.mu) +
      ", amplitude " + (r.amplitude_measure || "") + (fails ? "; " + fails + " cases failed (gaps)" : "") +
      ". Colour: wheel; line style: initial excitation A₀; shaded: speeds where the excitations end on different attractors (coexisting limit cycles).";
  }
  function analysisCaption(res) {
    const r = res.result;
    const h = (r.hopf_points || []).filter((p) => p.friction === "excluded").map((p) => num(p.speed_kmh, 4));
    return muLabel(r.mu) + ", " + num(r.speed_range_kmh[0], 4) + "–" + num(r.speed_range_kmh[1], 4) + " km/h. Folds at " +
      ((r.folds_kmh || []).map((v) => num(v, 4)).join(", ") || "none") + " km/h; Hopf (friction excluded) at " +
      (h.join(", ") || "none") + " km/h. Stable solid, unstable dashed; amplitude of the largest wheel per axle; shaded: coexistence. " +
      "Trigger threshold: smallest kingpin disturbance that starts shimmy. Status " + r.status + (r.message ? ": " + r.message : "") + ".";
  }

  function recommendationCaption(res) {
    const recs = (res.result && res.result.recommendations) || [];
    const r = recs[0];
    const range = r && r.speeds_kmh ? num(r.speeds_kmh[0], 4) + "–" + num(r.speeds_kmh[r.speeds_kmh.length - 1], 4) + " km/h" : "";
    return recs.length + " adhesion case" + (recs.length === 1 ? "" : "s") + (range ? ", operating range " + range : "") +
      ". Table: recommended values in bold, nominal above. Plot: coexistence intervals (thick bars) and Hopf points (◆) " +
      "before and after on the speed axis (tinted: operating range), and the largest swing per axle.";
  }
  window.ShimmyPlots = {
    sweepFigure, analysisFigure, recommendationFigure, recommendationTable, compareFigure, CSV, draw,
    sweepCaption, analysisCaption, recommendationCaption, muLabel, num,
  };
})();
