/* The API key of the page: kept in this tab's sessionStorage (gone when the tab closes, never
 * in a cookie, never sent elsewhere), sent as `Authorization: Bearer KEY` by apiFetch on every
 * API request, and by openEvents, which reads a job's server-sent events with fetch (an
 * EventSource cannot send headers). Every request of the form goes through apiFetch. */
import { $ } from "./form-state.js";

const STORE = "shimmy.apiKey";
const keyInput = $("#api-key");
const keyState = $("#api-key-state");

export function getKey() {
  try { return sessionStorage.getItem(STORE) || ""; } catch (e) { return ""; }
}
function setKey(k) {
  try { if (k) sessionStorage.setItem(STORE, k); else sessionStorage.removeItem(STORE); } catch (e) { /* private mode */ }
  showKeyState();
}
function showKeyState(msg) {
  const k = getKey();
  keyState.textContent = msg || (k ? "Key " + k.split("_")[1] + "… in use for this tab." : keyState.dataset.none);
  $("#api-key-forget").hidden = !k;
}

/** fetch() of an API path with the key (if any) in the Authorization header. */
export function apiFetch(path, opts) {
  const o = Object.assign({}, opts || {});
  const headers = Object.assign({ Accept: "application/json" }, o.headers || {});
  const k = getKey();
  if (k) headers.Authorization = "Bearer " + k;
  o.headers = headers;
  return fetch(path, o);
}

/** A 401: say why and put the focus on the key field. */
export function askForKey(detail) {
  showKeyState(getKey() ? "This key was not accepted (wrong or revoked): enter another." : "This server needs an API key: enter yours here.");
  keyInput.setAttribute("aria-invalid", "true");
  keyInput.focus();
  return "Not authorised: " + (detail || "an API key is required") + ".";
}

/** Read the server-sent events at `path` with the key: handlers.onEvent(type, data) per event,
 *  handlers.onError(response|null) once it cannot go on (an HTTP error, or the connection lost
 *  10 times in a row); reconnects with Last-Event-ID like an EventSource. Returns {close()}. */
export function openEvents(path, handlers) {
  const ctl = new AbortController();
  let lastId = null, failures = 0, closed = false;
  const dispatch = (ev) => {
    if (ev.id !== null) lastId = ev.id;
    if (ev.data.length) handlers.onEvent(ev.type || "message", ev.data.join("\n"));
  };
  async function connect() {
    while (!closed) {
      let r;
      try {
        const headers = { Accept: "text/event-stream" };
        if (lastId !== null) headers["Last-Event-ID"] = lastId;
        r = await apiFetch(path, { headers, signal: ctl.signal, cache: "no-store" });
      } catch (e) {
        if (closed) return;
        r = null;
      }
      if (r && !r.ok) { closed = true; handlers.onError(r); return; }
      if (r) {
        try {
          const reader = r.body.pipeThrough(new TextDecoderStream()).getReader();
          let buf = "", ev = { type: "", data: [], id: null };
          for (;;) {
            const { value, done } = await reader.read();
            if (done) break;
            failures = 0;
            buf += value;
            const lines = buf.split(/\r\n|\r|\n/);
            buf = lines.pop();
            for (const line of lines) {
              if (line === "") { dispatch(ev); ev = { type: "", data: [], id: null }; continue; }
              if (line.startsWith(":")) continue;
              const i = line.indexOf(":");
              const field = i < 0 ? line : line.slice(0, i);
              const val = i < 0 ? "" : line.slice(i + 1).replace(/^ /, "");
              if (field === "event") ev.type = val;
              else if (field === "data") ev.data.push(val);
              else if (field === "id") ev.id = val;
            }
            if (closed) return;
          }
        } catch (e) {
          if (closed) return;
        }
      }
      if (closed) return;
      if (++failures >= 10) { closed = true; handlers.onError(null); return; }
      await new Promise((res) => setTimeout(res, 1000));
    }
  }
  connect();
  return { close() { closed = true; ctl.abort(); } };
}

/** Wire the key field; onKey() runs after a key is entered (e.g. to load the linked job). */
export function initKey(onKey) {
  keyState.dataset.none = keyState.textContent;
  showKeyState();
  $("#api-key-form").addEventListener("submit", (ev) => {
    ev.preventDefault();
    const k = keyInput.value.trim();
    if (!k) { keyInput.focus(); return; }
    keyInput.value = "";
    keyInput.setAttribute("aria-invalid", "false");
    setKey(k);
    onKey();
  });
  $("#api-key-forget").addEventListener("click", () => { setKey(""); keyInput.focus(); });
}
