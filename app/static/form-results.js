/* Results: plots and captions, the before/after comparison sweeps, downloads. */
import * as P from "./plots.js";
import { $, $$, API, LABEL, MODELS, TERMINAL, jobPath, state } from "./form-state.js";
import { showErrors } from "./form-messages.js";
import { apiFetch, askForKey } from "./form-auth.js";
import { model } from "./form-model.js";
import { fmuButtons } from "./form-fmu.js";

// ------------------------------------------------------------------ results
export function show(kind, res) {
  state.results[kind] = res;
  const art = document.getElementById("result-" + kind);
  art.hidden = false;
  $("#empty").hidden = true;
  delete art.dataset.rendered;
  $$(".plot", art).forEach((div) => { delete div.dataset.traces; });
  const m = MODELS[(res.request && res.request.model) || state.model] || model();
  try {
    if (kind === "sweep") {
      $("#rs-caption").textContent = P.sweepCaption(res);
      P.draw($("#plot-sweep"), P.sweepFigure(res, m));
    } else if (kind === "analysis") {
      $("#ra-caption").textContent = P.analysisCaption(res);
      $("#ra-explain").replaceChildren(...P.analysisExplanation(res).map((t) => {
        const p = document.createElement("p");
        p.textContent = t;
        return p;
      }));
      P.draw($("#plot-analysis"), P.analysisFigure(res, m));
    } else if (kind === "recommendation") {
      $("#rr-caption").textContent = P.recommendationCaption(res);
      P.recommendationTable($("#rec-table"), res, m);
      const sel = $("#compare-case");
      sel.replaceChildren(...((res.result && res.result.recommendations) || []).map((r, i) => {
        const o = document.createElement("option");
        o.value = String(i);
        o.textContent = "Case " + (i + 1) + ": " + P.muLabel(r.mu);
        return o;
      }));
      const cmp = $("#plot-compare");
      if (cmp.data && window.Plotly) window.Plotly.purge(cmp);
      cmp.hidden = true;
      delete cmp.dataset.traces;
      $("#compare-status").textContent = "";
      P.draw($("#plot-recommendation"), P.recommendationFigure(res, m));
      const r0 = ((res.result && res.result.recommendations) || [])[0];
      const rob = $("#robust-result");
      if (rob) {
        rob.hidden = !(r0 && r0.robust);
        if (r0 && r0.robust) {
          $("#robust-caption").textContent = P.robustCaption(r0);
          P.robustTable($("#robust-table"), r0);
          P.draw($("#plot-robust"), P.robustFigure(r0));
        }
      }
    }
  } catch (e) {
    showErrors("Could not draw the " + LABEL[kind].toLowerCase() + ": " + e.message);
  }
  $$(".plot", art).forEach((div) => { if (div.data) div.dataset.traces = String(div.data.length); });
  art.dataset.jobId = res.job_id || "";
  reportLinks(kind, res.job_id);
  fmuButtons(kind, res, saveBlob);
  art.dataset.rendered = String(Date.now());
  if (art.scrollIntoView) art.scrollIntoView({ block: "nearest" });
}
/** The report download links of a result: shown for a job (the report is the job's). */
export function reportLinks(kind, jobId) {
  $$('[data-report="' + kind + '"]').forEach((a) => {
    if (!jobId || !API.jobs.report) { a.hidden = true; a.removeAttribute("href"); return; }
    a.href = jobPath("report", jobId) + "?format=" + a.dataset.format;
    a.setAttribute("download", "shimmy-" + kind + "-" + jobId + "." + a.dataset.format);
    a.hidden = false;
    if (!a.dataset.fetches) { a.dataset.fetches = "1"; a.addEventListener("click", fetchReport); }
  });
  $$('[data-report-hint="' + kind + '"]').forEach((h) => { h.hidden = Boolean(jobId); });
}
/** A report link's click: the report is fetched with the API key (a plain link cannot send
 *  the Authorization header) and saved under the link's file name. */
async function fetchReport(ev) {
  const a = ev.currentTarget;
  ev.preventDefault();
  try {
    const r = await apiFetch(a.getAttribute("href"), { headers: { Accept: "text/html, application/pdf" } });
    if (r.status === 401) { showErrors(askForKey((await r.json()).detail)); return; }
    if (!r.ok) {
      const d = (await r.json().catch(() => ({}))).detail;
      showErrors("Report: " + (d || "HTTP " + r.status));
      return;
    }
    saveBlob(await r.blob(), a.getAttribute("download"));
  } catch (e) {
    showErrors("Report download failed: " + e.message);
  }
}
/** Save a blob as a file download named `name`. */
function saveBlob(blob, name) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10000);
}
// ------------------------------------------------------------------ before/after sweeps
export const sleep = (ms) => new Promise((res) => setTimeout(res, ms));
/** A sweep's report: answered directly, or followed as a job until done. */
export async function sweepResult(body, onProgress) {
  const r = await apiFetch(API.kinds.sweep, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
  if (r.status === 200) return r.json();
  let d = null;
  try { d = await r.json(); } catch (e) { d = null; }
  if (r.status !== 202) {
    const why = d && Array.isArray(d.detail) ? d.detail.map((x) => x.field + ": " + x.msg).join("; ") : (d && d.detail) || r.statusText;
    throw new Error("HTTP " + r.status + ": " + why);
  }
  for (;;) {
    await sleep(600);
    const st = await (await apiFetch(jobPath("status", d.id))).json();
    onProgress(st.progress);
    if (st.state === "done") return (await (await apiFetch(jobPath("result", d.id))).json()).result;
    if (TERMINAL.includes(st.state)) throw new Error("the sweep job was " + st.state + (st.error ? ": " + st.error.reason : ""));
  }
}
export async function compare() {
  const res = state.results.recommendation;
  if (!res) return;
  const btn = $("#compare-run");
  const out = $("#compare-status");
  const r = res.result.recommendations[+$("#compare-case").value || 0];
  const req = res.request || {};
  const lo = r.speeds_kmh[0], hi = r.speeds_kmh[r.speeds_kmh.length - 1];
  const step = Math.max(0.5, Math.round(((hi - lo) / 24) * 2) / 2);
  const exc = (r.before && r.before.sweep && r.before.sweep.excitations_deg) || [2, 10];
  const base = { model: r.model || req.model, preset: req.preset || null, mu: r.mu, speeds_kmh: { lo, hi, step }, excitations_deg: exc };
  const params = req.parameters || {};
  btn.disabled = true;
  try {
    const pct = (f) => Math.round((f || 0) * 100) + " %";
    out.textContent = "Sweeping the nominal design…";
    const before = await sweepResult(Object.assign({}, base, { parameters: Object.assign({}, params, r.nominal) }),
      (f) => { out.textContent = "Sweeping the nominal design: " + pct(f); });
    out.textContent = "Sweeping the recommended design…";
    const after = await sweepResult(Object.assign({}, base, { parameters: Object.assign({}, params, r.recommended) }),
      (f) => { out.textContent = "Sweeping the recommended design: " + pct(f); });
    const div = $("#plot-compare");
    div.hidden = false;
    P.draw(div, P.compareFigure(before, after, MODELS[base.model], r.mu));
    div.dataset.traces = String(div.data.length);
    out.textContent = "Compared " + P.muLabel(r.mu) + ": " + before.cases + " + " + after.cases + " cases, step " + step + " km/h.";
  } catch (e) {
    out.textContent = "Comparison failed: " + e.message;
  } finally {
    btn.disabled = false;
  }
}

export function download(kind, format) {
  const res = state.results[kind];
  if (!res) return;
  const m = MODELS[(res.request && res.request.model) || state.model];
  const text = format === "json" ? JSON.stringify(res, null, 2) + "\n" : P.CSV[kind](res, m);
  const blob = new Blob([text], { type: format === "json" ? "application/json" : "text/csv" });
  const stamp = res.job_id || new Date().toISOString().replace(/[:.]/g, "-");
  saveBlob(blob, "shimmy-" + kind + "-" + stamp + "." + format);
}
