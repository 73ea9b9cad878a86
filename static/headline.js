// The headline above the plots: the steady torques of the current setting (POST /api/torques) and
// the table of the three methods with their errors.

import { update } from "./dom.js";
import { fmt, percent } from "./format.js";

const el = (id) => document.getElementById(id);

// The torque that drives the pad, by tool kind (from /api/torques: drive_torque).
export const DRIVE = {
  roller_torque: { name: "Roller torque", symbol: "M<sub>r</sub>",
    tip: "Steady roller torque M_r = r F_r by the exact integral, eqs. (11), (12)" },
  platen_torque: { name: "Platen torque", symbol: "M<sub>p</sub>",
    tip: "Torque the platen drive supplies about the platen center: e F − M_s (rotary tool)" },
  orbital_drive_torque: { name: "Orbit drive torque", symbol: "M<sub>o</sub>",
    tip: "Torque the orbit crank supplies: e_o F (orbital tool)" },
};

const METHODS = [["exact", "exact (eq. 5, 11)"], ["linear", "linear (eq. 7)"], ["fast_pad", "fast pad (eqs. 10, 14)"]];

const write = (node, text) => update(node, "textContent", text);

// A readout shows the number; its SI value stays in data-si (read by the tests).
function setReadout(id, value) {
  const node = el(id);
  write(node, fmt(value, 4));
  const si = value === null || value === undefined ? "" : String(value);
  update(node.dataset, "si", si);
}

// The methods table's body: one row per method, built once, its cells rewritten where they differ.
function methodRows(body) {
  if (body.rows.length !== METHODS.length || METHODS.some(([m], i) => body.rows[i].dataset.method !== m)) {
    body.replaceChildren(...METHODS.map(([m]) => {
      const tr = document.createElement("tr");
      tr.dataset.method = m;
      for (let k = 0; k < 5; k++) tr.appendChild(document.createElement("td"));
      return tr;
    }));
  }
  return [...body.rows];
}

// Show an answer of /api/torques in the headline.
export function renderHeadline(t) {
  const ex = t.methods.exact;
  const drive = DRIVE[t.drive_torque];
  setReadout("readout-spindle", ex.spindle_torque);
  setReadout("readout-drive", ex[t.drive_torque]);
  if (el("readout-drive").dataset.kind !== t.drive_torque) {
    el("readout-drive").dataset.kind = t.drive_torque;
    el("readout-drive-label").innerHTML = `${drive.name} ${drive.symbol}`;
    el("readout-drive-card").title = drive.tip;
    el("readout-ratio-label").innerHTML = `Ratio M<sub>s</sub>/${drive.symbol}`;
    document.querySelector("#methods-table .drive-head").innerHTML = `${drive.symbol} [N·m]`;
    document.querySelector("#methods-table .drive-head-err").innerHTML = `error ${drive.symbol}`;
  }
  setReadout("readout-mu", t.friction_coefficient);
  setReadout("readout-ratio", t.torque_ratio);
  const rows = methodRows(el("methods-table").querySelector("tbody"));
  METHODS.forEach(([m, name], i) => {
    const r = t.methods[m];
    const e = m === "exact" ? {} : t.errors[m];
    [name, r ? fmt(r.spindle_torque, 5) : "–", r ? fmt(r[t.drive_torque], 5) : "–",
     m === "exact" ? "" : percent(e.spindle_torque), m === "exact" ? "" : percent(e[t.drive_torque])]
      .forEach((text, k) => write(rows[i].cells[k], text));
  });
}

// With the STI pattern switched on the steady torques above hold only after planarization: say where the
// run starts (t = 0 of POST /api/simulate, pattern term included, eq. 34) and which plot shows it.
export function renderStartTorques(sim, patternOn) {
  const note = el("headline-start");
  if (!note) return;
  const s = sim && !sim.skipped ? sim.series : null;
  const start = (name) => (s && s[name] && s[`${name}_pattern`] ? s[name][0] : null);
  const ms = start("spindle_torque"), mr = start("roller_torque");
  const hide = !patternOn || ms === null;
  update(note, "hidden", hide);
  if (hide) { write(note, ""); return; }
  write(note, `With the STI pattern the torques start at M_s = ${fmt(ms, 4)} N·m and M_r = ${fmt(mr, 4)} N·m `
    + "(t = 0, in the torque-over-time plot) and fall to the steady values above once the wafer is planarized.");
}
