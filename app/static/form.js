/* Shimmy design form: validation, requests, jobs and results (ES modules, no build step).
 *
 * Every input carries the API's own constraints as data-* attributes (rendered from
 * the model catalogue and the OpenAPI request schemas): data-field (the API's field name, as in a
 * 422 answer), data-min / data-max (+ data-exclusive-*), data-integer, data-default, data-unit.
 * Nothing is sent while a field is invalid; a 422 from the server is shown next to its field.
 * Route paths and the terminal job states come from the page (#shimmy-api), rendered from the
 * server's routes. Jobs are followed over the job's events route (server-sent events read with
 * fetch, so that the API key goes along) and can be cancelled. The API key field keeps the key in
 * this tab's sessionStorage (form-auth.js). This module wires the page; the work is in the
 * form-*.js modules. */
import { $, $$, PAGE, cancelBtn, form, modelSel, state } from "./form-state.js";
import { check } from "./form-check.js";
import { isActive, setError, say, showErrors } from "./form-messages.js";
import { setModel, cases, addCase, changeMode, markChanged, applyPreset } from "./form-model.js";
import { validate, buildRequest, fieldFor, common } from "./form-request.js";
import { initTyre, showTyre } from "./form-tyre.js";
import { cancel, run, loadJob } from "./form-jobs.js";
import { compare, download } from "./form-results.js";
import { initKey } from "./form-auth.js";
import { initCalibration } from "./form-calibration.js";

// ------------------------------------------------------------------ wiring
form.addEventListener("submit", (ev) => {
  ev.preventDefault();
  const kind = (ev.submitter && ev.submitter.dataset.kind) || "sweep";
  run(kind);
});
form.addEventListener("change", (ev) => {
  const t = ev.target;
  if (t === modelSel) { setModel(t.value); if (state.tyre) showTyre(common()); return; }
  if (t.name === "preset") { applyPreset(); if (state.tyre) showTyre(common()); return; }
  if (t.name && t.name.startsWith("mu-mode-")) {
    const old = cases()[0] ? ($$(".case-mode", cases()[0]).find((d) => !d.hidden) || {}).dataset : null;
    changeMode(t.value, old ? old.mode : "uniform");
    return;
  }
  if (t.matches("input[data-field]")) {
    const r = check(t);
    setError(t, r.error || "");
    markChanged();
    if (state.tyre && !r.error) showTyre(common()); // a parameter may move the load
  }
});
form.addEventListener("input", (ev) => {
  const t = ev.target;
  if (!t.matches("input[data-field]")) return;
  // re-check while typing once a message is shown, so it clears as soon as the value is valid
  if (t.getAttribute("aria-invalid") === "true") { const r = check(t); setError(t, r.error || ""); }
  markChanged();
});
$$(".add-case").forEach((b) => b.addEventListener("click", () => {
  const fs = addCase();
  const inp = $$("input", fs).find(isActive);
  if (inp) inp.focus();
}));
$("#reset-params").addEventListener("click", applyPreset);
initTyre(common);
cancelBtn.addEventListener("click", cancel);
$("#compare-run").addEventListener("click", compare);
$$("[data-download]").forEach((b) => b.addEventListener("click", () => download(b.dataset.download, b.dataset.format)));
$("#copy-link").addEventListener("click", async () => {
  const url = $("#share-link").textContent;
  try { await navigator.clipboard.writeText(url); say("Link copied."); }
  catch (e) { const range = document.createRange(); range.selectNodeContents($("#share-link")); getSelection().removeAllRanges(); getSelection().addRange(range); say("Link selected; copy it with Ctrl+C."); }
});

setModel(PAGE.selected || modelSel.value);
// a key entered on a shared job link loads that job now
initKey(() => {
  showErrors("");
  say("API key set for this tab.");
  if (PAGE.job && !state.job && !state.busy) loadJob(PAGE.job);
});
initCalibration();
if (PAGE.job) loadJob(PAGE.job);
document.documentElement.dataset.ready = "1";
window.ShimmyForm = { state, validate, buildRequest, fieldFor };
