// The answers of the API sources, one per source, kept while the request they answer stays the
// same; a request made stale by a newer setting is cancelled. A request may be made ahead (during a
// drag, for the next update cycle while this one draws): its answer is held apart, and becomes the
// source's answer when that cycle fetches it.

import { EarlyRequest } from "./api.js";
import { SOURCES, skipReason, sourceKey } from "./sources.js";

export class SourceCache {
  constructor() {
    this.answers = new Map(); // source -> {key, data}
    this.inflight = new Map(); // source -> {key, controller, promise}
    this.ahead = new Map(); // source -> EarlyRequest: asked for before it is fetched
  }

  has(source) { return this.answers.has(source); }

  // The last answer of a source (whatever setting it was for), or undefined.
  data(source) { return this.answers.get(source)?.data; }

  key(source) { return this.answers.get(source)?.key; }

  // Whether the answer held for `source` is the one for `state`.
  isCurrent(source, state) {
    const a = this.answers.get(source);
    return Boolean(a) && a.key === sourceKey(source, state);
  }

  // The answer of `source` for `state`: held, already asked for, or asked for now.
  fetch(source, state) {
    const key = sourceKey(source, state);
    const have = this.answers.get(source);
    if (have && have.key === key) return Promise.resolve(have.data);
    const skipped = skipReason(source, state);
    if (skipped) {
      this.inflight.get(source)?.controller.abort();
      this.ahead.get(source)?.drop();
      const data = { skipped };
      this.answers.set(source, { key, data });
      return Promise.resolve(data);
    }
    const running = this.inflight.get(source);
    if (running && running.key === key) return running.promise;
    if (running) running.controller.abort(); // a stale request: its answer would be thrown away
    const { controller, promise: answer } = this.#early(source).take(key, SOURCES[source].url, JSON.parse(key));
    const promise = answer
      .then((data) => { this.answers.set(source, { key, data }); return data; })
      .finally(() => { if (this.inflight.get(source)?.controller === controller) this.inflight.delete(source); });
    this.inflight.set(source, { key, controller, promise });
    return promise;
  }

  // Ask for the answer of `source` for `state` now, to be taken by a later fetch(source, state); the
  // source's answer stays what it is until then. Nothing is asked when that answer is held or on its way.
  prefetch(source, state) {
    const key = sourceKey(source, state);
    if (this.answers.get(source)?.key === key || this.inflight.get(source)?.key === key
        || skipReason(source, state)) return;
    this.#early(source).ask(key, SOURCES[source].url, JSON.parse(key));
  }

  #early(source) {
    if (!this.ahead.has(source)) this.ahead.set(source, new EarlyRequest());
    return this.ahead.get(source);
  }
}
