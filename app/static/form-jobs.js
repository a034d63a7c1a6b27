/* Running a request: submit, follow a job (server-sent events, polling as a fallback), cancel,
 * load results, progress and the shareable job link. Requests carry the API key (apiFetch). */
import { $, $$, API, LABEL, TERMINAL, cancelBtn, form, jobPath, progressEl, progressText, state } from "./form-state.js";
import { apiFetch, askForKey, openEvents } from "./form-auth.js";
import { setError, clearServerErrors, say, showErrors, focusField } from "./form-messages.js";
import { markChanged } from "./form-model.js";
import { validate, buildRequest, fieldFor, fillForm } from "./form-request.js";
import { show } from "./form-results.js";
import { openCalibrationJob } from "./form-calibration.js";

// ------------------------------------------------------------------ progress
/** "1 min 20 s" from seconds. */
export function duration(s) {
  if (s === null || s === undefined || !Number.isFinite(s)) return "";
  const t = Math.round(s);
  return t >= 60 ? Math.floor(t / 60) + " min " + String(t % 60).padStart(2, "0") + " s" : t + " s";
}
/** The phase and time estimate of a progress event (JobEvent: phase, elapsed_s, eta_s). */
export function showPhase(d) {
  const el = $("#phase");
  if (!el || !d) return;
  const parts = [];
  if (d.phase) parts.push(d.phase);
  if (d.elapsed_s !== null && d.elapsed_s !== undefined) parts.push(duration(d.elapsed_s) + " elapsed");
  if (d.eta_s !== null && d.eta_s !== undefined) parts.push("about " + duration(d.eta_s) + " left");
  el.textContent = parts.join(" · ");
}
export function setProgress(f, announce) {
  const pct = Math.max(0, Math.min(100, Math.round((f || 0) * 100)));
  progressEl.value = pct;
  progressText.textContent = pct + " %";
  if (announce) {
    const step = Math.floor(pct / 10);
    if (step !== state.lastSaid) { state.lastSaid = step; say(announce + ": " + pct + " %"); }
  }
}
export function setBusy(on) {
  state.busy = on;
  $$(".buttons button[data-kind]").forEach((b) => { b.disabled = on; });
  cancelBtn.disabled = !on;
  form.setAttribute("aria-busy", on ? "true" : "false");
}
export function showShare(id) {
  const url = location.origin + API.form + "?job=" + id;
  const a = $("#share-link");
  a.href = API.form + "?job=" + id;
  a.textContent = url;
  $("#share").hidden = false;
}
export function hideShare() { $("#share").hidden = true; }
export function closeStream() { if (state.es) { state.es.close(); state.es = null; } }

// ------------------------------------------------------------------ running
export async function run(kind) {
  if (state.busy) return;
  clearServerErrors();
  showErrors("");
  const problems = validate(kind);
  if (problems.length) {
    showErrors(problems.length === 1 ? "1 field needs attention; nothing was sent:" : problems.length + " fields need attention; nothing was sent:", problems);
    say("Fix the marked fields, then run again.");
    focusField(problems[0].el);
    return;
  }
  const body = buildRequest(kind);
  setBusy(true);
  state.lastSaid = -1;
  setProgress(0);
  hideShare();
  say(LABEL[kind] + ": submitting…");
  const headers = { "Content-Type": "application/json", Accept: "application/json" };
  if ($("#as-job") && $("#as-job").checked) headers.Prefer = "respond-async";
  state.abort = new AbortController();
  let r;
  try {
    r = await apiFetch(API.kinds[kind], { method: "POST", headers, body: JSON.stringify(body), signal: state.abort.signal });
  } catch (e) {
    state.abort = null;
    setBusy(false);
    if (e.name === "AbortError") say(LABEL[kind] + " cancelled.");
    else { showErrors("Could not reach the server: " + e.message); say("Not sent."); }
    return;
  }
  state.abort = null;
  if (r.status === 200) {
    const result = await r.json();
    setProgress(1);
    history.replaceState(null, "", location.pathname);
    show(kind, { kind, job_id: null, request: body, result });
    setBusy(false);
    say(LABEL[kind] + " done (answered directly).", "done");
    return;
  }
  if (r.status === 202) {
    const job = await r.json();
    follow(job.id, kind, false);
    return;
  }
  setBusy(false);
  await showHttpError(r, kind);
}

export async function showHttpError(r, kind) {
  let body = null;
  try { body = await r.json(); } catch (e) { body = null; }
  if (r.status === 422 && body && Array.isArray(body.detail)) {
    const items = [];
    body.detail.forEach((d) => {
      const el = fieldFor(d.field);
      const msg = d.msg || "invalid";
      if (el) { setError(el, "Server: " + msg, true); items.push({ el, msg }); }
      else items.push({ el: null, msg: (d.field ? d.field + ": " : "") + msg });
    });
    markChanged();
    showErrors("The server rejected the " + LABEL[kind].toLowerCase() + " request:", items);
    say("Not run: see the marked fields.");
    const first = items.find((i) => i.el);
    if (first) focusField(first.el);
    return;
  }
  const detail = body && typeof body.detail === "string" ? body.detail : r.statusText;
  if (r.status === 401) { showErrors(askForKey(detail)); say("Not run: no valid API key."); return; }
  const retry = r.headers.get("Retry-After");
  const hint = (r.status === 503 || r.status === 504) && kind !== "recommendation"
    ? " Tick “Always queue as a job” to run it in the background." : "";
  showErrors("HTTP " + r.status + ": " + detail + (retry ? " (retry in " + retry + " s)" : "") + "." + hint);
  say("Not run.");
}

export function follow(id, kind, fromLink) {
  state.job = { id, kind, fromLink };
  closeStream();
  setBusy(true);
  showShare(id);
  history.replaceState(null, "", "?job=" + id);
  say(LABEL[kind] + ": queued as job " + id.slice(0, 8) + "…");
  const es = openEvents(jobPath("events", id), {
    onEvent(type, data) {
      let d;
      try { d = JSON.parse(data); } catch (e) { return; }
      if (typeof d.progress === "number") setProgress(d.progress, d.state === "running" ? LABEL[kind] + " running" : null);
      if (type === "progress") showPhase(d);
      if (type === "state") onState(id, kind, d.state, d.message);
    },
    // reconnects by itself (with Last-Event-ID); an HTTP error or a lost server is final
    onError() { if (state.es === es) { state.es = null; poll(id, kind); } },
  });
  state.es = es;
}
export async function poll(id, kind) {
  while (state.job && state.job.id === id) {
    try {
      const r = await apiFetch(jobPath("status", id));
      if (!r.ok) { setBusy(false); await showHttpError(r, kind); return; }
      const s = await r.json();
      setProgress(s.progress, s.state === "running" ? LABEL[kind] + " running" : null);
      if (TERMINAL.includes(s.state)) { onState(id, kind, s.state, s.error && s.error.reason); return; }
    } catch (e) { /* keep trying */ }
    await new Promise((res) => setTimeout(res, 1000));
  }
}
export async function onState(id, kind, st, message) {
  if (!state.job || state.job.id !== id) return;
  if (st === "queued") say(LABEL[kind] + ": queued, waiting for a worker…");
  else if (st === "running") say(LABEL[kind] + ": running…");
  if (!TERMINAL.includes(st)) return;
  closeStream();
  if ($("#phase")) $("#phase").textContent = "";
  const fromLink = state.job.fromLink;
  state.job = null;
  if (st === "done") {
    await loadResult(id, fromLink);
    return;
  }
  setBusy(false);
  say(LABEL[kind] + " " + st + ".");
  showErrors("The job was " + st + (message ? ": " + message : "") + ".");
}
export async function loadResult(id, fillIn) {
  const r = await apiFetch(jobPath("result", id));
  if (!r.ok) { setBusy(false); await showHttpError(r, "sweep"); return; }
  const res = await r.json();
  if (fillIn) fillForm(res.kind, res.request);
  setProgress(1);
  show(res.kind, res);
  setBusy(false);
  showShare(id);
  say(LABEL[res.kind] + " done.", "done");
}
export async function loadJob(id) {
  say("Loading job " + id + "…");
  let r;
  try { r = await apiFetch(jobPath("status", id)); }
  catch (e) { showErrors("Could not reach the server: " + e.message); return; }
  if (!r.ok) { await showHttpError(r, "sweep"); say("No job loaded."); return; }
  const s = await r.json();
  if (s.kind === "calibration") { openCalibrationJob(id, s.state); say("Calibration job loaded."); return; }
  if (s.kind === "fmu_export") { say("FMU export job " + s.state + (s.state === "done" ? ": the file is " + jobPath("fmu", id) : "") + "."); return; }
  if (s.state === "done") { setBusy(true); await loadResult(id, true); return; }
  if (!TERMINAL.includes(s.state)) { setProgress(s.progress); follow(id, s.kind, true); return; }
  say("Job " + s.state + ".");
  showErrors("The job was " + s.state + (s.error ? ": " + s.error.reason : "") + "; it has no result.");
}

/** The Cancel button: abort a direct request, or ask the server to cancel the job. */
export async function cancel() {
  if (state.abort) { state.abort.abort(); return; }
  if (!state.job) return;
  const { id, kind } = state.job;
  cancelBtn.disabled = true;
  say(LABEL[kind] + ": cancelling…");
  try {
    const r = await apiFetch(jobPath("cancel", id), { method: "DELETE" });
    if (r.status === 409) say(LABEL[kind] + ": already finished.");
    // the event stream brings the cancelled state
  } catch (e) { showErrors("Could not cancel: " + e.message); cancelBtn.disabled = false; }
}
