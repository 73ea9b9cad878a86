// The explorer's one store: every parameter (SI), the time-series options, the units system,
// mirrored in the URL.
//
// Nothing else holds or assigns these: `params`, `sim` and `units` are read-only (the objects are
// frozen and replaced on every change), and every change goes through a method below, which tells
// the subscribers. A subscriber gets one change record per change:
//   {kind: "param" | "sim" | "replace" | "units", paths: [...], origin}
// `paths` are registry paths ("process.pad_speed") and "sim.<key>" for the time-series options;
// `origin` is what the caller said it was (the controls pass "slider" or "number").

function clone(x) { return JSON.parse(JSON.stringify(x)); }

function frozen(x) {
  if (x && typeof x === "object") {
    for (const v of Object.values(x)) frozen(v);
    Object.freeze(x);
  }
  return x;
}

export const UNIT_SYSTEMS = ["eng", "si"];

export class State {
  #params;
  #sim;
  #units = "eng";
  #listeners = new Set();

  // `registry` as GET /api/parameters serves it; `simDefaults` the time-series options the page
  // offers, with the server's defaults ({friction, duration}).
  constructor(registry, simDefaults) {
    this.specs = new Map(registry.parameters.map((s) => [s.path, s]));
    this.defaults = frozen(clone(registry.defaults));
    this.simDefaults = frozen({ ...simDefaults });
    this.#params = this.defaults;
    this.#sim = this.simDefaults;
  }

  get params() { return this.#params; }
  get sim() { return this.#sim; }
  get units() { return this.#units; }

  // Call `listener(change)` after every change; returns the function that unsubscribes it.
  subscribe(listener) {
    this.#listeners.add(listener);
    return () => this.#listeners.delete(listener);
  }

  #notify(kind, paths, origin) {
    const change = { kind, paths, origin };
    for (const listener of [...this.#listeners]) listener(change);
  }

  // What an update cycle's record carries in `params`: the request inputs, as one string.
  key() { return JSON.stringify(this.#params) + JSON.stringify(this.#sim); }

  get(path) {
    const [g, k] = path.split(".");
    return this.#params[g][k];
  }

  // Set one parameter; returns whether it changed.
  set(path, value, { origin = "" } = {}) {
    const [g, k] = path.split(".");
    if (!this.specs.has(path) || this.#params[g][k] === value) return false;
    this.#params = frozen({ ...this.#params, [g]: { ...this.#params[g], [k]: value } });
    this.#notify("param", [path], origin);
    return true;
  }

  // Set one time-series option; returns whether it changed.
  setSim(key, value, { origin = "" } = {}) {
    if (!(key in this.simDefaults) || this.#sim[key] === value) return false;
    this.#sim = frozen({ ...this.#sim, [key]: value });
    this.#notify("sim", [`sim.${key}`], origin);
    return true;
  }

  // Replace every parameter (a preset, Reset, a lesson step); missing ones take the defaults.
  // `sim`: the time-series options too (an object; missing keys take the defaults), or undefined
  // to keep them.
  replace(params, { sim, origin = "" } = {}) {
    this.#params = this.#merged(params);
    if (sim !== undefined) this.#sim = this.#mergedSim(sim);
    this.#notify("replace", this.#allPaths(), origin);
  }

  // What to hand back to restore() later: the parameters and the options (immutable).
  snapshot() { return { params: this.#params, sim: this.#sim }; }

  restore(snapshot, { origin = "" } = {}) { this.replace(snapshot.params, { sim: snapshot.sim, origin }); }

  setUnits(system, { origin = "" } = {}) {
    if (!UNIT_SYSTEMS.includes(system) || this.#units === system) return false;
    this.#units = system;
    this.#notify("units", [], origin);
    return true;
  }

  // The unit a parameter is shown in under the current system.
  unitOf(path) {
    const s = this.specs.get(path);
    return this.#units === "si" ? s.unit : s.display_unit;
  }

  // URL query: only what differs from the defaults, SI values, plus the units system. `keep`: values
  // ({path: value}) to write instead of the current ones.
  toQuery(keep = {}) {
    const q = new URLSearchParams();
    if (this.#units !== "eng") q.set("units", this.#units);
    for (const [k, d] of Object.entries(this.simDefaults)) {
      if (this.#sim[k] !== d) q.set(`sim.${k}`, encodeValue(this.#sim[k]));
    }
    for (const [path, spec] of this.specs) {
      const v = path in keep ? keep[path] : this.get(path);
      if (v !== this.defaults[spec.group][spec.key]) q.set(path, encodeValue(v));
    }
    return q.toString();
  }

  // Everything from a URL query (what it leaves out takes the defaults); unknown keys are ignored.
  fromQuery(search, { origin = "url" } = {}) {
    const q = new URLSearchParams(search);
    const params = clone(this.defaults);
    const sim = { ...this.simDefaults };
    let units = "eng";
    for (const [key, raw] of q) {
      if (key === "units") { if (UNIT_SYSTEMS.includes(raw)) units = raw; continue; }
      if (key.startsWith("sim.") && key.slice(4) in this.simDefaults) {
        const k = key.slice(4);
        sim[k] = typeof this.simDefaults[k] === "number" && Number.isFinite(Number(raw)) ? Number(raw) : raw;
        continue;
      }
      const spec = this.specs.get(key);
      if (spec) params[spec.group][spec.key] = decodeValue(raw, spec);
    }
    this.setUnits(units, { origin });
    this.replace(params, { sim, origin });
  }

  #merged(params) {
    const next = clone(this.defaults);
    for (const [g, values] of Object.entries(params || {})) {
      if (!next[g]) continue;
      for (const [k, v] of Object.entries(values)) if (k in next[g]) next[g][k] = v;
    }
    return frozen(next);
  }

  #mergedSim(sim) {
    const next = { ...this.simDefaults };
    for (const [k, v] of Object.entries(sim || {})) if (k in next) next[k] = v;
    return frozen(next);
  }

  #allPaths() { return [...this.specs.keys(), ...Object.keys(this.simDefaults).map((k) => `sim.${k}`)]; }
}

// A value in an address (the state's query and the snapshots of compare.js), and back.
export function encodeValue(v) {
  if (v === null) return "auto";
  if (typeof v === "number") return String(Number(v.toPrecision(12)));
  return String(v);
}

export function decodeValue(raw, spec) {
  if (raw === "auto" && spec.nullable) return null;
  if (spec.type === "bool") return raw === "true" || raw === "1";
  if (spec.type === "choice") return raw;
  const x = Number(raw);
  return Number.isFinite(x) ? x : raw; // a non-number goes to the server, which names the field
}
