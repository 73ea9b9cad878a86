// The explorer: the store (state.js) and what follows it — controls, presets, units switch, plot
// cards, headline, URL — and the update cycle that fetches and draws after each change.
//
// Its public methods are what the other views (lessons, 3D view, monitor, what-if) use: showOnly(),
// addQueryPart(), syncUrl(), onUpdated(), plotElement(), addCard(), addPart(), setOverlay(),
// redraw(), and `state`, the store itself.

import { ApiError, isAbort } from "./api.js";
import { PlotCards } from "./cards.js";
import { Controls } from "./controls.js";
import { SourceCache } from "./cache.js";
import { update } from "./dom.js";
import { renderHeadline, renderStartTorques } from "./headline.js";
import { plotFontSize } from "./palette.js";
import { PLOTS } from "./plots.js";
import { PresetMenu } from "./presets.js";
import { ALWAYS, sourcesOf } from "./sources.js";
import { State } from "./state.js";
import { UnitTable } from "./units.js";

const DEBOUNCE_MS = 20; // `?draw=full`: wait this long after the last input before asking the server
const BUSY_MS = 200; // show the busy indicator when an update takes longer than this
// A change while an update cycle is running waits for it (its answers are drawn, then the newest
// setting is fetched: a drag shows a state every cycle); a cycle running longer than this is
// given up for the newer setting instead (its requests are cancelled). Once the running cycle has its
// answers (it draws), the setting of that moment is asked for ahead, and the next cycle draws it: the
// server computes one state while the page draws the one before (then the newest follows).
const SUPERSEDE_MS = 1000;
const FRAME_FALLBACK_MS = 50; // an update waits for the next animation frame, at most this long
const URL_MS = 1000; // the address is rewritten at most this often while the setting moves

// The setting an update cycle fetches and draws, frozen when it starts: what the render functions
// and the source cache read from a state ({params, sim, get(path)}).
function frozenView(state) {
  const { params, sim } = state.snapshot();
  return { params, sim, get: (path) => { const [g, k] = path.split("."); return params[g][k]; } };
}

const el = (id) => document.getElementById(id);

// The time-series options the page offers, with the server's defaults.
export function simDefaults(simSchema) {
  return { friction: simSchema.properties.friction.default, duration: simSchema.properties.duration.default };
}

export class Explorer {
  // The answers of GET /api/parameters, /api/units, /api/presets and /api/simulate/options.
  constructor({ registry, units, presets, simSchema }) {
    this.registry = registry;
    this.units = new UnitTable(units);
    this.state = new State(registry, simDefaults(simSchema));
    this.state.fromQuery(window.location.search);
    this.cache = new SourceCache();
    this.queryParts = [];
    this.updateListeners = new Set();
    this.parts = []; // other views' work that each update cycle waits for (addPart)
    this.layout = null; // showOnly() called before start()
    this.cycle = 0;
    this.timer = null;
    this.frame = 0;
    this.running = null; // {cycle, t0} of the update cycle in flight
    this.pending = false; // a change arrived while it ran
    this.ahead = null; // {view, key}: the setting asked for ahead, for the next cycle (#fetchAhead)
    this.supersede = null; // gives it up SUPERSEDE_MS after its start when a change is pending
    // `?draw=full`: the old drawing path (debounced updates, every plot drawn with Plotly.react)
    this.fullDraw = new URLSearchParams(window.location.search).get("draw") === "full";
    this.last = null; // record of the last finished update cycle
    this.urlAt = -Infinity; // when the address was last rewritten
    this.urlTimer = 0;
    this.controls = new Controls({
      registry, state: this.state, units: this.units, frontEl: el("front-controls"), groupsEl: el("param-groups"),
      onUnchanged: () => this.#schedule(), onValidity: () => this.#markInvalid(),
    });
    this.lastGood = this.state.defaults; // the parameters of the last update without errors
    this.presets = new PresetMenu({ presets: presets.presets, state: this.state, select: el("preset-select"),
                                    reset: el("reset-button") });
    this.cards = new PlotCards({
      host: el("plots"), plots: PLOTS, state: this.state, cache: this.cache, simSchema,
      context: () => this.#context(), onError: (err) => this.#showFailures([err]),
      units: this.units, front: registry.front || [],
    });
    this.cards.fastDraw = !this.fullDraw;
  }

  // Build the page and run the first update; resolves when it has finished.
  start() {
    this.controls.build();
    this.presets.build();
    this.#buildUnitsSwitch();
    this.cards.build();
    if (this.layout) this.cards.showOnly(...this.layout);
    this.cards.observeVisibility(el("main"), () => this.#schedule(0));
    this.state.subscribe((change) => this.#changed(change));
    this.syncUrl();
    return this.update({ all: true });
  }

  // ----------------------------------------------------------------- for the other views
  // Only the plots `ids` (in that order; marked with `highlight`) are fetched and drawn; null: all.
  showOnly(ids, options = {}) {
    if (this.cards.order.length) this.cards.showOnly(ids, options);
    else this.layout = [ids, options];
  }

  // `part()` gives more of the URL query (e.g. the lesson and its step), put before the state's.
  addQueryPart(part) { this.queryParts.push(part); }

  // `listener(record)` after each finished update cycle (the record of `cmp:updated`).
  onUpdated(listener) { this.updateListeners.add(listener); }

  // A card of another view, placed in the plot grid after the plots (shown and hidden with them).
  addCard(card) { this.cards.adopt(card); }

  // `part.update({state, all})` runs in every update cycle, which finishes when its promise does
  // (e.g. a card that draws from the current setting).
  addPart(part) { this.parts.push(part); }

  // `overlay`: {key(def), traces(def, ctx)}, traces laid over each plot (see PlotCards.draw).
  setOverlay(overlay) { this.cards.overlay = overlay; }

  // Draw again every plot shown whose drawing is out of date (e.g. its overlay changed).
  redraw() { for (const def of this.cards.due(true)) this.cards.draw(def); }

  // The plotly element of a plot card.
  plotElement(id) { return el(`plot-${id}`); }

  // The URL holds no value the model refused or the registry does not allow: those parameters keep
  // their last good value there.
  syncUrl() {
    const keep = {};
    for (const [path, spec] of this.state.specs) {
      const v = this.state.get(path);
      const allowed = spec.type === "bool" || spec.type === "choice" || (v === null && spec.nullable)
        || (typeof v === "number" && Number.isFinite(v) && (spec.minimum ?? -Infinity) <= v && v <= (spec.maximum ?? Infinity));
      if (!allowed || this.controls.invalid.has(path)) keep[path] = this.lastGood[spec.group][spec.key];
    }
    const q = [...this.queryParts.map((p) => p()), this.state.toQuery(keep)].filter(Boolean).join("&");
    const url = window.location.pathname + (q ? `?${q}` : "");
    if (url !== window.location.pathname + window.location.search) window.history.replaceState(null, "", url);
  }

  // The address follows the store at most every URL_MS while the setting keeps changing (a history
  // entry costs the page a same-document navigation of a few milliseconds, and the browser fetches
  // the icon again); the first change after a pause brings it up to date at once, and the newest
  // setting is written at the latest URL_MS after the one before (`urlTimer` pending until then).
  #syncUrlSoon() {
    const wait = this.urlAt + URL_MS - performance.now();
    if (wait <= 0) { this.#flushUrl(); return; }
    if (!this.urlTimer) this.urlTimer = setTimeout(() => this.#flushUrl(), wait);
  }

  #flushUrl() {
    clearTimeout(this.urlTimer);
    this.urlTimer = 0;
    this.urlAt = performance.now();
    this.syncUrl();
  }

  // ----------------------------------------------------------------- state changes
  #changed(change) {
    this.#syncUrlSoon();
    if (change.kind === "units") {
      this.cards.drawAll();
      this.#headline();
      return;
    }
    this.#schedule();
  }

  // Run an update for the newest setting: in the next animation frame (inputs of one frame
  // coalesce), or after the cycle in flight when one is running.
  #schedule(ms = DEBOUNCE_MS) {
    if (this.fullDraw) {
      clearTimeout(this.timer);
      this.timer = setTimeout(() => this.update(), ms);
      return;
    }
    if (this.frame) return;
    const run = () => {
      cancelAnimationFrame(this.frame);
      clearTimeout(this.timer);
      this.frame = 0;
      const r = this.running;
      const age = r ? performance.now() - r.t0 : Infinity;
      if (age >= SUPERSEDE_MS) { this.update(); return; }
      this.pending = true;
      if (r.fetched) this.#fetchAhead();
      clearTimeout(this.supersede);
      this.supersede = setTimeout(() => { if (this.pending && this.running === r) this.update(); }, SUPERSEDE_MS - age);
    };
    this.frame = requestAnimationFrame(run);
    this.timer = setTimeout(run, FRAME_FALLBACK_MS); // no frames in a hidden tab
  }

  #buildUnitsSwitch() {
    for (const radio of document.querySelectorAll("input[name=units]")) {
      radio.checked = radio.value === this.state.units;
      radio.addEventListener("change", () => { if (radio.checked) this.state.setUnits(radio.value); });
    }
    this.state.subscribe((change) => { // a units system set from elsewhere (a saved study)
      if (change.kind !== "units") return;
      for (const radio of document.querySelectorAll("input[name=units]")) radio.checked = radio.value === this.state.units;
    });
  }

  // `sources`: those of the update cycle drawing it; while the time series it fetches is on its way,
  // the note on the starting torques stays as it is (it followed each answer, and blinked at each
  // step), unless the pattern is off: then it goes at once.
  #headline(view = this.state, sources = null) {
    const t = this.cache.data(ALWAYS);
    if (t) renderHeadline(t);
    const current = this.cache.isCurrent("simulate", view), pattern = Boolean(view.get("pattern.enabled"));
    if (!current && pattern && sources?.includes("simulate")) return;
    renderStartTorques(current ? this.cache.data("simulate") : null, pattern);
  }

  // ----------------------------------------------------------------- the update cycle
  async update({ all = false } = {}) {
    const cycle = ++this.cycle;
    const t0 = performance.now();
    this.running = { cycle, t0, fetched: false };
    this.pending = false;
    clearTimeout(this.supersede);
    const ahead = this.ahead; // the setting asked for while the last cycle drew, else the store's now
    this.ahead = null;
    const state = ahead ? ahead.view : this.fullDraw ? this.state : frozenView(this.state);
    const paramsKey = ahead ? ahead.key : this.state.key();
    if (paramsKey !== this.state.key()) this.pending = true; // the setting has moved on since
    const busy = setTimeout(() => { if (cycle === this.cycle) el("busy").hidden = false; }, BUSY_MS);
    const plots = this.cards.due(all);
    const failures = [];
    const fail = (err) => { if (!isAbort(err)) failures.push(err); };
    const sources = sourcesOf(plots);
    const fetches = sources.map((src) => this.cache.fetch(src, state));
    Promise.allSettled(fetches).then(() => {
      if (this.running?.cycle !== cycle) return;
      this.running.fetched = true;
      if (this.pending) this.#fetchAhead();
    });
    await Promise.all([...fetches.map((fetched, i) => fetched
      .then(() => {
        const src = sources[i];
        if (cycle !== this.cycle) return;
        if (src === ALWAYS || src === "simulate") this.#headline(state, sources);
        // a plot moved in place is drawn a moment later: the cycle ends when it is
        return Promise.all(plots.filter((p) => p.sources.includes(src)).map((p) => this.cards.draw(p, false, state)));
      })
      .catch(fail)), ...this.parts.map((part) => Promise.resolve().then(() => part.update({ state, all })).catch(fail))]);
    clearTimeout(busy);
    if (cycle !== this.cycle) return; // a newer update is running
    this.running = null;
    update(el("busy"), "hidden", true);
    if (!failures.length && this.state.key() === paramsKey) this.lastGood = state.params;
    this.#showFailures(failures);
    this.#markInvalid(state);
    if (failures.length) this.#flushUrl();
    this.#setDerived();
    const detail = { cycle, ms: performance.now() - t0, plots: plots.map((p) => p.id), ok: !failures.length,
                     params: paramsKey };
    this.last = detail;
    for (const listener of this.updateListeners) listener(detail);
    document.dispatchEvent(new CustomEvent("cmp:updated", { detail }));
    if (this.pending) this.#schedule(); // the setting moved on meanwhile
  }

  // Ask for the store's setting now, for the next cycle, while the running one draws its answers.
  #fetchAhead() {
    if (this.fullDraw || this.ahead) return;
    const view = frozenView(this.state);
    for (const src of sourcesOf(this.cards.due(false))) this.cache.prefetch(src, view);
    for (const part of this.parts) part.prefetch?.({ state: view });
    this.ahead = { view, key: this.state.key() };
  }

  // While a control holds an entry the model refused, the plots, the headline numbers and the methods
  // table are dimmed and say that they show the last valid setting.
  // `view`: the setting the plots were drawn for (default the store's; a newer one is on its way).
  #markInvalid(view = this.state) {
    const invalid = this.controls.invalid.size > 0;
    this.cards.markStale(invalid, view);
    el("headline").classList.toggle("stale", invalid);
    const note = el("headline-note");
    if (note) {
      update(note, "hidden", !invalid);
      update(note, "textContent", invalid ? "These numbers and the plots are for the last valid setting: "
        + "correct the marked entry." : "");
    }
  }

  #showFailures(failures) {
    const box = el("global-error");
    if (!failures.length) {
      this.controls.clearErrors();
      update(box, "hidden", true);
      update(box, "textContent", "");
      return;
    }
    const seen = new Set();
    const rest = [];
    for (const err of failures) {
      if (err instanceof ApiError && err.status === 422) {
        const fresh = err.detail.filter((d) => { const k = d.field + d.msg; if (seen.has(k)) return false; seen.add(k); return true; });
        rest.push(...this.controls.showErrors(fresh));
      } else {
        rest.push({ msg: err.message || String(err) });
      }
    }
    box.hidden = rest.length === 0;
    box.textContent = rest.map((d) => d.msg).filter((m, i, a) => a.indexOf(m) === i).join(" · ");
  }

  // The effective values of "auto" parameters, as the model computed them.
  #setDerived() {
    const c = this.cache.data("conditioning");
    if (c) {
      this.controls.setDerived("conditioner.half_range", c.half_range);
      this.controls.setDerived("conditioner.cycles", c.cycles);
    }
    const p = this.cache.data("pattern");
    if (p) this.controls.setDerived("pattern.time_constant", p.time_constant);
  }

  #context() {
    return {
      state: this.state, units: this.state.units, fontSize: plotFontSize(),
      unit: (path) => this.state.unitOf(path),
      conv: (si, unit) => this.units.toDisplay(si, unit),
    };
  }
}
