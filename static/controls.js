// Parameter controls generated from the registry (GET /api/parameters): its labels, its front row
// (registry.front, shown above the collapsible groups), ranges and units. The controls follow the
// store: an edit goes to the state, and every change of the state is shown here.

import { update as set } from "./dom.js";
import { fmt } from "./format.js";
import { unitLabel } from "./units.js";

const STEPS = 500; // slider positions: arrow keys move 1/500 of the slider range

function domId(path) { return path.replace(/\./g, "-"); }

export class Controls {
  // `onUnchanged()`: an edit that left the value as it was (the update is asked for again, so a
  // server error about that value shows again).
  // `onValidity()`: a control was marked invalid or cleared (see `invalid`).
  constructor({ registry, state, units, frontEl, groupsEl, onUnchanged, onValidity = () => {} }) {
    this.registry = registry;
    this.state = state;
    this.units = units;
    this.frontEl = frontEl;
    this.groupsEl = groupsEl;
    this.onUnchanged = onUnchanged;
    this.onValidity = onValidity;
    this.invalid = new Set(); // paths whose control shows an error
    this.typed = new Map(); // path -> the text last typed into its number field
    // the front row, with each tool's own speed beside the pad speed (the platen and orbit speeds are
    // what the rotary and orbital tools have instead of it)
    const toolSpeeds = registry.parameters.filter((s) => s.group === "tool" && /_speed$/.test(s.key)).map((s) => s.path);
    const front = [...(registry.front || [])];
    front.splice(front.includes("process.pad_speed") ? front.indexOf("process.pad_speed") + 1 : front.length, 0,
                 ...toolSpeeds.filter((p) => !front.includes(p)));
    this.front = front;
    this.controls = new Map();
    this.derived = new Map();
  }

  build() {
    const specs = this.registry.parameters;
    for (const path of this.front) {
      const spec = specs.find((s) => s.path === path);
      if (spec) this.frontEl.appendChild(this.#control(spec));
    }
    for (const g of this.registry.groups) {
      const inGroup = specs.filter((s) => s.group === g.name && !this.front.includes(s.path));
      if (!inGroup.length) continue;
      const details = document.createElement("details");
      details.className = "group";
      details.dataset.group = g.name;
      const summary = document.createElement("summary");
      summary.textContent = g.title;
      const desc = document.createElement("span");
      desc.className = "gdesc";
      desc.textContent = g.description;
      summary.appendChild(desc);
      details.appendChild(summary);
      for (const spec of inGroup) details.appendChild(this.#control(spec));
      this.groupsEl.appendChild(details);
    }
    this.state.subscribe((change) => {
      if (change.kind === "replace") this.clearErrors();
      this.refresh(change.kind === "units" || change.kind === "replace" ? null : change.paths, { from: change.origin });
    });
    this.refresh();
  }

  // Slider position <-> SI value (linear or logarithmic slider scale).
  #toPos(spec, v) {
    const lo = spec.slider_min, hi = spec.slider_max;
    let f = spec.scale === "log" ? Math.log(v / lo) / Math.log(hi / lo) : (v - lo) / (hi - lo);
    if (!Number.isFinite(f)) f = 0;
    return Math.round(Math.min(1, Math.max(0, f)) * STEPS);
  }

  #fromPos(spec, pos) {
    const lo = spec.slider_min, hi = spec.slider_max, f = pos / STEPS;
    const v = spec.scale === "log" ? lo * Math.pow(hi / lo, f) : lo + (hi - lo) * f;
    if (spec.type === "int") return Math.round(v);
    // round to the decade of one slider step in the unit on screen (3.16 psi, 22 rpm, not 3.155 or 22.32)
    const unit = this.state.unitOf(spec.path);
    const x = this.units.toDisplay(v, unit);
    const next = this.units.toDisplay(spec.scale === "log" ? v * Math.pow(hi / lo, 1 / STEPS) : v + (hi - lo) / STEPS, unit);
    const quantum = Math.pow(10, Math.floor(Math.log10(Math.abs(next - x) || 1)));
    const shown = Number((Math.round(x / quantum) * quantum).toPrecision(12));
    return this.units.toSI(shown, unit);
  }

  #tooltip(spec) {
    const unit = this.state.unitOf(spec.path);
    const lines = [spec.description];
    const where = [spec.symbol, spec.equation].filter(Boolean).join(" — ");
    if (where) lines.push(`Paper: ${where} (Yi 2005)`);
    lines.push(`Allowed: ${this.rangeText(spec, unit)}`);
    if (spec.nullable) lines.push(`auto: ${spec.null_meaning}`);
    return lines.join("\n");
  }

  rangeText(spec, unit = this.state.unitOf(spec.path)) {
    if (spec.type === "bool") return "on or off";
    if (spec.type === "choice") return spec.choices.join(", ");
    const lo = fmt(this.units.toDisplay(spec.minimum, unit), 4);
    const hi = fmt(this.units.toDisplay(spec.maximum, unit), 4);
    return `${lo} to ${hi} ${unitLabel(unit)}`.trim() + (spec.nullable ? " or auto" : "");
  }

  #control(spec) {
    const id = domId(spec.path);
    const wrap = document.createElement("div");
    wrap.className = "param";
    wrap.dataset.path = spec.path;
    const c = { spec, wrap };

    const label = document.createElement("label");
    const name = document.createElement("span");
    name.textContent = spec.label + " ";
    if (spec.symbol) {
      const sym = document.createElement("span");
      sym.className = "sym";
      sym.textContent = spec.symbol;
      name.appendChild(sym);
    }
    label.appendChild(name);
    // the "i": a button (reachable by keyboard) that shows the description, the paper's symbol and the range
    const info = document.createElement("button");
    info.type = "button";
    info.className = "info";
    info.textContent = "i";
    info.setAttribute("aria-label", `About ${spec.label}`);
    info.setAttribute("aria-expanded", "false");
    info.setAttribute("aria-controls", `tip-${id}`);
    const tip = document.createElement("div");
    tip.className = "tip";
    tip.id = `tip-${id}`;
    tip.hidden = true;
    info.addEventListener("click", (e) => {
      e.preventDefault(); // inside the label: no click on its input
      tip.hidden = !tip.hidden;
      info.setAttribute("aria-expanded", String(!tip.hidden));
    });
    info.addEventListener("keydown", (e) => { if (e.key === "Escape" && !tip.hidden) { e.stopPropagation(); info.click(); } });
    label.appendChild(info);
    c.label = label;
    c.info = info;
    c.tip = tip;
    wrap.appendChild(label);
    wrap.appendChild(tip);

    const row = document.createElement("div");
    row.className = "row";
    wrap.appendChild(row);

    if (spec.type === "bool") {
      const box = document.createElement("input");
      box.type = "checkbox";
      box.id = `ctl-${id}`;
      label.htmlFor = box.id;
      box.addEventListener("change", () => this.#edit(spec.path, box.checked));
      row.appendChild(box);
      c.checkbox = box;
    } else if (spec.type === "choice") {
      const sel = document.createElement("select");
      sel.id = `ctl-${id}`;
      label.htmlFor = sel.id;
      for (const ch of spec.choices) {
        const o = document.createElement("option");
        o.value = ch;
        o.textContent = ch.replace(/_/g, " ");
        sel.appendChild(o);
      }
      sel.addEventListener("change", () => this.#edit(spec.path, sel.value));
      row.appendChild(sel);
      c.select = sel;
    } else {
      if (spec.slider_min !== null && spec.slider_max !== null) {
        const slider = document.createElement("input");
        slider.type = "range";
        slider.id = `slider-${id}`;
        slider.min = "0";
        slider.max = String(STEPS);
        slider.step = "1";
        slider.setAttribute("aria-label", spec.label);
        slider.addEventListener("input", () => {
          const v = this.#fromPos(spec, Number(slider.value));
          this.#edit(spec.path, v, { from: "slider" });
        });
        row.appendChild(slider);
        c.slider = slider;
      }
      const num = document.createElement("input");
      num.type = "number";
      num.step = "any";
      num.id = `ctl-${id}`;
      label.htmlFor = num.id;
      num.addEventListener("change", () => {
        const text = num.value.trim();
        this.typed.set(spec.path, text);
        const x = Number(text);
        if (text === "" || !Number.isFinite(x)) {
          this.#showError(c, "Enter a number.");
          return;
        }
        const unit = this.state.unitOf(spec.path);
        this.#edit(spec.path, spec.type === "int" ? Math.round(x) : this.units.toSI(x, unit), { from: "number" });
      });
      row.appendChild(num);
      c.number = num;
      const unitEl = document.createElement("span");
      unitEl.className = "unit";
      row.appendChild(unitEl);
      c.unitEl = unitEl;
      if (spec.nullable) {
        const autoLabel = document.createElement("label");
        autoLabel.className = "auto";
        autoLabel.title = spec.null_meaning;
        const box = document.createElement("input");
        box.type = "checkbox";
        box.id = `auto-${id}`;
        box.addEventListener("change", () => {
          if (box.checked) this.#edit(spec.path, null);
          else this.#edit(spec.path, this.#fallback(spec));
        });
        autoLabel.append(box, " auto");
        row.appendChild(autoLabel);
        c.auto = box;
      }
    }
    const err = document.createElement("div");
    err.className = "error";
    err.id = `err-${id}`;
    err.setAttribute("role", "alert");
    err.hidden = true;
    wrap.appendChild(err);
    c.err = err;
    for (const el of [c.slider, c.number, c.checkbox, c.select]) {
      if (el) el.setAttribute("aria-describedby", err.id);
    }
    this.controls.set(spec.path, c);
    return wrap;
  }

  // Value taken when "auto" is switched off: the derived value the server reported, if any.
  #fallback(spec) {
    if (this.derived.has(spec.path)) return this.derived.get(spec.path);
    if (spec.slider_min !== null && spec.slider_max !== null) return (spec.slider_min + spec.slider_max) / 2;
    return spec.type === "int" ? Math.max(0, spec.minimum) : spec.minimum;
  }

  #edit(path, value, how = {}) {
    if (how.from !== "number") this.typed.delete(path);
    this.clearError(path);
    if (!this.state.set(path, value, { origin: how.from || "control" })) this.onUnchanged(path);
  }

  // Effective value of an "auto" parameter, as computed by the model (shown as placeholder).
  setDerived(path, value) {
    if (value === null || value === undefined) return;
    this.derived.set(path, value);
    const c = this.controls.get(path);
    if (c && c.number && this.state.get(path) === null) {
      set(c.number, "placeholder", `auto ${fmt(this.units.toDisplay(value, this.state.unitOf(path)), 4)}`);
    }
  }

  // Show the state's values (in the current units) in the controls; hide what the tool kind lacks.
  refresh(paths = null, how = {}) {
    const tool = this.state.params.tool?.kind;
    const show = (el, shown) => set(el, "hidden", !shown);
    for (const c of this.controls.values()) {
      show(c.wrap, !(tool && c.spec.tools && c.spec.tools.length && !c.spec.tools.includes(tool)));
    }
    for (const group of this.groupsEl.querySelectorAll("details.group")) {
      show(group, [...group.querySelectorAll(".param")].some((el) => !el.hidden));
    }
    // (each property written only where it changes, dom.js)
    for (const [path, c] of this.controls) {
      if (paths && !paths.includes(path)) continue;
      const spec = c.spec;
      const v = this.state.get(path);
      const tip = this.#tooltip(spec);
      set(c.label, "title", tip);
      set(c.info, "title", tip);
      set(c.tip, "textContent", tip);
      if (c.checkbox) { set(c.checkbox, "checked", Boolean(v)); continue; }
      if (c.select) { set(c.select, "value", v); continue; }
      const unit = this.state.unitOf(path);
      set(c.unitEl, "textContent", unitLabel(unit));
      const isAuto = v === null;
      if (c.auto) set(c.auto, "checked", isAuto);
      if (c.number) {
        set(c.number, "disabled", isAuto);
        set(c.number, "min", String(this.units.toDisplay(spec.minimum, unit)));
        set(c.number, "max", String(this.units.toDisplay(spec.maximum, unit)));
        if (how.from !== "number") {
          set(c.number, "value", isAuto || typeof v !== "number" ? (typeof v === "number" || isAuto ? "" : String(v))
            : fmt(this.units.toDisplay(v, unit), 5));
        }
        if (isAuto) {
          const d = this.derived.get(path);
          set(c.number, "placeholder", d === undefined ? "auto" : `auto ${fmt(this.units.toDisplay(d, unit), 4)}`);
        }
      }
      if (c.slider) {
        set(c.slider, "disabled", isAuto);
        if (how.from !== "slider" && typeof v === "number") set(c.slider, "value", String(this.#toPos(spec, v)));
        const shown = typeof v === "number" ? `${fmt(this.units.toDisplay(v, unit), 4)} ${unitLabel(unit)}` : "auto";
        const text = shown.trim();
        if (c.slider.getAttribute("aria-valuetext") !== text) c.slider.setAttribute("aria-valuetext", text);
      }
    }
  }

  #showError(c, text) {
    c.err.textContent = text;
    c.err.hidden = false;
    c.wrap.classList.add("invalid");
    this.invalid.add(c.spec.path);
    this.onValidity();
    const group = c.wrap.closest("details");
    if (group) group.open = true;
  }

  // (each write only where it changes something: every update cycle clears every control's error,
  // and a class or attribute set again to its value still makes the browser restyle the control)
  clearError(path) {
    const c = this.controls.get(path);
    if (!c) return;
    if (!c.err.hidden) c.err.hidden = true;
    if (c.err.textContent) c.err.textContent = "";
    if (c.wrap.classList.contains("invalid")) c.wrap.classList.remove("invalid");
    if (this.invalid.delete(path)) this.onValidity();
  }

  clearErrors() {
    for (const path of this.controls.keys()) this.clearError(path);
  }

  // Put each 422 detail next to its control; returns the ones that belong to no control. The message
  // names the value as the user gave it (what they typed, or the value in the units on screen) and the
  // allowed range in those units, not the SI value the server saw.
  showErrors(detail) {
    const rest = [];
    for (const item of detail) {
      const c = this.controls.get(item.field);
      if (!c) { rest.push(item); continue; }
      const unit = unitLabel(this.state.unitOf(item.field));
      const typed = this.typed.get(item.field);
      let given;
      if (typed !== undefined && typed !== "" && c.number && typeof item.value === "number") given = `${typed} ${unit}`.trim();
      else if (typeof item.value === "number") {
        given = `${fmt(this.units.toDisplay(item.value, this.state.unitOf(item.field)), 5)} ${unit}`.trim();
      } else given = JSON.stringify(item.value);
      const range = this.rangeText(c.spec);
      const msg = item.msg.replace(new RegExp(`^${item.field.replace(".", "\\.")}: `), "");
      if (/outside the allowed range/.test(msg)) this.#showError(c, `${given} is outside the allowed range ${range}.`);
      else this.#showError(c, `${msg.replace(/,?\s*got .*$/, "").replace(/^got [^,]*,\s*/, "")} (you gave ${given}; allowed: ${range})`);
    }
    return rest;
  }
}
