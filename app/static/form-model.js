/* The selected model, its presets and parameter inputs, and the adhesion cases. */
import { $, $$, MODELS, PAGE, modelSel, state } from "./form-state.js";
import { fmt, valueOf } from "./form-check.js";
import { isActive, setError } from "./form-messages.js";

// ------------------------------------------------------------------ model and scope
export const model = () => MODELS[state.model];
export const pane = (cls) => $(".model-only." + cls + '[data-model="' + state.model + '"]');
export const presetSel = () => $('#preset-' + CSS.escape(state.model));
export function paramInputs() { const p = pane("params"); return p ? $$("input[data-field]", p) : []; }
export function presetValue(input) {
  const preset = (model().presets || {})[presetSel() ? presetSel().value : ""] || {};
  return input.name in preset ? preset[input.name] : Number(input.dataset.default);
}
export function setModel(name) {
  if (!MODELS[name]) return;
  state.model = name;
  modelSel.value = name;
  $$(".model-only").forEach((el) => {
    const on = el.dataset.model === name;
    el.hidden = !on;
    if (el.tagName === "FIELDSET") el.disabled = !on;
  });
  modelSel.setAttribute("aria-describedby", "model-desc-" + name);
  if (!casesEl().children.length) addCase();
  markChanged();
}

// ------------------------------------------------------------------ adhesion cases
export const casesEl = () => $('.cases[data-model="' + state.model + '"]');
export const cases = () => $$(".case", casesEl());
export const muMode = () => { const r = $('input[name="mu-mode-' + state.model + '"]:checked'); return r ? r.value : "uniform"; };
export function addCase(values) {
  const tpl = document.getElementById("case-tpl-" + state.model);
  const seq = state.seq++;
  const holder = document.createElement("div");
  holder.innerHTML = tpl.innerHTML.replace(/__I__/g, String(seq)).replace(/__N__/g, String(cases().length + 1));
  const fs = holder.firstElementChild;
  casesEl().append(fs);
  fs.querySelector(".remove-case").addEventListener("click", () => removeCase(fs));
  showMode(fs, muMode());
  if (values !== undefined) setCaseValue(fs, values);
  renumber();
  return fs;
}
export function removeCase(fs) {
  const list = cases();
  const i = list.indexOf(fs);
  fs.remove();
  renumber();
  const rest = cases();
  const next = rest[Math.min(i, rest.length - 1)];
  if (next) { const inp = $$("input", next).find(isActive); if (inp) inp.focus(); }
}
export function renumber() {
  const list = cases();
  list.forEach((fs, i) => {
    fs.dataset.field = "mu_cases." + i;
    $$(".case-no", fs).forEach((s) => { s.textContent = String(i + 1); });
    $$("input[data-field]", fs).forEach((inp) => { inp.dataset.field = inp.dataset.field.replace(/^mu_cases\.\d+/, "mu_cases." + i); });
    fs.querySelector(".remove-case").hidden = list.length < 2;
  });
  const add = $('.add-case[data-model="' + state.model + '"]');
  if (add) add.disabled = list.length >= (PAGE.mu_cases_max || 1);
}
export function showMode(fs, mode) {
  $$(".case-mode", fs).forEach((d) => { d.hidden = d.dataset.mode !== mode; });
}
/** The case as one number (uniform) or a list in adhesion-parameter order. */
export function caseValue(fs, modeArg) {
  const mode = modeArg || muMode();
  const vals = $$('.case-mode[data-mode="' + mode + '"] input', fs).map(valueOf);
  if (mode === "uniform") return vals[0];
  if (mode === "wheel") return vals;
  const m = model();
  const out = m.adhesion_params.map(() => null);
  Object.values(m.axle_adhesion).forEach((names, k) => names.forEach((n) => { out[m.adhesion_params.indexOf(n)] = vals[k]; }));
  return out;
}
/** Per-adhesion-parameter list of a case value (number or list). */
export function perWheel(v) {
  const n = model().adhesion_params.length;
  if (Array.isArray(v)) {
    if (v.length === n) return v.slice();
    const axes = Object.values(model().axle_adhesion);
    if (v.length === axes.length) { const out = []; axes.forEach((names, k) => names.forEach(() => out.push(v[k]))); return out; }
    return Array(n).fill(v[0]);
  }
  return Array(n).fill(v);
}
export function setCaseValue(fs, v, modeArg) {
  const mode = modeArg || muMode();
  const inputs = $$('.case-mode[data-mode="' + mode + '"] input', fs);
  const wheels = perWheel(v);
  if (mode === "uniform") inputs[0].value = fmt(wheels[0]);
  else if (mode === "wheel") inputs.forEach((inp, j) => { inp.value = fmt(wheels[j]); });
  else {
    const m = model();
    Object.values(m.axle_adhesion).forEach((names, k) => { if (inputs[k]) inputs[k].value = fmt(wheels[m.adhesion_params.indexOf(names[0])]); });
  }
}
export function changeMode(newMode, oldMode) {
  cases().forEach((fs) => {
    // carry the values over: read them in the old mode, write them in the new one
    const v = caseValue(fs, oldMode);
    showMode(fs, newMode);
    const ok = (Array.isArray(v) ? v : [v]).every((x) => x !== null && x !== undefined);
    if (ok) setCaseValue(fs, v, newMode);
    $$("input", fs).forEach((inp) => setError(inp, ""));
    setError(fs, "");
  });
}

// ------------------------------------------------------------------ changed marks
export function markChanged() {
  paramInputs().forEach((inp) => {
    const v = valueOf(inp);
    inp.classList.toggle("changed", v !== undefined && v !== null && v !== presetValue(inp));
  });
  $$("details.group").forEach((det) => {
    const span = $(".changed", det);
    if (!span) return;
    const inputs = $$("input[data-field]", det).filter(isActive);
    const changed = inputs.filter((i) => i.classList.contains("changed")).length;
    const invalid = inputs.filter((i) => i.getAttribute("aria-invalid") === "true").length;
    const bits = [];
    if (changed) bits.push(changed + " changed");
    if (invalid) bits.push(invalid + " invalid");
    span.textContent = bits.length ? "· " + bits.join(", ") : "";
    det.querySelector("summary").classList.toggle("has-invalid", invalid > 0);
  });
}
export function applyPreset() {
  paramInputs().forEach((inp) => { inp.value = fmt(presetValue(inp)); setError(inp, ""); });
  markChanged();
}
