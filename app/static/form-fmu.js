/* "Download FMU" beside a result's report links: queues an FMI 2.0 export job (the
 * fmu_export kind of API.kinds) of the result's parameter set (a stability report: its model,
 * preset, parameters and tyre; a recommendation: the finished job, the recommended design of
 * the selected adhesion case applied), follows it until done and saves the FMU. */
import { $, $$, API, TERMINAL, jobPath } from "./form-state.js";
import { apiFetch, askForKey } from "./form-auth.js";
import { showErrors } from "./form-messages.js";

const sleep = (ms) => new Promise((res) => setTimeout(res, ms));
const current = {};

/** Show the FMU buttons of `kind` for result `res` (hidden when the server has no export). */
export function fmuButtons(kind, res, saveBlob) {
  current[kind] = { res, saveBlob };
  const can = Boolean(API.kinds.fmu_export && API.jobs.fmu) && (kind !== "recommendation" || res.job_id);
  $$('[data-fmu="' + kind + '"]').forEach((el) => {
    el.hidden = !can;
    if (el.tagName === "BUTTON" && !el.dataset.wired) {
      el.dataset.wired = "1";
      el.addEventListener("click", () => exportFmu(kind, el));
    }
  });
  const st = $('[data-fmu-status="' + kind + '"]');
  if (st) st.textContent = "";
}

/** The export request of the shown result. */
function exportBody(kind, res, fmuKind) {
  const req = res.request || {};
  if (kind === "recommendation") {
    const sel = $("#compare-case");
    return { model: req.model, recommendation_job_id: res.job_id, recommendation_index: sel && sel.value ? Number(sel.value) : 0, kind: fmuKind };
  }
  const body = { model: req.model, preset: req.preset || null, parameters: req.parameters || {}, kind: fmuKind };
  if (req.tyre) body.tyre = req.tyre;
  return body;
}

async function detailOf(r) {
  const d = await r.json().catch(() => ({}));
  if (Array.isArray(d.detail)) return d.detail.map((x) => x.field + ": " + x.msg).join("; ");
  return d.detail || "HTTP " + r.status;
}

async function exportFmu(kind, btn) {
  const { res, saveBlob } = current[kind] || {};
  if (!res) return;
  const st = $('[data-fmu-status="' + kind + '"]');
  const sel = $('[data-fmu-kind="' + kind + '"]');
  const say = (t) => { if (st) st.textContent = t; };
  btn.disabled = true;
  try {
    say("FMU: queued…");
    const r = await apiFetch(API.kinds.fmu_export, {
      method: "POST",
      headers: { "Content-Type": "application/json" },
      body: JSON.stringify(exportBody(kind, res, sel ? sel.value : "cs")),
    });
    if (r.status === 401) { showErrors(askForKey((await r.json()).detail)); say(""); return; }
    if (r.status !== 202) { showErrors("FMU: " + (await detailOf(r))); say("FMU not built."); return; }
    const job = await r.json();
    btn.dataset.jobId = job.id;
    let s = job;
    while (!TERMINAL.includes(s.state)) {
      await sleep(500);
      s = await (await apiFetch(jobPath("status", job.id))).json();
      say("FMU: " + s.state + "…");
    }
    if (s.state !== "done") {
      showErrors("FMU: the export job " + s.state + ": " + ((s.error && s.error.reason) || ""));
      say("FMU not built.");
      return;
    }
    const f = await apiFetch(jobPath("fmu", job.id), { headers: { Accept: "application/octet-stream" } });
    if (!f.ok) { showErrors("FMU: " + (await detailOf(f))); say("FMU not built."); return; }
    const m = /filename="([^"]+)"/.exec(f.headers.get("Content-Disposition") || "");
    saveBlob(await f.blob(), m ? m[1] : "shimmy.fmu");
    say("FMU downloaded.");
  } catch (e) {
    showErrors("FMU download failed: " + e.message);
    say("FMU not built.");
  } finally {
    btn.disabled = false;
  }
}
