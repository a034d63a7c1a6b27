/* The form's shared state: data the page renders (models, limits, routes, job states), the
 * elements every module uses, and the run state. */
export const $ = (sel, root) => (root || document).querySelector(sel);
export const $$ = (sel, root) => Array.from((root || document).querySelectorAll(sel));
export const readJSON = (id) => JSON.parse(document.getElementById(id).textContent);
export const MODELS = readJSON("shimmy-models");
export const LIMITS = readJSON("shimmy-limits");
export const PAGE = readJSON("shimmy-page");
/** Route paths and job states from the server: {kinds: {kind: path}, jobs: {status, result,
 *  events, cancel: path with {job_id}}, form: path, terminal_states: [...]}. */
export const API = readJSON("shimmy-api");
export const TERMINAL = API.terminal_states;
/** Path of a job route ("status", "result", "events", "cancel", "report") for job `id`. */
export const jobPath = (route, id) => API.jobs[route].replace("{job_id}", encodeURIComponent(id));

export const form = $("#design-form");
export const modelSel = $("#model");
export const cancelBtn = $("#cancel");
export const statusEl = $("#status");
export const errorsEl = $("#errors");
export const progressEl = $("#progress");
export const progressText = $("#progress-text");
export const LABEL = { sweep: "Sweep", analysis: "Stability report", recommendation: "Recommendation" };
export const TAGS = new Set(["range", "list", "value", "per_wheel", "body"]);
export const state = { model: null, job: null, es: null, abort: null, busy: false, results: {}, seq: 0, lastSaid: -1 };
