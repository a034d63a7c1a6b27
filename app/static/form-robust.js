/* The robust section of the design form: validation, request fields and filling from a request. */
import { $ } from "./form-state.js";
import { check, fmt, valueOf } from "./form-check.js";
import { setError } from "./form-messages.js";

/** True when the form asks for a robust recommendation. */
export function robustOn() { const b = $("#robust-on"); return !!(b && b.checked); }

/** "M=40:65, c_l1=90:110" -> {value: {M: [40, 65], ...}} or {error}. */
export function parseUncertain(text) {
  const out = {};
  const parts = String(text || "").split(/[,;]+/).map((p) => p.trim()).filter(Boolean);
  for (const p of parts) {
    const m = /^([A-Za-z_][A-Za-z0-9_]*)\s*=\s*([^:]+):(.+)$/.exec(p);
    if (!m) return { error: "“" + p + "”: use NAME=LO:HI, e.g. M=40:65" };
    const lo = Number(m[2].trim()), hi = Number(m[3].trim());
    if (!Number.isFinite(lo) || !Number.isFinite(hi)) return { error: "“" + p + "”: LO and HI must be numbers" };
    if (!(lo < hi)) return { error: m[1] + ": the lowest value (" + fmt(lo) + ") must be below the highest (" + fmt(hi) + ")" };
    out[m[1]] = [lo, hi];
  }
  return { value: Object.keys(out).length ? out : null };
}

/** Problems of the robust inputs (shown inline): flag(el, msg) for each. */
export function validateRobust(flag) {
  if (!robustOn()) return;
  const lo = $("#robust-mu-lo"), hi = $("#robust-mu-hi"), n = $("#robust-audit"), unc = $("#robust-uncertain");
  [lo, hi, n].filter(Boolean).forEach((inp) => {
    const r = check(inp);
    if (r.error) flag(inp, r.error); else setError(inp, "");
  });
  setError($("#robust-mu"), "");
  const a = valueOf(lo), b = valueOf(hi);
  if (a !== undefined && b !== undefined && !(a < b)) flag($("#robust-mu"), "The lowest adhesion must be below the highest");
  const u = parseUncertain(unc.value);
  if (u.error) flag(unc, u.error); else setError(unc, "");
}

/** The robust fields of a recommendation request (mu_cases then not sent). */
export function robustFields(req) {
  if (!robustOn()) return req;
  req.mu_cases = null;
  req.mu_range = [valueOf($("#robust-mu-lo")), valueOf($("#robust-mu-hi"))];
  req.uncertain = parseUncertain($("#robust-uncertain").value).value;
  const n = $("#robust-audit");
  if (n) req.audit_samples = valueOf(n);
  return req;
}

/** Fill the robust section from a request (a shared job link). */
export function fillRobust(req, setInput) {
  const on = $("#robust-on");
  if (!on) return;
  const robust = req && (req.mu_range || req.uncertain);
  on.checked = !!robust;
  if (!robust) return;
  const mr = Array.isArray(req.mu_range) && !Array.isArray(req.mu_range[0]) ? req.mu_range : null;
  if (mr) { setInput($("#robust-mu-lo"), mr[0]); setInput($("#robust-mu-hi"), mr[1]); }
  $("#robust-uncertain").value = Object.entries(req.uncertain || {}).map(([k, [a, b]]) => k + "=" + fmt(a) + ":" + fmt(b)).join(", ");
  if (req.audit_samples !== undefined && $("#robust-audit")) setInput($("#robust-audit"), req.audit_samples);
}
