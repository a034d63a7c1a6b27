/* Inline errors next to fields, the status line and the error summary. */
import { $, $$, statusEl, errorsEl } from "./form-state.js";

// ------------------------------------------------------------------ messages
export const isActive = (el) => !el.closest("[hidden], fieldset[disabled]");
export function errorTarget(el) { return document.getElementById(el.id + "-err"); }
export function setError(el, msg, server) {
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
export function clearServerErrors() { $$("[data-server-error]").forEach((el) => setError(el, "")); }
export function say(text, cls) { statusEl.textContent = text; statusEl.className = "status" + (cls ? " " + cls : ""); }
export function showErrors(title, items) {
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
export function labelOf(el) {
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
export function focusField(el) {
  const det = el.closest("details");
  if (det) det.open = true;
  const target = el.matches("input, select") ? el : ($$("input, select", el).find(isActive) || el);
  target.focus();
  if (target.scrollIntoView) target.scrollIntoView({ block: "center" });
}
