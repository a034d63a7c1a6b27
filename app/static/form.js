/* Shimmy design form: validation, requests, jobs and results.
 *
 * Every input carries the API's own constraints as data-* attributes (rendered from
 * GET /v1/models and the OpenAPI request schemas): data-field (the API's field name, as in a
 * 422 answer), data-min / data-max (+ data-exclusive-*), data-integer, data-default, data-unit.
 * Nothing is sent while a field is invalid; a 422 from the server is shown next to its field.
 * Jobs are followed with EventSource (GET /v1/jobs/{id}/events) and can be cancelled. */
(function () {
  "use strict";

  const $ = (sel, root) => (root || document).querySelector(sel);
  const $$ = (sel, root) => Array.from((root || document).querySelectorAll(sel));
  const readJSON = (id) => JSON.parse(document.getElementById(id).textContent);
  const MODELS = readJSON("shimmy-models");
  const LIMITS = readJSON("shimmy-limits");
  const PAGE = readJSON("shimmy-page");
  const P = window.ShimmyPlots;

  const form = $("#design-form");
  const modelSel = $("#model");
  const cancelBtn = $("#cancel");
  const statusEl = $("#status");
  const errorsEl = $("#errors");
  const progressEl = $("#progress");
  const progressText = $("#progress-text");
  const PATHS = { sweep: "/v1/sweeps", analysis: "/v1/analyses", recommendation: "/v1/recommendations" };
  const LABEL = { sweep: "Sweep", analysis: "Stability report", recommendation: "Recommendation" };
  const TERMINAL = ["done", "failed", "cancelled", "interrupted"];
  const TAGS = new Set(["range", "list", "value", "per_wheel", "body"]);
  const state = { model: null, job: null, es: null, abort: null, busy: false, results: {}, seq: 0, lastSaid: -1 };

  // ------------------------------------------------------------------ numbers
  const NUMBER = /^[+-]?(\d+(\.\d*)?|\.\d+)(e[+-]?\d+)?$/i;
  const fmt = (x) => (Number.isFinite(x) ? String(+x.toPrecision(6)) : String(x));
  function rangeText(d) {
    const u = d.unit ? " " + d.unit : "";
    const lo = d.min !== undefined ? fmt(+d.min) : "−∞";
    const hi = d.max !== undefined ? fmt(+d.max) : "∞";
    return (d.exclusiveMin || d.min === undefined ? "(" : "[") + lo + ", " + hi + (d.exclusiveMax || d.max === undefined ? ")" : "]") + u;
  }
  /** {value} or {error} of one number against the field's constraints. */
  function checkOne(d, text) {
    const t = String(text).trim().replace(/\u2212/g, "-");
    const u = d.unit ? " " + d.unit : "";
    if (t === "") return { error: "Enter a value" + (d.default !== undefined ? " (default " + d.default + u + ")" : "") };
    if (!NUMBER.test(t)) return { error: "“" + t + "” is not a number" };
    const v = Number(t);
    if (!Number.isFinite(v)) return { error: "“" + t + "” is not a finite number" };
    if (d.integer && !Number.isInteger(v)) return { error: "Enter a whole number" };
    if (d.min !== undefined) {
      const lo = +d.min;
      if (d.exclusiveMin ? v <= lo : v < lo) {
        return { error: fmt(v) + u + " is " + (d.exclusiveMin ? "not above" : "below") + " the minimum " + fmt(lo) + u + "; valid range " + rangeText(d) };
      }
    }
    if (d.max !== undefined) {
      const hi = +d.max;
      if (d.exclusiveMax ? v >= hi : v > hi) {
        return { error: fmt(v) + u + " is " + (d.exclusiveMax ? "not below" : "above") + " the maximum " + fmt(hi) + u + "; valid range " + rangeText(d) };
      }
    }
    return { value: v };
  }
  /** {value} (number, list or null) or {error} of an input. */
  function check(input) {
    const d = input.dataset;
    if (d.list) {
      const parts = input.value.split(/[\s,;]+/).filter(Boolean);
      if (!parts.length) return { error: "Enter at least one value, e.g. 2, 10" };
      const max = +d.maxItems;
      if (max && parts.length > max) return { error: parts.length + " values; at most " + max };
      const out = [];
      for (const p of parts) {
        const r = checkOne(d, p);
        if (r.error) return { error: r.error };
        out.push(r.value);
      }
      return { value: out };
    }
    if (input.value.trim() === "" && !d.required) return { value: null };
    return checkOne(d, input.value);
  }
  const valueOf = (input) => check(input).value;

  // ------------------------------------------------------------------ messages
  const isActive = (el) => !el.closest("[hidden], fieldset[disabled]");
  function errorTarget(el) { return document.getElementById(el.id + "-err"); }
  function setError(el, msg, server) {
    const e = errorTarget(el);
    if (e) e.textContent = msg || "";
    if (el.matches("input, select")) {
      el.setAttribute("aria-invalid", msg ? "true" : "false");
      const f = el.closest(".field");
      if (f) f.classList.toggle("invalid", !!msg);
    } else {
      el.classList.toggle("invalid", !!msg);
    }
    if (msg && server) el.dataset.serverError = "1"; else delete el.dataset.serverError;
    if (msg) { const det = el.closest("details"); if (det) det.open = true; }
  }
  function clearServerErrors() { $$("[data-server-error]").forEach((el) => setError(el, "")); }
  function say(text, cls) { statusEl.textContent = text; statusEl.className = "status" + (cls ? " " + cls : ""); }
  function showErrors(title, items) {
    errorsEl.replaceChildren();
    if (!title) return;
    const p = document.createElement("p");
    p.style.margin = "0";
    p.textContent = title;
    errorsEl.append(p);
    if (items && items.length) {
      const ul = document.createElement("ul");
      items.forEach(({ el, msg }) => {
        const li = document.createElement("li");
        if (el && el.id) {
          const a = document.createElement("a");
          a.href = "#" + el.id;
          a.textContent = labelOf(el) + ": " + msg;
          a.addEventListener("click", (ev) => { ev.preventDefault(); focusField(el); });
          li.append(a);
        } else {
          li.textContent = msg;
        }
        ul.append(li);
      });
      errorsEl.append(ul);
    }
  }
  function labelOf(el) {
    if (el.matches("input, select")) {
      const l = $('label[for="' + el.id + '"]');
      const group = el.closest("fieldset.bound, fieldset.case");
      const lg = group ? group.querySelector("legend") : null;
      const pre = lg ? lg.textContent.replace(/\s+/g, " ").trim() + ", " : "";
      if (l) return pre + l.textContent.replace(/\s+/g, " ").trim();
    }
    const lg = el.querySelector("legend");
    if (lg) return lg.textContent.replace(/\s+/g, " ").trim();
    return el.dataset.field || el.id;
  }
  function focusField(el) {
    const det = el.closest("details");
    if (det) det.open = true;
    const target = el.matches("input, select") ? el : ($$("input, select", el).find(isActive) || el);
    target.focus();
    if (target.scrollIntoView) target.scrollIntoView({ block: "center" });
  }

  // ------------------------------------------------------------------ model and scope
  const model = () => MODELS[state.model];
  const pane = (cls) => $(".model-only." + cls + '[data-model="' + state.model + '"]');
  const presetSel = () => $('#preset-' + CSS.escape(state.model));
  function paramInputs() { const p = pane("params"); return p ? $$("input[data-field]", p) : []; }
  function presetValue(input) {
    const preset = (model().presets || {})[presetSel() ? presetSel().value : ""] || {};
    return input.name in preset ? preset[input.name] : Number(input.dataset.default);
  }
  function setModel(name) {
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
  const casesEl = () => $('.cases[data-model="' + state.model + '"]');
  const cases = () => $$(".case", casesEl());
  const muMode = () => { const r = $('input[name="mu-mode-' + state.model + '"]:checked'); return r ? r.value : "uniform"; };
  function addCase(values) {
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
  function removeCase(fs) {
    const list = cases();
    const i = list.indexOf(fs);
    fs.remove();
    renumber();
    const rest = cases();
    const next = rest[Math.min(i, rest.length - 1)];
    if (next) { const inp = $$("input", next).find(isActive); if (inp) inp.focus(); }
  }
  function renumber() {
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
  function showMode(fs, mode) {
    $$(".case-mode", fs).forEach((d) => { d.hidden = d.dataset.mode !== mode; });
  }
  /** The case as one number (uniform) or a list in adhesion-parameter order. */
  function caseValue(fs, modeArg) {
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
  function perWheel(v) {
    const n = model().adhesion_params.length;
    if (Array.isArray(v)) {
      if (v.length === n) return v.slice();
      const axes = Object.values(model().axle_adhesion);
      if (v.length === axes.length) { const out = []; axes.forEach((names, k) => names.forEach(() => out.push(v[k]))); return out; }
      return Array(n).fill(v[0]);
    }
    return Array(n).fill(v);
  }
  function setCaseValue(fs, v, modeArg) {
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
  function changeMode(newMode, oldMode) {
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
  function markChanged() {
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
  function applyPreset() {
    paramInputs().forEach((inp) => { inp.value = fmt(presetValue(inp)); setError(inp, ""); });
    markChanged();
  }

  // ------------------------------------------------------------------ validation
  function numericIn(root) { return $$("input[data-field]", root).filter(isActive); }
  /** Problems [{el, msg}] of the inputs a request of `kind` uses; shows them inline. */
  function validate(kind) {
    const problems = [];
    const flag = (el, msg) => { setError(el, msg); problems.push({ el, msg }); };
    const inputs = [...paramInputs()];
    const caseList = kind === "recommendation" ? cases() : cases().slice(0, 1);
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
  function common() {
    const parameters = {};
    paramInputs().forEach((inp) => {
      const v = valueOf(inp);
      if (v !== presetValue(inp)) parameters[inp.name] = v;
    });
    return { model: state.model, preset: (presetSel() && presetSel().value) || null, parameters };
  }
  function speeds(kind) {
    const lo = valueOf($("#speed-lo")), hi = valueOf($("#speed-hi"));
    if (kind === "recommendation") return { lo, hi };
    return { lo, hi, step: valueOf($("#speed-step")) };
  }
  function buildRequest(kind) {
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
    return req;
  }

  /** The form element for an API field name (FieldError.field), most specific first. */
  function fieldFor(name) {
    let parts = String(name || "").split(".").filter((p) => p !== "" && !TAGS.has(p));
    if (parts[0] === "mu") parts = ["mu_cases", "0"].concat(parts.slice(1));
    for (let n = parts.length; n > 0; n--) {
      const key = parts.slice(0, n).join(".");
      const el = $$('[data-field="' + CSS.escape(key) + '"]').find(isActive);
      if (el && (el.id && errorTarget(el))) return el;
    }
    return null;
  }

  // ------------------------------------------------------------------ progress
  function setProgress(f, announce) {
    const pct = Math.max(0, Math.min(100, Math.round((f || 0) * 100)));
    progressEl.value = pct;
    progressText.textContent = pct + " %";
    if (announce) {
      const step = Math.floor(pct / 10);
      if (step !== state.lastSaid) { state.lastSaid = step; say(announce + ": " + pct + " %"); }
    }
  }
  function setBusy(on) {
    state.busy = on;
    $$(".buttons button[data-kind]").forEach((b) => { b.disabled = on; });
    cancelBtn.disabled = !on;
    form.setAttribute("aria-busy", on ? "true" : "false");
  }
  function showShare(id) {
    const url = location.origin + "/?job=" + id;
    const a = $("#share-link");
    a.href = "/?job=" + id;
    a.textContent = url;
    $("#share").hidden = false;
  }
  function hideShare() { $("#share").hidden = true; }
  function closeStream() { if (state.es) { state.es.close(); state.es = null; } }

  // ------------------------------------------------------------------ running
  async function run(kind) {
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
      r = await fetch(PATHS[kind], { method: "POST", headers, body: JSON.stringify(body), signal: state.abort.signal });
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

  async function showHttpError(r, kind) {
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
    const retry = r.headers.get("Retry-After");
    const hint = (r.status === 503 || r.status === 504) && kind !== "recommendation"
      ? " Tick “Always queue as a job” to run it in the background." : "";
    showErrors("HTTP " + r.status + ": " + detail + (retry ? " (retry in " + retry + " s)" : "") + "." + hint);
    say("Not run.");
  }

  function follow(id, kind, fromLink) {
    state.job = { id, kind, fromLink };
    closeStream();
    setBusy(true);
    showShare(id);
    history.replaceState(null, "", "?job=" + id);
    say(LABEL[kind] + ": queued as job " + id.slice(0, 8) + "…");
    const es = new EventSource("/v1/jobs/" + id + "/events");
    state.es = es;
    const onEvent = (ev) => {
      let d;
      try { d = JSON.parse(ev.data); } catch (e) { return; }
      if (typeof d.progress === "number") setProgress(d.progress, d.state === "running" ? LABEL[kind] + " running" : null);
      if (ev.type === "state") onState(id, kind, d.state, d.message);
    };
    es.addEventListener("progress", onEvent);
    es.addEventListener("state", onEvent);
    es.onerror = () => {
      // EventSource reconnects by itself (with Last-Event-ID); only a closed stream is final
      if (es.readyState === EventSource.CLOSED && state.es === es) { state.es = null; poll(id, kind); }
    };
  }
  async function poll(id, kind) {
    while (state.job && state.job.id === id) {
      try {
        const r = await fetch("/v1/jobs/" + id, { headers: { Accept: "application/json" } });
        if (!r.ok) { setBusy(false); await showHttpError(r, kind); return; }
        const s = await r.json();
        setProgress(s.progress, s.state === "running" ? LABEL[kind] + " running" : null);
        if (TERMINAL.includes(s.state)) { onState(id, kind, s.state, s.error && s.error.reason); return; }
      } catch (e) { /* keep trying */ }
      await new Promise((res) => setTimeout(res, 1000));
    }
  }
  async function onState(id, kind, st, message) {
    if (!state.job || state.job.id !== id) return;
    if (st === "queued") say(LABEL[kind] + ": queued, waiting for a worker…");
    else if (st === "running") say(LABEL[kind] + ": running…");
    if (!TERMINAL.includes(st)) return;
    closeStream();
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
  async function loadResult(id, fillIn) {
    const r = await fetch("/v1/jobs/" + id + "/result", { headers: { Accept: "application/json" } });
    if (!r.ok) { setBusy(false); await showHttpError(r, "sweep"); return; }
    const res = await r.json();
    if (fillIn) fillForm(res.kind, res.request);
    setProgress(1);
    show(res.kind, res);
    setBusy(false);
    showShare(id);
    say(LABEL[res.kind] + " done.", "done");
  }
  async function loadJob(id) {
    say("Loading job " + id + "…");
    let r;
    try { r = await fetch("/v1/jobs/" + encodeURIComponent(id), { headers: { Accept: "application/json" } }); }
    catch (e) { showErrors("Could not reach the server: " + e.message); return; }
    if (!r.ok) { await showHttpError(r, "sweep"); say("No job loaded."); return; }
    const s = await r.json();
    if (s.state === "done") { setBusy(true); await loadResult(id, true); return; }
    if (!TERMINAL.includes(s.state)) { setProgress(s.progress); follow(id, s.kind, true); return; }
    say("Job " + s.state + ".");
    showErrors("The job was " + s.state + (s.error ? ": " + s.error.reason : "") + "; it has no result.");
  }

  cancelBtn.addEventListener("click", async () => {
    if (state.abort) { state.abort.abort(); return; }
    if (!state.job) return;
    const { id, kind } = state.job;
    cancelBtn.disabled = true;
    say(LABEL[kind] + ": cancelling…");
    try {
      const r = await fetch("/v1/jobs/" + id, { method: "DELETE", headers: { Accept: "application/json" } });
      if (r.status === 409) say(LABEL[kind] + ": already finished.");
      // the event stream brings the cancelled state
    } catch (e) { showErrors("Could not cancel: " + e.message); cancelBtn.disabled = false; }
  });

  // ------------------------------------------------------------------ fill from a request
  function setInput(el, v) { if (el && v !== undefined && v !== null) el.value = Array.isArray(v) ? v.map(fmt).join(", ") : fmt(v); }
  function fillForm(kind, req) {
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
    }
    markChanged();
  }

  // ------------------------------------------------------------------ results
  function show(kind, res) {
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
      }
    } catch (e) {
      showErrors("Could not draw the " + LABEL[kind].toLowerCase() + ": " + e.message);
    }
    $$(".plot", art).forEach((div) => { if (div.data) div.dataset.traces = String(div.data.length); });
    art.dataset.jobId = res.job_id || "";
    art.dataset.rendered = String(Date.now());
    if (art.scrollIntoView) art.scrollIntoView({ block: "nearest" });
  }
  // ------------------------------------------------------------------ before/after sweeps
  const sleep = (ms) => new Promise((res) => setTimeout(res, ms));
  /** A sweep's report: answered directly, or followed as a job until done. */
  async function sweepResult(body, onProgress) {
    const r = await fetch(PATHS.sweep, { method: "POST", headers: { "Content-Type": "application/json", Accept: "application/json" }, body: JSON.stringify(body) });
    if (r.status === 200) return r.json();
    let d = null;
    try { d = await r.json(); } catch (e) { d = null; }
    if (r.status !== 202) {
      const why = d && Array.isArray(d.detail) ? d.detail.map((x) => x.field + ": " + x.msg).join("; ") : (d && d.detail) || r.statusText;
      throw new Error("HTTP " + r.status + ": " + why);
    }
    for (;;) {
      await sleep(600);
      const st = await (await fetch("/v1/jobs/" + d.id, { headers: { Accept: "application/json" } })).json();
      onProgress(st.progress);
      if (st.state === "done") return (await (await fetch("/v1/jobs/" + d.id + "/result", { headers: { Accept: "application/json" } })).json()).result;
      if (TERMINAL.includes(st.state)) throw new Error("the sweep job was " + st.state + (st.error ? ": " + st.error.reason : ""));
    }
  }
  async function compare() {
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

  function download(kind, format) {
    const res = state.results[kind];
    if (!res) return;
    const m = MODELS[(res.request && res.request.model) || state.model];
    const text = format === "json" ? JSON.stringify(res, null, 2) + "\n" : P.CSV[kind](res, m);
    const blob = new Blob([text], { type: format === "json" ? "application/json" : "text/csv" });
    const a = document.createElement("a");
    a.href = URL.createObjectURL(blob);
    const stamp = res.job_id || new Date().toISOString().replace(/[:.]/g, "-");
    a.download = "shimmy-" + kind + "-" + stamp + "." + format;
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 10000);
  }

  // ------------------------------------------------------------------ wiring
  form.addEventListener("submit", (ev) => {
    ev.preventDefault();
    const kind = (ev.submitter && ev.submitter.dataset.kind) || "sweep";
    run(kind);
  });
  form.addEventListener("change", (ev) => {
    const t = ev.target;
    if (t === modelSel) { setModel(t.value); return; }
    if (t.name === "preset") { applyPreset(); return; }
    if (t.name && t.name.startsWith("mu-mode-")) {
      const old = cases()[0] ? ($$(".case-mode", cases()[0]).find((d) => !d.hidden) || {}).dataset : null;
      changeMode(t.value, old ? old.mode : "uniform");
      return;
    }
    if (t.matches("input[data-field]")) {
      const r = check(t);
      setError(t, r.error || "");
      markChanged();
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
  $("#compare-run").addEventListener("click", compare);
  $$("[data-download]").forEach((b) => b.addEventListener("click", () => download(b.dataset.download, b.dataset.format)));
  $("#copy-link").addEventListener("click", async () => {
    const url = $("#share-link").textContent;
    try { await navigator.clipboard.writeText(url); say("Link copied."); }
    catch (e) { const range = document.createRange(); range.selectNodeContents($("#share-link")); getSelection().removeAllRanges(); getSelection().addRange(range); say("Link selected; copy it with Ctrl+C."); }
  });

  setModel(PAGE.selected || modelSel.value);
  if (PAGE.job) loadJob(PAGE.job);
  document.documentElement.dataset.ready = "1";
  window.ShimmyForm = { state, validate, buildRequest, fieldFor };
})();
