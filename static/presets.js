// The preset menu and Reset (GET /api/presets): a preset replaces every parameter; the menu shows
// the preset the current parameters equal, if any.

import { update } from "./dom.js";

// Whether the parameters `a` hold every value of `b` (numbers to 1e-9 relative).
export function sameParams(a, b) {
  for (const g of Object.keys(b)) {
    for (const k of Object.keys(b[g])) {
      const x = a[g]?.[k], y = b[g][k];
      if (typeof x === "number" && typeof y === "number") {
        if (Math.abs(x - y) > 1e-9 * Math.max(Math.abs(x), Math.abs(y), 1e-300)) return false;
      } else if (x !== y) return false;
    }
  }
  return true;
}

// The preset equal to `params`, or undefined.
export function matchingPreset(presets, params) {
  return presets.find((p) => sameParams(p.full, params));
}

export class PresetMenu {
  constructor({ presets, state, select, reset }) {
    this.presets = presets;
    this.state = state;
    this.select = select;
    this.reset = reset;
  }

  build() {
    for (const p of this.presets) {
      const o = document.createElement("option");
      o.value = p.name;
      o.textContent = p.title;
      o.title = p.description;
      this.select.appendChild(o);
    }
    this.select.addEventListener("change", () => {
      const p = this.presets.find((x) => x.name === this.select.value);
      this.picked = p ? p.name : null;
      if (p) this.state.replace(p.full, { origin: "preset" });
    });
    this.reset.addEventListener("click", () => {
      this.state.replace(this.state.defaults, { sim: this.state.simDefaults, origin: "reset" });
    });
    this.state.subscribe((change) => { if (change.kind !== "units") this.sync(); });
    this.sync();
  }

  // The preset picked last stays shown while the parameters equal it (several presets can share the
  // defaults' values, e.g. Fig. 11 and the paper example); otherwise the first one they equal.
  sync() {
    const picked = this.presets.find((p) => p.name === this.picked);
    const match = picked && sameParams(this.state.params, picked.full) ? picked
      : matchingPreset(this.presets, this.state.params);
    const value = match ? match.name : "", title = match ? match.description : "Custom settings";
    update(this.select, "value", value); // (dom.js: a write restyles every option)
    update(this.select, "title", title);
  }
}
