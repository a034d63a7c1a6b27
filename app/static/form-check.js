/* Numbers against a field's constraints (data-min/-max, exclusive bounds, integer, lists). */
// ------------------------------------------------------------------ numbers
export const NUMBER = /^[+-]?(\d+(\.\d*)?|\.\d+)(e[+-]?\d+)?$/i;
export const fmt = (x) => (Number.isFinite(x) ? String(+x.toPrecision(6)) : String(x));
export function rangeText(d) {
  const u = d.unit ? " " + d.unit : "";
  const lo = d.min !== undefined ? fmt(+d.min) : "−∞";
  const hi = d.max !== undefined ? fmt(+d.max) : "∞";
  return (d.exclusiveMin || d.min === undefined ? "(" : "[") + lo + ", " + hi + (d.exclusiveMax || d.max === undefined ? ")" : "]") + u;
}
/** {value} or {error} of one number against the field's constraints. */
export function checkOne(d, text) {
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
export function check(input) {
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
export const valueOf = (input) => check(input).value;
