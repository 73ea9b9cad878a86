// Drawing an analysis of the monitor (POST /api/monitor/analyze): the raw torques, the c0 estimate
// with its band, the detector statistics and the roller-torque spectrum, with the events marked on
// the time axis; the tables of events and of the steady fit.

import { esc, fmt } from "./format.js";
import { FONT_FAMILY, PALETTE as C } from "./palette.js";

const el = (id) => document.getElementById(id);

const KIND_LABEL = {
  friction_step: "friction step", conditioner_fault: "conditioner fault", sti_endpoint: "STI endpoint",
};
const KIND_COLOR = { friction_step: C.frictionStep, conditioner_fault: C.conditionerFault, sti_endpoint: C.stiEndpoint };

export function renderAnalysis(d) {
  renderEvents(d);
  renderFit(d);
  const font = { family: FONT_FAMILY, size: 12 };
  const base = (title, extra = {}) => ({
    margin: { l: 62, r: 16, t: 34, b: 44 }, font, paper_bgcolor: "#fff", plot_bgcolor: "#fff",
    title: { text: title, font: { size: 13 }, x: 0.01, xanchor: "left" },
    legend: { orientation: "h", x: 0, y: -0.2, font: { size: 11 } }, hovermode: "x unified", ...extra,
  });
  const ax = (title, extra = {}) => ({ title: { text: title, standoff: 4 }, gridcolor: C.grid, zeroline: false, automargin: true, ...extra });
  const shapes = eventShapes(d);
  const cfg = { responsive: true, displaylogo: false, showSendToCloud: false,
    modeBarButtonsToRemove: ["lasso2d", "select2d", "sendChartToCloud"] };
  const t = d.t;

  // raw torques
  const torques = [{ x: t, y: d.roller.torque, name: "roller M_r", type: "scatter", mode: "lines", line: { color: C.roller, width: 1 } },
    { x: t, y: d.roller.model, name: "model (causal estimates)", type: "scatter", mode: "lines", line: { color: C.ink, width: 1, dash: "dot" } }];
  if (d.spindle) {
    torques.push({ x: t, y: d.spindle.torque, name: "spindle M_s", type: "scatter", mode: "lines", line: { color: C.spindle, width: 1 }, yaxis: "y2" });
  }
  Plotly.react("mon-plot-torques", torques, base("Measured torques", {
    xaxis: ax("time [s]", { anchor: d.spindle ? "y2" : "y" }),
    yaxis: ax("roller torque [N·m]", d.spindle ? { domain: [0.42, 1] } : {}),
    yaxis2: ax("spindle [N·m]", { domain: [0, 0.32] }), shapes,
  }), cfg);

  // estimate with band
  const est = [
    { x: t, y: d.roller.c0_upper, type: "scatter", mode: "lines", line: { width: 0 }, hoverinfo: "skip", showlegend: false },
    { x: t, y: d.roller.c0_lower, type: "scatter", mode: "lines", line: { width: 0 }, fill: "tonexty", fillcolor: C.estimateBand,
      name: `${Math.round(d.confidence * 100)} % band`, hoverinfo: "skip" },
    { x: t, y: d.roller.c0, name: "c0 (roller)", type: "scatter", mode: "lines", line: { color: C.roller, width: 1.6 } },
  ];
  if (d.spindle) est.push({ x: t, y: d.spindle.c0, name: "c0 (spindle)", type: "scatter", mode: "lines", line: { color: C.spindle, width: 1 }, opacity: 0.7 });
  if (d.truth) est.push({ x: t, y: d.truth.c0, name: "truth λ_p^(n−1) μ_C/θ", type: "scatter", mode: "lines", line: { color: C.ink, width: 1.2, dash: "dash" } });
  const lo = Math.min(...d.roller.c0.filter(Number.isFinite)), hi = Math.max(...d.roller.c0.filter(Number.isFinite));
  const pad = Math.max(0.01, 0.15 * (hi - lo));
  Plotly.react("mon-plot-estimate", est, base("Friction estimate c0 ≈ μ_C/θ (RLS with forgetting)", {
    xaxis: ax("time [s]"), yaxis: ax("c0 [-]", { range: [lo - pad, hi + pad] }), shapes,
  }), cfg);

  // detector statistics
  const s = d.statistics;
  const stats = [
    { x: t, y: s.step_llr.map((v) => (v > 0 ? v : null)), name: "friction step: LLR", type: "scatter", mode: "lines", line: { color: KIND_COLOR.friction_step, width: 1 } },
    { x: [t[0], t[t.length - 1]], y: [s.step_threshold, s.step_threshold], name: "threshold", type: "scatter", mode: "lines", line: { color: KIND_COLOR.friction_step, dash: "dot", width: 1 } },
    { x: t, y: s.periodic_amplitude, name: "periodic amplitude at h/T_c", type: "scatter", mode: "lines", line: { color: KIND_COLOR.conditioner_fault, width: 1.2 }, yaxis: "y2" },
    { x: t, y: s.periodic_reference.map((v) => (v === null ? null : v * s.fault_ratio)), name: "fault level", type: "scatter", mode: "lines", line: { color: KIND_COLOR.conditioner_fault, width: 1, dash: "dot" }, yaxis: "y2" },
    { x: t, y: s.endpoint_rate, name: "c0 relative rate", type: "scatter", mode: "lines", line: { color: KIND_COLOR.sti_endpoint, width: 1 }, yaxis: "y3" },
  ];
  // three stacked axes whose tick labels change width with their ranges: margins set, not automatic
  // (plotly's automatic margins there redraw the plot several times over, about 300 ms)
  const fixed = { automargin: false };
  Plotly.react("mon-plot-stats", stats, base("Detector statistics", {
    margin: { l: 70, r: 16, t: 34, b: 44 },
    xaxis: ax("time [s]", { anchor: "y3", ...fixed }),
    yaxis: ax("LLR", { type: "log", domain: [0.7, 1], dtick: 1, ...fixed }), // a label a decade
    yaxis2: ax("c_d [-]", { domain: [0.36, 0.64], rangemode: "tozero", ...fixed }),
    yaxis3: ax("rate [1/s]", { domain: [0, 0.3], ...fixed }), shapes,
  }), cfg);

  // spectrum
  const sp = d.spectrum;
  const spec = [{ x: sp.frequency, y: sp.psd, name: "whole run", type: "scatter", mode: "lines", line: { color: C.roller, width: 1.4 } }];
  if (sp.psd_before) spec.push({ x: sp.frequency, y: sp.psd_before, name: "before the fault", type: "scatter", mode: "lines", line: { color: C.linear, width: 1 } });
  if (sp.psd_after) spec.push({ x: sp.frequency, y: sp.psd_after, name: "after the fault", type: "scatter", mode: "lines", line: { color: C.conditionerFault, width: 1 } });
  const harm = sp.harmonics.map((f, i) => ({ type: "line", xref: "x", yref: "paper", x0: f, x1: f, y0: 0, y1: 1,
    line: { color: i === 0 ? C.ink : C.faint, width: 1, dash: "dot" } }));
  Plotly.react("mon-plot-spectrum", spec, base(`Roller-torque spectrum (harmonics of 1/T_c, T_c = ${fmt(d.sweep_period)} s)`, {
    xaxis: ax("frequency [Hz]"), yaxis: ax("PSD [(N·m)²/Hz]", { type: "log" }), shapes: harm, hovermode: "closest",
  }), cfg);
  // the mode bars are pointer tools: out of the tab order (the tables and the exports are the keyboard's way)
  for (const b of el("monitor-view")?.querySelectorAll(".modebar-btn") ?? []) b.tabIndex = -1;
}

function eventShapes(d) {
  const shapes = [];
  for (const e of d.events) {
    const color = KIND_COLOR[e.kind];
    shapes.push({ type: "line", xref: "x", yref: "paper", x0: e.time_s, x1: e.time_s, y0: 0, y1: 1, line: { color, width: 2 } });
    shapes.push({ type: "line", xref: "x", yref: "paper", x0: e.onset_s, x1: e.onset_s, y0: 0, y1: 1, line: { color, width: 1, dash: "dash" } });
  }
  for (const e of d.true_events || []) {
    shapes.push({ type: "line", xref: "x", yref: "paper", x0: e.time_s, x1: e.time_s, y0: 0.92, y1: 1, line: { color: C.ink, width: 3 } });
  }
  return shapes;
}

function renderEvents(d) {
  const body = el("mon-events").querySelector("tbody");
  body.innerHTML = "";
  const truth = (d.true_events || []).slice();
  for (const e of d.events) {
    const match = truth.findIndex((x) => x.kind === e.kind);
    const tr = truth[match];
    if (match >= 0) truth.splice(match, 1);
    const row = document.createElement("tr");
    row.dataset.kind = e.kind;
    const detail = e.detail ? e.detail.replace("_", " ") : e.kind === "friction_step" ? stepSize(d, e) : "";
    row.innerHTML = `<td class="event-kind">${esc(KIND_LABEL[e.kind] || e.kind)}</td><td>${fmt(e.time_s, 5)}</td>`
      + `<td>${fmt(e.onset_s, 5)}</td><td>${esc(detail)}</td><td>${tr ? fmt(tr.time_s, 5) : ""}</td>`;
    row.querySelector(".event-kind").style.borderLeftColor = KIND_COLOR[e.kind] || "";
    body.appendChild(row);
  }
  for (const tr of truth) {
    const row = document.createElement("tr");
    row.dataset.kind = "missed";
    row.innerHTML = `<td>${esc(KIND_LABEL[tr.kind] || tr.kind)} (not detected)</td><td>–</td><td>–</td><td>${esc(tr.detail || "")}</td><td>${fmt(tr.time_s, 5)}</td>`;
    body.appendChild(row);
  }
  if (!d.events.length && !truth.length) body.innerHTML = "<tr><td colspan=5>no events</td></tr>";
}

// A friction step as Δc0 and as the roller-torque step it makes [N·m]: M_r is proportional to c0 in
// the roller-torque model (F_r ≈ p c0 E_r, eq. 13), so ΔM_r ≈ Δc0 · M_r/c0 at the alarm.
function stepSize(d, e) {
  let i = d.t.findIndex((t) => t >= e.time_s);
  if (i < 0) i = d.t.length - 1;
  const c0 = d.roller.c0[i], model = d.roller.model[i];
  const dm = Number.isFinite(c0) && c0 !== 0 && Number.isFinite(model) ? e.value * model / c0 : null;
  return `Δc0 ${fmt(e.value, 3)}` + (dm === null ? "" : ` (ΔM_r ≈ ${fmt(dm, 3)} N·m)`);
}

function renderFit(d) {
  const body = el("mon-fit").querySelector("tbody");
  const note = el("mon-fit-note");
  body.innerHTML = "";
  const sf = d.steady_fit;
  if (!sf || !sf.fit) {
    note.textContent = (sf && sf.reason ? `${sf.reason} ` : "") + "The steady fit needs recipe steps: a log whose "
      + "pressure or speed changes between settings held long enough to be steady (an uploaded CSV with a step "
      + "column); a synthetic run at one setting has nothing to fit.";
    return;
  }
  const f = sf.fit;
  for (const k of Object.keys(f.estimates)) {
    const ci = f.ci[k];
    const row = document.createElement("tr");
    row.innerHTML = `<td>${esc(k)}</td><td>${fmt(f.estimates[k])}</td><td>${ci ? `${fmt(ci[0])} … ${fmt(ci[1])}` : "held (not identifiable)"}</td>`;
    body.appendChild(row);
  }
  note.textContent = f.warnings.join(" · ");
}
