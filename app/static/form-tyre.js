/* The vehicle card's tyre: a .tir upload, reduced by the server at the model's load (its values
 * and the file's MF force beside the reduced law); requests then carry the file's name and text
 * as `tyre`, which sets the tyre's force law, relaxation length and trail. */
import { $, API, state } from "./form-state.js";
import { apiFetch } from "./form-auth.js";
import { setError } from "./form-messages.js";
import { axisStyle, baseLayout, draw, num } from "./plot-base.js";

const input = () => $("#tyre-file");
const view = () => $("#tyre-view");
const ROWS = [
  ["C", "C", ""], ["D", "D_n", "N"], ["E", "E", ""], ["B", "B_per_rad", "1/rad"],
  ["Kyα", "K_alpha_n_per_rad", "N/rad"], ["σ", "sigma_m", "m"], ["Dt0", "trail_m", "m"],
];

/** The request's `tyre` entry ({} without an upload). */
export function tyreField() { return state.tyre ? { tyre: state.tyre } : {}; }

/** Reduce the uploaded file for the vehicle `common` ({model, preset, parameters}) and show it. */
export async function showTyre(common) {
  $("#tyre-clear").hidden = !state.tyre;
  if (!state.tyre) { view().hidden = true; setError(input(), ""); return; }
  const seq = (state.tyreSeq = (state.tyreSeq || 0) + 1);
  const r = await apiFetch(API.tyre, {
    method: "POST", headers: { "content-type": "application/json" },
    body: JSON.stringify(Object.assign({}, common, { tyre: state.tyre })),
  });
  const body = await r.json().catch(() => ({}));
  if (seq !== state.tyreSeq) return; // a newer upload or vehicle answered first
  if (!r.ok) {
    const d = (body.detail || [])[0];
    setError(input(), d ? d.msg : "The tyre file could not be reduced (HTTP " + r.status + ")");
    view().hidden = true;
    return;
  }
  setError(input(), "");
  render(body);
}

function render(d) {
  $("#tyre-summary").textContent = d.source + ": " + d.formulation + ", FNOMIN " + num(d.fnomin_n, 5) +
    " N, reduced at the model's load Fz = " + num(d.fz_n, 5) + " N. SHA-256 " + d.sha256.slice(0, 16) + "…";
  $("#tyre-values").replaceChildren(...ROWS.map(([label, key, unit]) => {
    const tr = document.createElement("tr");
    const v = d[key];
    [label, v === null ? "not in the file (model value kept)" : num(v, 6), unit].forEach((t) => {
      const td = document.createElement("td");
      td.textContent = t;
      tr.append(td);
    });
    return tr;
  }));
  const notes = d.warnings.concat(d.unrepresented.map((u) => "not represented: " + u));
  $("#tyre-notes").replaceChildren(...notes.map((t) => Object.assign(document.createElement("li"), { textContent: t })));
  view().hidden = false;
  const c = d.curve;
  draw($("#tyre-plot"), {
    data: [
      { x: c.slip_deg, y: c.file_n.map((f) => f / 1000), name: "file: full MF", mode: "lines" },
      { x: c.slip_deg, y: c.reduced_n.map((f) => f / 1000), name: "reduced: the model's law", mode: "lines", line: { dash: "dash" } },
    ],
    layout: baseLayout({
      height: 280,
      xaxis: axisStyle({ title: { text: "slip angle α (deg)" } }),
      yaxis: axisStyle({ title: { text: "lateral force Fy (kN)" } }),
    }),
  });
}

/** Wire the upload and its clear button; `common()` gives the vehicle part of a request. */
export function initTyre(common) {
  state.tyre = null;
  input().addEventListener("change", async () => {
    const f = input().files[0];
    if (!f) return;
    state.tyre = { name: f.name, text: await f.text() };
    showTyre(common());
  });
  $("#tyre-clear").addEventListener("click", () => { state.tyre = null; input().value = ""; showTyre(common()); });
}

/** The form filled from a job's request: its tyre (or none). */
export function fillTyre(req, common) { state.tyre = (req && req.tyre) || null; showTyre(common()); }
