/* CSV export of the results (one row per case, point or recommendation). */

// ------------------------------------------------------------------ CSV
export function csvCell(v) {
  if (v === null || v === undefined) return "";
  const s = typeof v === "number" ? String(v) : String(v);
  return /[",\n\r]/.test(s) ? '"' + s.replace(/"/g, '""') + '"' : s;
}
export function csv(rowsOut) { return rowsOut.map((r) => r.map(csvCell).join(",")).join("\r\n") + "\r\n"; }

export const CSV = {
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
