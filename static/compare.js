// Compare settings side by side: the current setting pinned as named snapshots (A, B, … up to 4).
//
// Every plot overlays the snapshots (one colour each, dashed lines; contour lines over the maps;
// the operating point on the E maps), the headline gets a table with each number per snapshot and
// its difference from the current setting, and the snapshots live in the URL (`snap=`, only what
// differs from the defaults), so a shared link reproduces the comparison. The snapshot answers are
// fetched with the plots' own requests (sources.js), one cache per snapshot.
//
// save() / load() give and take the comparison as a plain object (for saved studies).

import { saveBlob } from "./api.js";
import { SourceCache } from "./cache.js";
import { update } from "./dom.js";
import { DRIVE } from "./headline.js";
import { fmt } from "./format.js";
import { ALWAYS, sourcesOf } from "./sources.js";
import { decodeValue, encodeValue } from "./state.js";

export const MAX_SNAPSHOTS = 4;
// one colour per snapshot slot, apart from the plots' own colours
export const SNAPSHOT_COLORS = ["#7b2cbf", "#2a7f3f", "#b5179e", "#8d6e00"];
const NAMES = "ABCD";

// ----------------------------------------------------------------- URL encoding (pure)
// A snapshot in the URL: `<name>*<path>*<value>*<path>*<value>…` with only the parameters and
// time-series options ("sim.<key>") that differ from the defaults: "*" is the one character a URL
// query carries unescaped that no path or value contains (nor a name: cleanName() replaces it).
// Values as in the state's own query (encodeValue of state.js: 12 significant digits, null as "auto").

// A snapshot name as kept: trimmed, at most 24 characters, no "*".
export function cleanName(name) { return String(name).replace(/\*/g, "·").trim().slice(0, 24); }

// `snap` {name, params, sim}; `state` gives the registry specs and the defaults.
export function encodeSnapshot(snap, state) {
  const parts = [cleanName(snap.name)];
  for (const [path, spec] of state.specs) {
    const v = snap.params[spec.group]?.[spec.key];
    if (v !== undefined && v !== state.defaults[spec.group][spec.key]) parts.push(path, encodeValue(v));
  }
  for (const [k, d] of Object.entries(state.simDefaults)) {
    if (snap.sim && snap.sim[k] !== undefined && snap.sim[k] !== d) parts.push(`sim.${k}`, encodeValue(snap.sim[k]));
  }
  return parts.join("*");
}

// The snapshot of encodeSnapshot's text: {name, params (complete, SI), sim}; unknown entries are
// left out, and a text without a name gives null.
export function decodeSnapshot(text, state) {
  const [head, ...rest] = String(text).split("*");
  const name = cleanName(head);
  if (!name) return null;
  const params = JSON.parse(JSON.stringify(state.defaults));
  const sim = { ...state.simDefaults };
  for (let i = 0; i + 1 < rest.length; i += 2) {
    const key = rest[i], raw = rest[i + 1];
    if (key.startsWith("sim.") && key.slice(4) in sim) {
      const k = key.slice(4);
      sim[k] = typeof state.simDefaults[k] === "number" && Number.isFinite(Number(raw)) ? Number(raw) : raw;
      continue;
    }
    const spec = state.specs.get(key);
    if (spec) params[spec.group][spec.key] = decodeValue(raw, spec);
  }
  return { name, params, sim };
}

// The parameters in which two settings differ: [path].
export function differingPaths(a, b, state) {
  return [...state.specs.values()].filter((s) => a.params[s.group][s.key] !== b.params[s.group][s.key])
    .map((s) => s.path);
}

// ----------------------------------------------------------------- overlays (pure)
// A state-like view of a snapshot for the plots' render functions (they read ctx.state.get()).
function snapshotState(snap) {
  return { params: snap.params, sim: snap.sim, get: (path) => { const [g, k] = path.split("."); return snap.params[g][k]; } };
}

// The snapshot's version of a plot's traces: its main curves dashed in the snapshot's colour, its
// maps as contour lines; helper lines, arrows and legend-only traces are left out.
export function overlayTraces(traces, label, color) {
  const out = [];
  for (const t of traces) {
    if (t.hoverinfo === "skip" || (Array.isArray(t.x) && t.x.length === 1 && t.x[0] === null)) continue;
    if (t.type === "heatmap") {
      out.push({ type: "contour", x: t.x, y: t.y, z: t.z, xaxis: t.xaxis, yaxis: t.yaxis, ncontours: 6,
        contours: { coloring: "none", showlabels: false }, line: { color, width: 1.4, dash: "dash" },
        showscale: false, name: label, hoverinfo: "skip" });
      continue;
    }
    const width = t.line?.width ?? 2;
    if (t.type !== "scatter" || !String(t.mode || "lines").includes("lines") || width < 1.5) continue;
    out.push({ type: "scatter", mode: "lines", x: t.x, y: t.y, xaxis: t.xaxis, yaxis: t.yaxis,
      name: `${label}: ${t.name || ""}`.replace(/: $/, ""),
      line: { color, width: 1.6, dash: "dash" },
      hovertemplate: `${label}: ${t.name || ""} %{y:.4g}<extra></extra>` });
  }
  return out;
}

// ----------------------------------------------------------------- the view
const HEADLINE = [
  ["spindle", "M_s", (t) => t.methods.exact.spindle_torque, "N·m"],
  ["drive", "drive", (t) => t.methods.exact[t.drive_torque], "N·m"],
  ["mu", "F/(pπR²)", (t) => t.friction_coefficient, ""],
  ["ratio", "ratio", (t) => t.torque_ratio, ""],
];

// Difference of a snapshot's number from the current one: "+0.52 (+9.2 %)".
export function difference(value, current) {
  if (!Number.isFinite(value) || !Number.isFinite(current)) return "";
  let d = value - current;
  if (Math.abs(d) <= 1e-12 * Math.max(Math.abs(value), Math.abs(current))) d = 0; // rounding noise
  const pct = current !== 0 ? ` (${d >= 0 ? "+" : ""}${fmt((100 * d) / Math.abs(current), 3)} %)` : "";
  return `${d >= 0 ? "+" : ""}${fmt(d, 3)}${pct}`;
}

export class Compare {
  constructor(explorer) {
    this.explorer = explorer;
    this.state = explorer.state;
    this.snapshots = []; // {name, params, sim, color, cache}
    this.listeners = new Set();
    const q = new URLSearchParams(window.location.search);
    for (const text of q.getAll("snap").slice(0, MAX_SNAPSHOTS)) {
      const s = decodeSnapshot(text, this.state);
      if (s && !this.snapshots.some((x) => x.name === s.name)) this.#add(s);
    }
    explorer.addQueryPart(() => this.query());
    explorer.setOverlay({ key: (def) => this.#overlayKey(def), traces: (def, ctx) => this.#overlay(def, ctx) });
    explorer.addPart({ update: ({ state, all }) => this.#fetch(all) });
    explorer.onUpdated(() => this.renderTable());
  }

  // `listener()` after every change of the snapshots (pin, rename, remove, load).
  onChange(listener) { this.listeners.add(listener); }

  query() {
    const q = new URLSearchParams();
    for (const s of this.snapshots) q.append("snap", encodeSnapshot(s, this.state));
    return q.toString();
  }

  // The comparison as a plain object (what a saved study keeps), and back.
  save() { return { snapshots: this.snapshots.map((s) => ({ name: s.name, params: s.params, sim: s.sim })) }; }

  load(doc) {
    this.snapshots = [];
    for (const s of (doc?.snapshots || []).slice(0, MAX_SNAPSHOTS)) {
      const text = encodeSnapshot({ name: String(s.name), params: s.params, sim: s.sim || {} }, this.state);
      const snap = decodeSnapshot(text, this.state); // only what the registry knows, complete
      if (snap) this.#add(snap);
    }
    this.#changed();
  }

  // Pin the current setting; returns the snapshot (null when MAX_SNAPSHOTS are pinned).
  pin(name) {
    if (this.snapshots.length >= MAX_SNAPSHOTS) return null;
    const free = [...NAMES].find((n) => !this.snapshots.some((s) => s.name === n)) || `S${this.snapshots.length + 1}`;
    const { params, sim } = this.state.snapshot();
    const snap = this.#add({ name: cleanName(name || free) || free, params, sim });
    this.#changed();
    return snap;
  }

  rename(index, name) {
    const s = this.snapshots[index];
    const clean = cleanName(name);
    if (!s || !clean || this.snapshots.some((x, i) => i !== index && x.name === clean)) return false;
    s.name = clean;
    this.#changed();
    return true;
  }

  remove(index) {
    this.snapshots.splice(index, 1);
    this.snapshots.forEach((s, i) => { s.color = SNAPSHOT_COLORS[i]; });
    this.#changed();
  }

  // Set the sliders to a snapshot.
  restore(index) {
    const s = this.snapshots[index];
    if (s) this.state.restore(s, { origin: "snapshot" });
  }

  #add(s) {
    const snap = { ...s, color: SNAPSHOT_COLORS[this.snapshots.length], cache: new SourceCache() };
    this.snapshots.push(snap);
    return snap;
  }

  #changed() {
    this.explorer.syncUrl();
    this.renderBar();
    this.renderTable();
    this.#fetch(false);
    this.explorer.redraw();
    for (const listener of this.listeners) listener();
  }

  // The answers every snapshot needs for the plots shown (and the headline); the plots are drawn
  // again as they come in.
  async #fetch(all) {
    if (!this.snapshots.length) return;
    const plots = this.explorer.cards.due(all);
    const jobs = [];
    for (const snap of this.snapshots) {
      for (const src of sourcesOf(plots)) {
        jobs.push(snap.cache.fetch(src, snap).then(() => {
          if (src === ALWAYS) this.renderTable();
          this.explorer.redraw();
        }).catch((err) => console.warn(`snapshot ${snap.name}: ${err.message}`)));
      }
    }
    await Promise.all(jobs);
  }

  #overlayKey(def) {
    return this.snapshots.map((s) => `${s.name}:${s.color}:${def.sources.map((src) => s.cache.key(src) || "").join("/")}`)
      .join("|");
  }

  #overlay(def, ctx) {
    const out = [];
    for (const snap of this.snapshots) {
      if (!def.sources.every((src) => snap.cache.isCurrent(src, snap))) continue;
      const data = Object.fromEntries(def.sources.map((src) => [src, snap.cache.data(src)]));
      if (Object.values(data).some((d) => d.skipped)) continue;
      if (def.id === "e-maps") { out.push(...this.#operatingPoints(data.torques, snap, ctx)); continue; }
      try {
        const { traces } = def.render(data, { ...ctx, state: snapshotState(snap) });
        const shown = overlayTraces(traces, snap.name, snap.color);
        shown.forEach((t, i) => { t.legendgroup = `snap-${snap.name}`; t.showlegend = i === 0; });
        out.push(...shown);
      } catch (err) {
        console.warn(`snapshot ${snap.name} on ${def.id}: ${err.message}`);
      }
    }
    return out;
  }

  // On the E maps a snapshot is its operating point on both maps.
  #operatingPoints(tq, snap, ctx) {
    const x = ctx.conv(tq.sliding_speed, ctx.unit("process.pad_speed"));
    const y = ctx.conv(Math.abs(tq.relative_spin), ctx.unit("process.carrier_speed"));
    return [["x", "y"], ["x2", "y2"]].map(([xa, ya], i) => ({
      type: "scatter", mode: "markers+text", x: [x], y: [y], xaxis: xa, yaxis: ya, text: [snap.name],
      textposition: "top center", textfont: { color: snap.color }, name: `${snap.name}: operating point`,
      marker: { symbol: "x-thin-open", size: 12, line: { width: 2.5, color: snap.color }, color: snap.color },
      legendgroup: `snap-${snap.name}`, showlegend: i === 0,
      hovertemplate: `${snap.name}: %{x:.4g}, %{y:.4g}<extra></extra>`,
    }));
  }

  // ----------------------------------------------------------------- the bar and the table
  mount() {
    const headline = document.getElementById("headline");
    const box = document.createElement("section");
    box.className = "compare";
    box.id = "compare";
    box.setAttribute("aria-label", "Compare settings");
    box.innerHTML = `<div class="compare-bar">
        <button type="button" id="pin-button" title="Keep the current setting as a snapshot: every plot and the headline then compare with it">Pin setting</button>
        <span class="compare-chips" id="compare-chips"></span>
        <button type="button" id="compare-csv" title="Download the settings and numbers of the comparison as CSV" hidden>CSV</button>
      </div>
      <table class="compare-table" id="compare-table" aria-label="Headline numbers per snapshot" hidden></table>`;
    headline.after(box);
    this.box = box;
    box.querySelector("#pin-button").addEventListener("click", () => this.pin());
    box.querySelector("#compare-csv").addEventListener("click", () => this.exportCsv());
    this.renderBar();
    this.renderTable();
  }

  renderBar() {
    if (!this.box) return;
    const chips = this.box.querySelector("#compare-chips");
    chips.innerHTML = "";
    this.snapshots.forEach((s, i) => {
      const chip = document.createElement("span");
      chip.className = "compare-chip";
      chip.dataset.snapshot = s.name;
      chip.style.borderColor = s.color;
      const swatch = document.createElement("span");
      swatch.className = "swatch";
      swatch.style.background = s.color;
      const name = document.createElement("input");
      name.type = "text";
      name.value = s.name;
      name.maxLength = 24;
      name.size = Math.max(2, s.name.length);
      name.setAttribute("aria-label", `Name of snapshot ${s.name}`);
      name.title = `Rename; differs from the defaults in: ${this.#summary(s)}`;
      name.addEventListener("change", () => { if (!this.rename(i, name.value)) name.value = s.name; });
      const load = document.createElement("button");
      load.type = "button";
      load.textContent = "↺";
      load.title = `Set the sliders to ${s.name}`;
      load.addEventListener("click", () => this.restore(i));
      const drop = document.createElement("button");
      drop.type = "button";
      drop.textContent = "×";
      drop.className = "remove";
      drop.title = `Remove ${s.name}`;
      drop.setAttribute("aria-label", `Remove snapshot ${s.name}`);
      drop.addEventListener("click", () => this.remove(i));
      chip.append(swatch, name, load, drop);
      chips.appendChild(chip);
    });
    this.box.querySelector("#pin-button").disabled = this.snapshots.length >= MAX_SNAPSHOTS;
    this.box.querySelector("#compare-csv").hidden = !this.snapshots.length;
  }

  #summary(s) {
    const paths = differingPaths(s, { params: this.state.defaults }, this.state);
    return paths.length ? paths.map((p) => this.state.specs.get(p).symbol || p).join(", ") : "nothing (the defaults)";
  }

  // Each headline number per snapshot, with its difference from the current setting. The table is
  // built anew when its rows or columns change; at a slider step only the numbers are rewritten.
  renderTable() {
    const table = this.box?.querySelector("#compare-table");
    if (!table) return;
    const current = this.explorer.cache.data(ALWAYS);
    const hide = !this.snapshots.length || !current;
    update(table, "hidden", hide);
    if (hide) return;
    const drive = DRIVE[current.drive_torque];
    const rows = [["current", "", current, null], ...this.snapshots.map((s) =>
      [s.name, s.color, s.cache.isCurrent(ALWAYS, s) ? s.cache.data(ALWAYS) : null, s.name])];
    const known = (t) => Boolean(t && !t.skipped);
    const shape = JSON.stringify([drive.symbol, rows.map(([label, color, t]) => [label, color, known(t)])]);
    if (table.dataset.shape !== shape) {
      table.dataset.shape = shape;
      this.#buildTable(table, drive, rows, known);
    }
    const body = table.tBodies[0];
    const write = (span, text) => update(span, "textContent", text);
    rows.forEach(([, , t, snapName], i) => {
      if (!known(t)) return;
      HEADLINE.forEach(([key, , get], k) => {
        const td = body.rows[i].cells[k + 1];
        const v = t.drive_torque === current.drive_torque || key !== "drive" ? get(t) : null;
        const si = v === null || v === undefined ? "" : String(v);
        if (td.dataset.si !== si) td.dataset.si = si;
        write(td.querySelector(".value"), fmt(v, 4));
        if (snapName) write(td.querySelector(".diff"), difference(v, get(current)));
      });
    });
  }

  #buildTable(table, drive, rows, known) {
    const heads = ["", `M<sub>s</sub> [N·m]`, `${drive.symbol} [N·m]`, "F/(pπR²)", `M<sub>s</sub>/${drive.symbol}`];
    table.innerHTML = `<thead><tr>${heads.map((h) => `<th>${h}</th>`).join("")}</tr></thead><tbody></tbody>`;
    const body = table.querySelector("tbody");
    for (const [label, color, t, snapName] of rows) {
      const tr = document.createElement("tr");
      if (snapName) tr.dataset.snapshot = snapName;
      const th = document.createElement("th");
      th.textContent = label;
      if (color) th.style.color = color;
      tr.appendChild(th);
      for (const [key] of HEADLINE) {
        const td = document.createElement("td");
        td.dataset.quantity = key;
        if (!known(t)) { td.textContent = "…"; tr.appendChild(td); continue; }
        const value = document.createElement("span");
        value.className = "value";
        td.appendChild(value);
        if (snapName) {
          const diff = document.createElement("span");
          diff.className = "diff";
          td.append(" ", diff);
        }
        tr.appendChild(td);
      }
      body.appendChild(tr);
    }
  }

  // The comparison as CSV: every parameter and option (SI) and the headline numbers, for the
  // current setting and each snapshot, with each snapshot's difference from the current one.
  exportCsv() {
    const cur = { name: "current", ...this.state.snapshot() };
    const all = [cur, ...this.snapshots];
    const snaps = this.snapshots;
    const q = (x) => (/[",\n]/.test(String(x)) ? `"${String(x).replace(/"/g, '""')}"` : String(x));
    const header = ["quantity", "unit", ...all.map((s) => s.name), ...snaps.flatMap((s) => [`${s.name} - current`, `${s.name} - current [%]`])];
    const lines = [header.map(q).join(",")];
    const numRow = (name, unit, values) => {
      const base = values[0];
      const diffs = snaps.flatMap((_, i) => {
        const v = values[i + 1];
        if (typeof v !== "number" || typeof base !== "number") return ["", ""];
        return [v - base, base !== 0 ? (100 * (v - base)) / Math.abs(base) : ""];
      });
      lines.push([name, unit, ...values.map((v) => (v === null ? "auto" : v)), ...diffs].map(q).join(","));
    };
    for (const [path, spec] of this.state.specs) numRow(path, spec.unit, all.map((s) => s.params[spec.group][spec.key]));
    for (const k of Object.keys(this.state.simDefaults)) numRow(`sim.${k}`, k === "duration" ? "s" : "", all.map((s) => s.sim[k]));
    const torques = [this.explorer.cache.data(ALWAYS), ...snaps.map((s) => s.cache.data(ALWAYS))];
    for (const [key, label, get, unit] of HEADLINE) {
      numRow(key === "drive" ? `${torques[0]?.drive_torque ?? "drive_torque"}` : label, unit,
        torques.map((t) => (t && !t.skipped ? get(t) : "")));
    }
    saveBlob(new Blob([lines.join("\n") + "\n"], { type: "text/csv" }), "comparison.csv");
  }
}
