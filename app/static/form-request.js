/* Validation before sending, the request body of each kind, and the form filled from a request. */
import { $, $$, LIMITS, PAGE, TAGS, state } from "./form-state.js";
import { fmt, check, valueOf } from "./form-check.js";
import { isActive, errorTarget, setError } from "./form-messages.js";
import {
  model, pane, presetSel, paramInputs, presetValue, setModel, casesEl, cases, addCase, caseValue, markChanged, applyPreset,
} from "./form-model.js";
import { robustOn, validateRobust, robustFields, fillRobust } from "./form-robust.js";
import { fillTyre, tyreField } from "./form-tyre.js";

// ------------------------------------------------------------------ validation
export function numericIn(root) { return $$("input[data-field]", root).filter(isActive); }
/** Problems [{el, msg}] of the inputs a request of `kind` uses; shows them inline. */
export function validate(kind) {
  const problems = [];
  const flag = (el, msg) => { setError(el, msg); problems.push({ el, msg }); };
  const inputs = [...paramInputs()];
  const robust = kind === "recommendation" && robustOn();
  const caseList = robust ? [] : kind === "recommendation" ? cases() : cases().slice(0, 1);
  caseList.forEach((fs) => inputs.push(...numericIn(fs)));
  inputs.push(...numericIn($("#speeds")));
  if (kind === "sweep") inputs.push($("#excitations"));
  if (kind === "recommendation") {
    const b = pane("bounds");
    if (b) inputs.push(...numericIn(b));
    const g = $("#goals");
    if (g) inputs.push(...numericIn(g));
  }
  inputs.forEach((inp) => {
    const r = check(inp);
    if (r.error) flag(inp, r.error); else if (!inp.dataset.serverError) setError(inp, "");
  });
  caseList.forEach((fs) => setError(fs, ""));
  // cross-field checks (the API's model validators)
  const lo = $("#speed-lo"), hi = $("#speed-hi"), step = $("#speed-step");
  const vlo = valueOf(lo), vhi = valueOf(hi), vstep = valueOf(step);
  if (vlo !== undefined && vhi !== undefined) {
    if (kind === "recommendation") {
      if (PAGE.operating_lo_exclusive && vlo <= 0) flag(lo, "The operating range must start above 0 km/h");
      else if (!(vlo < vhi)) flag(hi, "To (" + fmt(vhi) + " km/h) must be above From (" + fmt(vlo) + " km/h)");
    } else if (vhi < vlo) {
      flag(hi, "To (" + fmt(vhi) + " km/h) is below From (" + fmt(vlo) + " km/h)");
    } else if (vstep !== undefined) {
      const n = Math.floor((vhi - vlo) / vstep + 1e-9) + 1;
      const exc = kind === "sweep" ? valueOf($("#excitations")) : null;
      const ne = exc ? exc.length : 1;
      if (LIMITS.max_cases && n * ne > LIMITS.max_cases) {
        flag(step, n + " speeds × " + ne + " excitations = " + n * ne + " cases exceed the cap of " + LIMITS.max_cases + " per request; use a larger step");
      }
    }
  }
  if (robust) validateRobust(flag);
  if (kind === "recommendation") {
    $$("fieldset.bound", pane("bounds") || document.createElement("div")).forEach((fs) => {
      const [a, b] = $$("input", fs);
      const va = valueOf(a), vb = valueOf(b);
      setError(fs, "");
      if (va === undefined || vb === undefined) return;
      if ((va === null) !== (vb === null)) flag(fs, "Give both ends of the interval, or neither for the default box");
      else if (va !== null && !(va < vb)) flag(fs, "The lowest value must be below the highest");
    });
  }
  markChanged();
  return problems;
}

// ------------------------------------------------------------------ requests
export function common() {
  const parameters = {};
  paramInputs().forEach((inp) => {
    const v = valueOf(inp);
    if (v !== presetValue(inp)) parameters[inp.name] = v;
  });
  return { model: state.model, preset: (presetSel() && presetSel().value) || null, parameters, ...tyreField() };
}
export function speeds(kind) {
  const lo = valueOf($("#speed-lo")), hi = valueOf($("#speed-hi"));
  if (kind === "recommendation") return { lo, hi };
  return { lo, hi, step: valueOf($("#speed-step")) };
}
export function buildRequest(kind) {
  const req = common();
  if (kind === "sweep" || kind === "analysis") {
    req.mu = caseValue(cases()[0]);
    req.speeds_kmh = speeds(kind);
    if (kind === "sweep") req.excitations_deg = valueOf($("#excitations"));
    return req;
  }
  req.mu_cases = cases().map((fs) => caseValue(fs));
  req.speeds_kmh = speeds(kind);
  const bounds = {};
  $$("fieldset.bound", pane("bounds") || document.createElement("div")).forEach((fs) => {
    const [a, b] = $$("input", fs);
    const va = valueOf(a), vb = valueOf(b);
    if (va !== null && vb !== null) bounds[fs.dataset.field.replace(/^bounds\./, "")] = [va, vb];
  });
  req.bounds = Object.keys(bounds).length ? bounds : null;
  const options = {};
  const g = $("#goals");
  if (g) {
    $$("[data-field^='options.']", g).forEach((el) => {
      const key = el.dataset.field.slice("options.".length);
      options[key] = el.tagName === "SELECT" ? el.value.split(",") : valueOf(el);
    });
  }
  req.options = options;
  const seed = $("#seed");
  if (seed) req.seed = valueOf(seed);
  return robustFields(req);
}

/** The form element for an API field name (FieldError.field), most specific first. */
export function fieldFor(name) {
  let parts = String(name || "").split(".").filter((p) => p !== "" && !TAGS.has(p));
  if (parts[0] === "mu") parts = ["mu_cases", "0"].concat(parts.slice(1));
  for (let n = parts.length; n > 0; n--) {
    const key = parts.slice(0, n).join(".");
    const el = $$('[data-field="' + CSS.escape(key) + '"]').find(isActive);
    if (el && (el.id && errorTarget(el))) return el;
  }
  return null;
}
// ------------------------------------------------------------------ fill from a request
export function setInput(el, v) { if (el && v !== undefined && v !== null) el.value = Array.isArray(v) ? v.map(fmt).join(", ") : fmt(v); }
export function fillForm(kind, req) {
  if (!req) return;
  setModel(req.model);
  if (presetSel()) presetSel().value = req.preset || "";
  applyPreset();
  paramInputs().forEach((inp) => { if (req.parameters && inp.name in req.parameters) setInput(inp, req.parameters[inp.name]); });
  const list = kind === "recommendation" ? req.mu_cases || [] : req.mu !== null && req.mu !== undefined ? [req.mu] : [];
  if (list.length) {
    const lists = list.filter(Array.isArray);
    const n = model().adhesion_params.length;
    const mode = !lists.length ? "uniform" : lists.every((l) => l.length !== n) && model().per_axle ? "axle" : "wheel";
    const radio = $('input[name="mu-mode-' + state.model + '"][value="' + mode + '"]');
    if (radio) radio.checked = true;
    casesEl().replaceChildren();
    list.forEach((v) => addCase(v));
  }
  const sp = req.speeds_kmh;
  if (sp && !Array.isArray(sp)) {
    setInput($("#speed-lo"), sp.lo);
    setInput($("#speed-hi"), sp.hi);
    if (sp.step !== undefined) setInput($("#speed-step"), sp.step);
  } else if (Array.isArray(sp) && sp.length) {
    setInput($("#speed-lo"), Math.min(...sp));
    setInput($("#speed-hi"), Math.max(...sp));
    if (sp.length > 1) setInput($("#speed-step"), (Math.max(...sp) - Math.min(...sp)) / (sp.length - 1));
  }
  if (req.excitations_deg) setInput($("#excitations"), req.excitations_deg);
  if (kind === "recommendation") {
    $$("fieldset.bound", pane("bounds") || document.createElement("div")).forEach((fs) => {
      const name = fs.dataset.field.replace(/^bounds\./, "");
      const [a, b] = $$("input", fs);
      const v = req.bounds && req.bounds[name];
      a.value = v ? fmt(v[0]) : "";
      b.value = v ? fmt(v[1]) : "";
    });
    Object.entries(req.options || {}).forEach(([k, v]) => {
      const el = $('#goals [data-field="options.' + k + '"]');
      if (!el) return;
      if (el.tagName === "SELECT") el.value = Array.isArray(v) ? v.join(",") : String(v); else setInput(el, v);
    });
    if (req.seed !== undefined) setInput($("#seed"), req.seed);
    fillRobust(req, setInput);
  }
  fillTyre(req, common);
  markChanged();
}
