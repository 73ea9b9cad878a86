// Talking to the explorer API: JSON in, JSON or CSV out, errors with their field paths.

export class ApiError extends Error {
  constructor(status, detail) {
    const items = Array.isArray(detail) ? detail : [{ msg: String(detail), field: "" }];
    super(items.map((d) => d.msg).join("; "));
    this.status = status;
    this.detail = items;
  }
}

async function failure(resp) {
  let detail = `${resp.status} ${resp.statusText}`;
  try {
    const body = await resp.json();
    detail = body.detail ?? detail;
  } catch (_) { /* not JSON */ }
  return new ApiError(resp.status, detail);
}

export async function getJSON(url) {
  const resp = await fetch(url, { headers: { Accept: "application/json" } });
  if (!resp.ok) throw await failure(resp);
  return resp.json();
}

export async function postJSON(url, body, signal) {
  const resp = await fetch(url, {
    method: "POST", signal,
    headers: { "Content-Type": "application/json", Accept: "application/json" },
    body: JSON.stringify(body),
  });
  if (!resp.ok) throw await failure(resp);
  return resp.json();
}

// The model routes a slider step draws from: asked for in the same turn of the event loop, they
// travel as one POST /api/batch (app/api/routes/batch.py), each answered as its route answers it,
// as soon as it is (a line of JSON each).
// One fetch less per source and step: about 2 ms of the main thread each, and the server's HTTP.
const BATCHED = new Set(["/api/torques", "/api/simulate", "/api/conditioning", "/api/kinematics",
  "/api/friction", "/api/integrals/map", "/api/pattern", "/api/sensitivity"]);
// A step asks for two to four sources: they travel together. More at once (a page load asks for every
// source, seven or eight, the E maps' 430 KB among them) go as requests of their own, in parallel: the
// plots above the fold then draw sooner (median of six loads at 1366 x 768: 914 ms, against 1142 ms
// in one batch).
const BATCH_MAX = 4;
let queued = null; // the requests asked in this turn, sent at its end

const cancelled = () => new DOMException("The request was cancelled.", "AbortError");

function settle(item, ok, value) {
  if (item.done) return;
  item.done = true;
  (ok ? item.resolve : item.reject)(value);
}

// The lines of JSON of a streamed answer, each passed to `each` as it arrives.
async function readLines(resp, each) {
  const reader = resp.body.getReader(), decoder = new TextDecoder();
  let text = "";
  for (;;) {
    const { done, value } = await reader.read();
    text += decoder.decode(value || new Uint8Array(), { stream: !done });
    let end;
    while ((end = text.indexOf("\n")) >= 0) {
      const line = text.slice(0, end);
      text = text.slice(end + 1);
      if (line) each(JSON.parse(line));
    }
    if (done) return;
  }
}

// Send `items` ({url, body, ...}) in one request (a plain POST when there is one) and settle each
// with its answer as it arrives (a line of JSON per item); the request is cancelled once all of
// them are.
function sendBatch(items) {
  const controller = new AbortController();
  for (const item of items) item.batch = { controller, items };
  const fail = (err) => items.forEach((item) => settle(item, false, err));
  if (items.length === 1) {
    postJSON(items[0].url, items[0].body, controller.signal).then((body) => settle(items[0], true, body), fail);
    return;
  }
  const answer = ({ index, status, body }) => {
    const item = items[index];
    if (!item) return;
    if (status >= 200 && status < 300) settle(item, true, body);
    else settle(item, false, new ApiError(status, body?.detail ?? `${status}`));
  };
  fetch("/api/batch", {
    method: "POST", signal: controller.signal,
    headers: { "Content-Type": "application/json", Accept: "application/x-ndjson" },
    body: JSON.stringify({ requests: items.map((i) => ({ path: i.url, body: i.body })) }),
  }).then(async (resp) => {
    if (!resp.ok) throw await failure(resp);
    await readLines(resp, answer);
    fail(new ApiError(500, "the server sent no answer for this request"));
  }).catch(fail);
}

function sendQueued() {
  const items = queued.filter((i) => !i.done);
  queued = null;
  if (items.length > BATCH_MAX) items.forEach((item) => sendBatch([item]));
  else if (items.length) sendBatch(items);
}

// postJSON, with the requests of the model routes asked in one turn of the event loop sent together;
// each resolves, fails (ApiError) or is cancelled (`signal`) on its own.
export function postModel(url, body, signal) {
  if (!BATCHED.has(url)) return postJSON(url, body, signal);
  return new Promise((resolve, reject) => {
    if (signal?.aborted) { reject(cancelled()); return; }
    const item = { url, body, resolve, reject, done: false, batch: null };
    if (!queued) { queued = []; queueMicrotask(sendQueued); }
    queued.push(item);
    signal?.addEventListener("abort", () => {
      settle(item, false, cancelled());
      if (item.batch && item.batch.items.every((i) => i.done)) item.batch.controller.abort();
    }, { once: true });
  });
}

// A POST asked for before it is needed (during a drag, for the next update cycle while this one
// draws) and taken by the code that needs it: held under the key of its request, at most one.
export class EarlyRequest {
  #held = null; // {key, controller, promise}

  // Send `body` to `url` now (cancelling the one held for another key).
  ask(key, url, body) {
    if (this.#held?.key === key) return;
    this.drop();
    const controller = new AbortController();
    const promise = postModel(url, body, controller.signal);
    promise.catch(() => {}); // its failure is that of the code that takes it
    this.#held = { key, controller, promise };
  }

  // {controller, promise} of the request for `key`: the one asked for early, else a new one (the one
  // held for another key is cancelled).
  take(key, url, body) {
    const held = this.#held;
    this.#held = null;
    if (held?.key === key) return held;
    held?.controller.abort();
    const controller = new AbortController();
    return { controller, promise: postModel(url, body, controller.signal) };
  }

  drop() {
    this.#held?.controller.abort();
    this.#held = null;
  }
}

export async function postForBlob(url, body) {
  const resp = await fetch(url, {
    method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body),
  });
  if (!resp.ok) throw await failure(resp);
  return resp.blob();
}

// `method` on `url` with an optional JSON body; the parsed answer, or null for one without a body (204).
export async function requestJSON(method, url, body) {
  const init = { method, headers: { Accept: "application/json" } };
  if (body !== undefined) {
    init.headers["Content-Type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  const resp = await fetch(url, init);
  if (!resp.ok) throw await failure(resp);
  return resp.status === 204 ? null : resp.json();
}

// A file the server sends for download: its content and the name its Content-Disposition gives.
export async function getFile(url, fallbackName) {
  const resp = await fetch(url);
  if (!resp.ok) throw await failure(resp);
  const disposition = resp.headers.get("Content-Disposition") || "";
  const utf8 = /filename\*=UTF-8''([^;]+)/i.exec(disposition);
  const plain = /filename="([^"]+)"/i.exec(disposition);
  let filename = fallbackName;
  try {
    filename = utf8 ? decodeURIComponent(utf8[1]) : plain ? plain[1] : fallbackName;
  } catch (_) { /* a malformed name: the fallback */ }
  return { blob: await resp.blob(), filename };
}

// An error for a person: each item of an ApiError as "field: message (allowed: ...)", one a line.
export function errorText(err) {
  if (!(err instanceof ApiError)) return err && err.message ? err.message : String(err);
  return err.detail.map((d) => (d.field ? `${d.field}: ` : "") + d.msg.replace(/^[\w.[\]]+: /, "")
    + (d.allowed ? ` (allowed: ${d.allowed})` : "")).join("\n");
}

export function isAbort(err) {
  return err && (err.name === "AbortError" || err.code === 20);
}

export function saveBlob(blob, filename) {
  const url = URL.createObjectURL(blob);
  const a = document.createElement("a");
  a.href = url;
  a.download = filename;
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}
