// The explorer's plots: what each shows, where its data comes from, how it is drawn.
//
// Every plot names its data sources (API endpoints, see SOURCES in sources.js), a render
// function (plotly traces and layout from the responses), the source its CSV export comes
// from, and two or three sentences saying what it shows and why.

import { fmt } from "./format.js";
import { FONT_FAMILY, PALETTE as C } from "./palette.js";
import { moveMarksInPlace } from "./inplace.js";
import { GROW, moveInPlace } from "./redraw.js";
import { unitLabel } from "./units.js";

function axisTitle(name, unit) {
  const u = unitLabel(unit);
  return u ? `${name} [${u}]` : name;
}

function baseLayout(ctx, extra = {}) {
  return {
    margin: { l: 62, r: 18, t: 28, b: 46 },
    font: { family: FONT_FAMILY, size: ctx.fontSize },
    paper_bgcolor: "#fff", plot_bgcolor: "#fff",
    legend: { orientation: "h", x: 0, y: 1.0, yanchor: "bottom", font: { size: ctx.fontSize - 1 } },
    hovermode: "closest",
    uirevision: ctx.units,
    ...extra,
  };
}

function axis(title, extra = {}) {
  return { title: { text: title, standoff: 6 }, gridcolor: C.grid, zeroline: false, automargin: true, ...extra };
}

// ---------------------------------------------------------------- torques over time
function message(ctx, text) {
  return { traces: [], layout: baseLayout(ctx, { xaxis: { visible: false }, yaxis: { visible: false },
    annotations: [{ text, showarrow: false, xref: "paper", yref: "paper", x: 0.5, y: 0.5 }] }) };
}

function renderTorqueTime(data, ctx) {
  const sim = data.simulate, tq = data.torques;
  if (sim.skipped) return message(ctx, sim.skipped);
  const t = sim.t, s = sim.series;
  const traces = [];
  const rows = [["spindle_torque", "M_s(t)", C.spindle, "y"], ["roller_torque", "M_r(t)", C.roller, "y2"]];
  const shown = new Set();
  const add = (a, b) => a.map((x, i) => x + b[i]);
  const nonzero = (y) => y && y.some((v) => Math.abs(v) > 1e-12);
  for (const [name, label, color, ax] of rows) {
    if (!s[name]) continue;
    const base = s[`${name}_base`], cond = s[`${name}_conditioning`], pat = s[`${name}_pattern`];
    if (!base) continue;
    // base torque, then the conditioning and pattern terms stacked on it as shaded bands; with one
    // term only, the total itself closes the band
    traces.push({ x: t, y: base, name: "base M₀", legendgroup: "base", showlegend: !shown.has("base"),
      type: "scatter", mode: "lines", line: { color, width: 1, dash: "dot" }, xaxis: "x", yaxis: ax,
      hovertemplate: `${label} base %{y:.5g} N·m<extra></extra>` });
    shown.add("base");
    const terms = [["conditioning", cond, C.conditioningFill, "conditioning ΔM·λ"],
                   ["pattern", pat, C.patternFill, "pattern term"]].filter(([, y]) => nonzero(y));
    let level = base;
    terms.forEach(([part, y, fill, text], i) => {
      const last = i === terms.length - 1;
      level = last ? s[name] : add(level, y);
      traces.push({ x: t, y: level, name: last ? label : text, legendgroup: last ? name : part,
        type: "scatter", mode: "lines", fill: "tonexty", fillcolor: fill, xaxis: "x", yaxis: ax,
        line: last ? { color, width: 2 } : { width: 0 }, customdata: y,
        hovertemplate: last ? `${label} %{y:.5g} N·m (${text} %{customdata:.4g})<br>t %{x:.3g} s<extra></extra>`
          : `${text} %{customdata:.4g} N·m<extra></extra>` });
      if (last && !shown.has(part)) {  // a legend entry for the shading of the last term
        traces.push({ x: [null], y: [null], name: text, type: "scatter", mode: "lines", fill: "toself",
          fillcolor: fill, line: { width: 0 }, xaxis: "x", yaxis: ax, hoverinfo: "skip" });
      }
      shown.add(part);
    });
    if (!terms.length) {
      traces.push({ x: t, y: s[name], name: label, type: "scatter", mode: "lines", line: { color, width: 2 },
        xaxis: "x", yaxis: ax, hovertemplate: `${label} %{y:.5g} N·m<br>t %{x:.3g} s<extra></extra>` });
    }
  }
  const t0 = t[0], t1 = t[t.length - 1];
  const styles = { exact: [C.exact, "dash", "exact"], linear: [C.linear, "dashdot", "linear (7)"],
                   fast_pad: [C.fast, "longdash", "fast pad (10, 14)"] };
  for (const [m, [color, dash, name]] of Object.entries(styles)) {
    const r = tq.methods[m];
    if (!r) continue;
    for (const [q, ax] of [["spindle_torque", "y"], ["roller_torque", "y2"]]) {
      if (r[q] === null || r[q] === undefined) continue;
      traces.push({ x: [t0, t1], y: [r[q], r[q]], name: name, legendgroup: m,
        showlegend: q === "spindle_torque", type: "scatter", mode: "lines", xaxis: "x", yaxis: ax,
        line: { color, width: 1.3, dash }, hovertemplate: `${name}: %{y:.5g} N·m<extra></extra>` });
    }
  }
  // fixed margins (no automargin): plotly then draws the plot once, not a second time to make room
  const fixed = { automargin: false };
  const grow = Math.max(1, ctx.fontSize / 13); // 13 px: the plots' type at the page's default size
  const layout = baseLayout(ctx, {
    xaxis: axis("time t [s]", { anchor: "y2", ...fixed }),
    yaxis: axis("M_s [N·m]", { domain: [0.56, 1], ...fixed }),
    yaxis2: axis("M_r [N·m]", { domain: [0, 0.44], ...fixed }),
    legend: { orientation: "h", x: 0, y: 1.02, yanchor: "bottom", font: { size: ctx.fontSize - 2 } },
    // scaled with the type (presenter mode): tick labels and axis titles keep their room
    margin: { l: Math.round(64 * grow), r: 18, t: 34, b: Math.round(46 * grow), autoexpand: false },
  });
  return { traces, layout };
}

// ---------------------------------------------------------------- E maps (Fig. 7)
function operatingPoint(tq, ctx) {
  const vu = ctx.unit("process.pad_speed"), wu = ctx.unit("process.carrier_speed");
  return { x: ctx.conv(tq.sliding_speed, vu), y: ctx.conv(Math.abs(tq.relative_spin), wu) };
}

// The operating-point markers are HTML elements over the plot: moving them redraws no heatmap
// (a plotly relayout of the two maps costs tens of milliseconds on every slider step).
function placeEMapMarkers(gd, data, ctx) {
  const op = operatingPoint(data.torques, ctx);
  const fl = gd._fullLayout;
  if (!fl || !fl.xaxis || !fl.xaxis2) return;
  const values = [`E_s = ${fmt(data.torques.E_s, 4)} m³`, `E_r = ${fmt(data.torques.E_r, 4)} m²`];
  [["xaxis", "yaxis"], ["xaxis2", "yaxis2"]].forEach(([xa, ya], i) => {
    let mark = gd.querySelector(`.op-marker[data-i="${i}"]`);
    if (!mark) {
      mark = document.createElement("div");
      mark.className = "op-marker";
      mark.dataset.i = String(i);
      mark.textContent = "✕";
      gd.appendChild(mark);
    }
    const x = fl[xa], y = fl[ya];
    const px = x._offset + x.l2p(op.x), py = y._offset + y.l2p(op.y);
    const inside = px >= x._offset && px <= x._offset + x._length && py >= y._offset && py <= y._offset + y._length;
    mark.style.left = `${px}px`;
    mark.style.top = `${py}px`;
    mark.hidden = !inside;
    mark.title = `operating point: ${values[i]}`;
  });
  if (!gd.dataset.markerHook) {  // follow zoom, pan and resize
    gd.dataset.markerHook = "1";
    gd.on("plotly_afterplot", () => placeEMapMarkers(gd, gd._markerData, gd._markerCtx));
  }
  gd._markerData = data;
  gd._markerCtx = ctx;
}

// Below this plot width [px] the two E maps are stacked, not side by side.
const EMAP_STACK_WIDTH = 640;

function renderEMaps(data, ctx) {
  const m = data.map, tq = data.torques;
  const vu = ctx.unit("process.pad_speed"), wu = ctx.unit("process.carrier_speed");
  const x = ctx.conv(m.pad_speed, vu), y = ctx.conv(m.carrier_speed, wu);
  // every tool kind slides at v' under the wafer center and turns at |omega'| relative to the pad
  const linear = tq.tool === "linear";
  const xname = linear ? "pad speed v_p" : "sliding speed v′", yname = linear ? "carrier ω" : "relative spin |ω′|";
  const stacked = (ctx.width || 1000) < EMAP_STACK_WIDTH;
  // each colorbar sits right of its own map with its title on top, clear of the other map's axis
  // (the colour ranges held over small steps: a step of the wafer radius repaints the maps in place)
  const heat = (z, xa, ya, title, bar) => ({
    type: "heatmap", x, y, z, xaxis: xa, yaxis: ya, colorscale: "Viridis", zsmooth: "fast",
    ...heldColours(ctx, xa === "x" ? 0 : 1, z),
    colorbar: { thickness: 10, xanchor: "left", xpad: 4, ypad: 0, exponentformat: "e", title: { text: title, side: "top" },
                ...bar },
    hovertemplate: `${xname} %{x:.4g} ${unitLabel(vu)}<br>${yname} %{y:.4g} ${unitLabel(wu)}<br>${title} %{z:.4g}<extra></extra>`,
  });
  const title = (text, xp, yp) => ({ text, x: xp, y: yp, xref: "paper", yref: "paper", showarrow: false, yanchor: "bottom" });
  if (stacked) {
    const traces = [heat(m.E_s, "x", "y", "E_s [m³]", { x: 0.84, y: 0.56, yanchor: "bottom", len: 0.36 }),
                    heat(m.E_r, "x2", "y2", "E_r [m²]", { x: 0.84, y: 0, yanchor: "bottom", len: 0.36 })];
    const layout = baseLayout(ctx, {
      xaxis: axis("", { domain: [0, 0.8], anchor: "y", matches: "x2" }),
      yaxis: axis(axisTitle(yname, wu), { domain: [0.56, 1] }),
      xaxis2: axis(axisTitle(xname, vu), { domain: [0, 0.8], anchor: "y2" }),
      yaxis2: axis(axisTitle(yname, wu), { domain: [0, 0.44], anchor: "x2" }),
      annotations: [title("(a) E_s, eq. (8)", 0.4, 1.0), title("(b) E_r, eq. (13)", 0.4, 0.45)],
      margin: { l: 58, r: 8, t: 24, b: 46 },
    });
    return { traces, layout };
  }
  const traces = [heat(m.E_s, "x", "y", "E_s [m³]", { x: 0.355, len: 0.8, y: 0, yanchor: "bottom" }),
                  heat(m.E_r, "x2", "y2", "E_r [m²]", { x: 0.915, len: 0.8, y: 0, yanchor: "bottom" })];
  const layout = baseLayout(ctx, {
    xaxis: axis(axisTitle(xname, vu), { domain: [0, 0.34] }),
    yaxis: axis(axisTitle(yname, wu)),
    xaxis2: axis(axisTitle(xname, vu), { domain: [0.56, 0.9] }),
    yaxis2: axis("", { anchor: "x2" }),
    annotations: [title("(a) E_s, eq. (8)", 0.17, 1.02), title("(b) E_r, eq. (13)", 0.73, 1.02)],
    margin: { l: 62, r: 30, t: 28, b: 46 },
  });
  return { traces, layout };
}

// ---------------------------------------------------------------- Stribeck curve
function stribeckMarks(f, ctx, v) {
  const vu = ctx.unit("process.pad_speed");
  const lo = Math.max(ctx.conv(f.speed_range[0], vu), v[0]), hi = ctx.conv(f.speed_range[1], vu);
  const vp = ctx.conv(f.linearization_speed, vu);
  return {
    shapes: [
      { type: "rect", xref: "x", yref: "paper", x0: lo, x1: Math.max(hi, lo * 1.0001), y0: 0, y1: 1,
        fillcolor: C.band, line: { width: 0 }, layer: "below" },
      { type: "line", xref: "x", yref: "paper", x0: vp, x1: vp, y0: 0, y1: 1, line: { color: C.linear, width: 1, dash: "dot" } },
    ],
    annotations: [{ text: "|v_r| on the wafer", x: Math.log10(Math.sqrt(lo * Math.max(hi, lo))), y: 0.04,
      xref: "x", yref: "paper", showarrow: false, font: { color: C.note } }],
  };
}

// g and h depend on the friction parameters only: a new pad speed moves the tangent and the band.
// (In the Sommerfeld mode they depend on So alone: a new pressure moves the tangent, the band and
// the speeds behind each So.)
function moveStribeckMarks(gd, data, ctx) {
  const f = data.friction;
  if (f.sommerfeld) {
    const v = ctx.conv(f.speed, ctx.unit("process.pad_speed"));
    Plotly.update(gd, { y: [f.g, f.h, f.linear], customdata: [v, v, v] }, sommerfeldMarks(f), [0, 1, 2]);
    return;
  }
  const marks = stribeckMarks(f, ctx, ctx.conv(f.speed, ctx.unit("process.pad_speed")));
  const traces = gd.data.map((t, i) => (i === 2 ? { ...t, y: f.linear } : t));
  // the tangent and the marks written into plotly's drawing when the axes keep their ranges
  if (moveInPlace(gd, traces, [2]) && moveMarksInPlace(gd, marks)) return;
  Plotly.update(gd, { y: [f.linear] }, marks, [2]);
}

// Sommerfeld mode: the wafer's So band, So at the wafer center, the regime bounds and their names.
function sommerfeldMarks(f) {
  const so = f.sommerfeld, first = so[0], last = so[so.length - 1];
  const lo = Math.max(f.sommerfeld_range[0], first), hi = f.sommerfeld_range[1];
  const shapes = [
    { type: "rect", xref: "x", yref: "paper", x0: lo, x1: Math.max(hi, lo * 1.0001), y0: 0, y1: 1,
      fillcolor: C.band, line: { width: 0 }, layer: "below", name: "so-band" },
    { type: "line", xref: "x", yref: "paper", x0: f.linearization_sommerfeld, x1: f.linearization_sommerfeld,
      y0: 0, y1: 1, line: { color: C.linear, width: 1, dash: "dot" } },
  ];
  const annotations = [{ text: "So on the wafer", x: Math.log10(Math.sqrt(lo * Math.max(hi, lo))), y: 0.04,
    xref: "x", yref: "paper", showarrow: false, font: { color: C.note } }];
  for (const r of f.regimes) {
    if (r.sommerfeld_min > 0) {
      shapes.push({ type: "line", xref: "x", yref: "paper", x0: r.sommerfeld_min, x1: r.sommerfeld_min, y0: 0,
        y1: 1, line: { color: C.faint, width: 1, dash: "dash" }, name: `regime-${r.name}` });
    }
    const a = Math.max(r.sommerfeld_min, first), b = Math.min(r.sommerfeld_max ?? Infinity, last);
    if (!(b > a)) continue;  // outside the curve
    annotations.push({ text: r.name, x: Math.log10(Math.sqrt(a * b)), y: 0.97, xref: "x", yref: "paper",
      yanchor: "top", showarrow: false, font: { color: C.zeroline, size: 11 }, name: `regime-${r.name}` });
  }
  return { shapes, annotations };
}

function renderSommerfeld(data, ctx) {
  const f = data.friction;
  const vu = ctx.unit("process.pad_speed");
  const v = ctx.conv(f.speed, vu), so = f.sommerfeld;
  const hover = (name) => `${name} %{y:.4g}<br>So %{x:.3g}, |v_r| %{customdata:.3g} ${unitLabel(vu)}<extra></extra>`;
  const traces = [
    { x: so, y: f.g, customdata: v, name: "g(So)", type: "scatter", mode: "lines",
      line: { color: C.spindle, width: 2 }, hovertemplate: hover("g") },
    { x: so, y: f.h, customdata: v, name: "h(So) = g/θ + k_h So", type: "scatter", mode: "lines",
      line: { color: C.roller, width: 2 }, hovertemplate: hover("h") },
    { x: so, y: f.linear, customdata: v, name: "tangent c₀ + c₁v at v_p and p (eq. 6)", type: "scatter",
      mode: "lines", line: { color: C.linear, width: 1.3, dash: "dash" }, hovertemplate: hover("tangent") },
  ];
  // the range of g and h, with room above for the regime names: in the mixed regime the tangent
  // falls steeply (c1 < 0) and would otherwise flatten the curves
  const lo = Math.min(...f.g, ...f.h), hi = Math.max(...f.g, ...f.h);
  const span = hi - lo || 0.05 * Math.abs(hi) || 0.05;
  const layout = baseLayout(ctx, {
    xaxis: axis("Sommerfeld number So = η|v_r|/(pδ)", { type: "log", exponentformat: "power" }),
    yaxis: axis("friction coefficient", { range: [lo - 0.1 * span, hi + 0.3 * span] }),
    ...sommerfeldMarks(f),
    margin: { l: 62, r: 18, t: 40, b: 46 },
  });
  return { traces, layout };
}

function renderStribeck(data, ctx) {
  const f = data.friction;
  if (f.sommerfeld) return renderSommerfeld(data, ctx);
  const vu = ctx.unit("process.pad_speed");
  const v = ctx.conv(f.speed, vu);
  const traces = [
    { x: v, y: f.g, name: "g(v), eq. (4)", type: "scatter", mode: "lines", line: { color: C.spindle, width: 2 } },
    { x: v, y: f.h, name: "h(v) = g/θ + σ₂v", type: "scatter", mode: "lines", line: { color: C.roller, width: 2 } },
    { x: v, y: f.linear, name: "tangent c₀ + c₁v at v_p (eq. 6)", type: "scatter", mode: "lines",
      line: { color: C.linear, width: 1.3, dash: "dash" } },
  ];
  const layout = baseLayout(ctx, {
    // the speeds drawn follow the Stribeck velocity: the axis holds its range over small steps
    xaxis: axis(axisTitle("sliding speed |v_r|", vu), { type: "log", exponentformat: "power", ...heldAxis(ctx, "xaxis", [v], true) }),
    yaxis: axis("friction coefficient"),
    ...stribeckMarks(f, ctx, v),
    margin: { l: 62, r: 18, t: 40, b: 46 },
  });
  return { traces, layout };
}

// ---------------------------------------------------------------- |v_r| field on the wafer
// The smallest of `multiples` (of 1 to 10) times the power of ten below `raw` that is at least `raw`.
function roundStep(raw, multiples) {
  const p = 10 ** Math.floor(Math.log10(raw));
  return multiples.map((m) => m * p).find((s) => s >= raw * (1 - 1e-9));
}

// A range holding [lo, hi] (a colour range, an axis range), its ends on a round step of about an
// eighth of the span; the range `was` drawn is kept while it holds the data and they span at least
// half of it. Over small slider steps a colour bar or an axis then stays (the plot is drawn in
// place, inplace.js, and nearby settings compare); it moves in round steps when the data leave it,
// and then leaves them GROW of their span of room on the side they left it by (a drag that keeps
// widening the data redraws the axes every few steps, not at each one).
export function heldRange(lo, hi, was = null) {
  if (Array.isArray(was) && lo >= was[0] && hi <= was[1] && hi - lo >= 0.5 * (was[1] - was[0])) return was;
  if (Array.isArray(was) && (lo < was[0] || hi > was[1])) {
    const room = GROW * (hi - lo);
    return heldRange(lo < was[0] ? lo - room : lo, hi > was[1] ? hi + room : hi);
  }
  const span = hi - lo || Math.abs(hi) * 0.1 || 1;
  const step = roundStep(span / 8, [1, 2, 2.5, 5, 10]);
  // (the rounded ends may miss the data by a rounding error: then the data's own end)
  const a = Math.min(lo, Math.floor(lo / step) * step), b = Math.max(hi, Math.ceil(hi / step) * step);
  return b > a ? [a, b] : [a - step, b + step];
}

// The extent [lo, hi] of the finite values in `arrays` ([0, 1] when there are none).
function finiteExtent(arrays) {
  let lo = Infinity, hi = -Infinity;
  for (const a of arrays) for (const v of a) if (Number.isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  return hi >= lo ? [lo, hi] : [0, 1];
}

// An axis over the values of `arrays` whose range is held over small steps (heldRange, from the
// figure drawn): {range, autorange: false}; on a log axis the range is in decades (plotly's log10
// units). Lines then move in place (inplace.js) as x changes.
function heldAxis(ctx, name, arrays, log = false) {
  const was = ctx.drawn?.layout?.[name];
  const values = log ? arrays.map((a) => Array.from(a, (v) => (v > 0 ? Math.log10(v) : NaN))) : arrays;
  return { range: heldRange(...finiteExtent(values), was?.autorange === false ? was.range : null), autorange: false };
}

// The colour range {zmin, zmax} of the heatmap `i` of a plot over the values `z`, held over small
// steps (heldRange, from the figure drawn): the heatmap is then repainted in place (inplace_heatmap.js).
function heldColours(ctx, i, z) {
  const t = ctx.drawn?.traces[i];
  const [zmin, zmax] = heldRange(...finiteExtent(z), t?.type === "heatmap" ? [t.zmin, t.zmax] : null);
  return { zmin, zmax };
}

// The ticks of a colour bar over [zmin, zmax], given to plotly as values and texts
// ({tickmode: "array", tickvals, ticktext}): about six steps of 1, 2 or 5 times a power of ten,
// labelled as plotly labels its own (the decimals the step needs, trailing zeros dropped, a minus sign). A step that moves the colour range then writes the
// new ticks into the bar drawn (inplace_heatmap.js) instead of plotly drawing the figure anew.
export function colourTicks(zmin, zmax) {
  const span = zmax - zmin;
  if (!(span > 0) || !Number.isFinite(span)) return {};
  const step = roundStep(span / 6, [1, 2, 5, 10]);
  const digits = Math.max(0, -Math.floor(Math.log10(step) + 1e-9));
  const tickvals = [], ticktext = [];
  for (let k = Math.ceil(zmin / step - 1e-9); k <= Math.floor(zmax / step + 1e-9); k++) {
    const v = Number((k * step).toFixed(digits));
    if (v < zmin || v > zmax) continue;
    tickvals.push(v);
    ticktext.push((v < 0 ? "\u2212" : "") + String(Number(Math.abs(v).toFixed(digits))));
  }
  return { tickmode: "array", tickvals, ticktext };
}

function renderField(data, ctx) {
  const k = data.kinematics;
  const lu = ctx.unit("wafer.radius"), vu = ctx.unit("process.pad_speed");
  const x = ctx.conv(k.x, lu), y = ctx.conv(k.y, lu);
  const z = k.speed.map((row) => ctx.conv(row, vu));
  const { zmin, zmax } = heldColours(ctx, 0, z);
  const R = ctx.conv(k.wafer_radius, lu);
  const len = 0.085 * R, head = 0.4 * len, spread = Math.PI / 7;
  const ax = ctx.conv(k.arrows.x, lu), ay = ctx.conv(k.arrows.y, lu);
  // each arrow a shaft and an open head (the axes keep a 1:1 scale), one line trace with gaps
  const lx = [], ly = [];
  k.arrows.traction_x.forEach((tx, i) => {
    const ty = k.arrows.traction_y[i];
    if (tx === null || ty === null) return;
    const a = Math.atan2(ty, tx);
    const tipX = ax[i] + (Math.cos(a) * len) / 2, tipY = ay[i] + (Math.sin(a) * len) / 2;
    const barb = (s) => [tipX - head * Math.cos(a + s * spread), tipY - head * Math.sin(a + s * spread)];
    const [l, r] = [barb(1), barb(-1)];
    lx.push(2 * ax[i] - tipX, tipX, null, l[0], tipX, r[0], null);
    ly.push(2 * ay[i] - tipY, tipY, null, l[1], tipY, r[1], null);
  });
  const traces = [
    { type: "heatmap", x, y, z, zmin, zmax, colorscale: "YlGnBu", reversescale: true, zsmooth: "fast",
      hoverongaps: false,
      colorbar: { thickness: 10, ...colourTicks(zmin, zmax), title: { text: axisTitle("|v_r|", vu), side: "right" } },
      hovertemplate: `x %{x:.3g}, y %{y:.3g} ${unitLabel(lu)}<br>|v_r| %{z:.4g} ${unitLabel(vu)}<extra></extra>` },
    { type: "scatter", mode: "lines", x: lx, y: ly, line: { color: C.fast, width: 1.6 }, hoverinfo: "skip",
      name: "friction force on the wafer", showlegend: true },
  ];
  if (k.stick_point) {
    traces.push({ type: "scatter", mode: "markers", x: [ctx.conv(k.stick_point[0], lu)], y: [ctx.conv(k.stick_point[1], lu)],
      name: "stick point r* = v_p/ω", marker: { symbol: "circle-open", size: 12, line: { width: 3, color: C.stick } } });
  }
  // fixed ranges, the wafer and the arrows at its rim inside: the arrows then move in place
  const range = [-1.06 * R, 1.06 * R];
  const layout = baseLayout(ctx, {
    xaxis: axis(axisTitle("x (pad direction)", lu), { constrain: "domain", range, autorange: false }),
    yaxis: axis(axisTitle("y", lu), { scaleanchor: "x", scaleratio: 1, constrain: "domain", range, autorange: false }),
    shapes: [{ type: "circle", xref: "x", yref: "y", x0: -R, y0: -R, x1: R, y1: R, line: { color: C.ink, width: 1.5 } }],
    margin: { l: 62, r: 18, t: 32, b: 46 },
  });
  return { traces, layout };
}

// ---------------------------------------------------------------- conditioner trajectory (Fig. 9)
// The path on the belt broken where it wraps around (ξ mod L falls back to 0): between two samples a
// gap (null) at a wrap, else the later sample once more (a segment of no length). The series keep
// 2n - 1 points whatever the number of wraps, so that a slider step moves the line in place.
function breakAtWraps(xs, ys) {
  const n = xs.length, X = new Array(Math.max(0, 2 * n - 1)), Y = new Array(X.length);
  for (let i = 0; i < n; i++) {
    if (i > 0) {
      const wrap = xs[i] < xs[i - 1];
      X[2 * i - 1] = wrap ? null : xs[i];
      Y[2 * i - 1] = wrap ? null : ys[i];
    }
    X[2 * i] = xs[i];
    Y[2 * i] = ys[i];
  }
  return [X, Y];
}

function beltOnly(ctx, layout) {
  if (ctx.state.get("tool.kind") === "linear") return layout;
  layout.annotations = [...(layout.annotations || []), { text: "conditioning is modelled for the linear belt tool",
    xref: "paper", yref: "paper", x: 0.5, y: 0.5, showarrow: false, bgcolor: "rgba(255,255,255,0.85)",
    font: { color: C.warning } }];
  return layout;
}

function renderTrajectory(data, ctx) {
  const c = data.conditioning;
  const lu = ctx.unit("conditioner.half_range");
  const tr = c.trajectory;
  const traces = [];
  const kinds = [["linear", "linear conditioner", C.spindle, "solid"], ["radial_arm", "radial arm", C.roller, "dash"]];
  for (const [kind, name, color, dash] of kinds) {
    if (!tr[kind]) continue;
    traces.push({ type: "scatter", mode: "lines", x: ctx.conv(tr[kind].xi, lu), y: ctx.conv(tr[kind].y, lu), name,
      line: { color, width: kind === "linear" ? 2 : 1.5, dash }, xaxis: "x", yaxis: "y" });
  }
  const belt = ctx.conv(c.belt_length, lu);
  if (tr.belt) {
    const [bx, by] = breakAtWraps(ctx.conv(tr.belt.xi, lu), ctx.conv(tr.belt.y, lu));
    traces.push({ type: "scatter", mode: "lines", x: bx, y: by, name: `on the ${fmt(belt, 3)} ${unitLabel(lu)} belt`,
      line: { color: C.linear, width: 1.5 }, xaxis: "x2", yaxis: "y2" });
  }
  // the range along the pad held over small steps of the pad speed
  const along = heldAxis(ctx, "xaxis", traces.filter((t) => t.xaxis === "x").map((t) => t.x));
  const layout = baseLayout(ctx, {
    // (its labels push no margin sideways: the last one reaches into the gap between the plots, and
    // a range that moves then keeps the plots where they are, inplace_axis.js)
    xaxis: axis(axisTitle("along the pad ξ", lu), { domain: [0, 0.46], automargin: "height", ...along }),
    yaxis: axis(axisTitle("across the pad y_c", lu)),
    xaxis2: axis(axisTitle("along the belt ξ mod L", lu), { domain: [0.56, 1], range: [0, belt], autorange: false }),
    yaxis2: axis("", { anchor: "x2", matches: "y" }),
    annotations: [
      { text: "(a) infinite pad", x: 0.23, y: 1.0, xref: "paper", yref: "paper", showarrow: false, yanchor: "bottom" },
      { text: "(b) belt", x: 0.78, y: 1.0, xref: "paper", yref: "paper", showarrow: false, yanchor: "bottom" },
    ],
    legend: { orientation: "h", x: 0, y: -0.28, font: { size: ctx.fontSize - 2 } },
    margin: { l: 62, r: 18, t: 24, b: 70 },
  });
  return { traces, layout: beltOnly(ctx, layout) };
}

// ---------------------------------------------------------------- conditioning factors (Fig. 11)
function renderFactors(data, ctx) {
  const c = data.conditioning;
  const traces = [
    { type: "scatter", mode: "lines", x: c.t, y: c.lambda_s, name: "λ_s (spindle, signed)", line: { color: C.spindle, width: 2 } },
    { type: "scatter", mode: "lines", x: c.t, y: c.lambda_r, name: "λ_r (roller, unsigned)", line: { color: C.roller, width: 2 } },
  ];
  const layout = baseLayout(ctx, {
    xaxis: axis("time t [s]", heldAxis(ctx, "xaxis", [c.t])), // the time grid follows the sweep period
    yaxis: axis("conditioning factor", { zeroline: true, zerolinecolor: C.zeroline }),
  });
  return { traces, layout: beltOnly(ctx, layout) };
}

// ---------------------------------------------------------------- pad coverage (footnote 8)
function renderCoverage(data, ctx) {
  const cov = data.coverage.coverage;
  const lu = ctx.unit("conditioner.half_range");
  if (!cov) {
    return { traces: [], layout: baseLayout(ctx, { annotations: [{ text: data.coverage.notes.join(" "), showarrow: false,
      xref: "paper", yref: "paper", x: 0.5, y: 0.5 }], xaxis: { visible: false }, yaxis: { visible: false } }) };
  }
  const R = ctx.conv(ctx.state.get("wafer.radius"), lu);
  const traces = [{
    type: "heatmap", x: ctx.conv(cov.xi, lu), y: ctx.conv(cov.y, lu), z: cov.dwell, colorscale: "Cividis",
    colorbar: { thickness: 10, title: { text: "dwell [s]", side: "right" } },
    hovertemplate: `ξ %{x:.4g}, y %{y:.3g} ${unitLabel(lu)}<br>dwell %{z:.3g} s<extra></extra>`,
  }];
  const layout = baseLayout(ctx, {
    xaxis: axis(axisTitle("along the belt ξ", lu)),
    yaxis: axis(axisTitle("across the belt y", lu)),
    shapes: [-R, R].map((y) => ({ type: "line", xref: "paper", x0: 0, x1: 1, yref: "y", y0: y, y1: y,
      line: { color: C.marker, width: 1, dash: "dash" } })),
    annotations: [{ text: `${fmt(cov.duration / ctx.state.get("conditioner.sweep_period"), 3)} sweeps · `
      + `v_p T_c / L = ${fmt(cov.lap_ratio, 4)} · spread on the track ±${fmt(100 * cov.uniformity_cv, 2)} %`,
      xref: "paper", yref: "paper", x: 0, y: 1.0, xanchor: "left", yanchor: "bottom", showarrow: false }],
  });
  return { traces, layout: beltOnly(ctx, layout) };
}

// ---------------------------------------------------------------- STI pattern (Fig. 13)
function renderPattern(data, ctx) {
  const p = data.pattern;
  const hu = ctx.unit("pattern.initial_step_height");
  const traces = [
    { type: "scatter", mode: "lines", x: p.t, y: ctx.conv(p.step_height, hu), name: "step height h(t)",
      line: { color: C.spindle, width: 2 }, yaxis: "y" },
    { type: "scatter", mode: "lines", x: p.t, y: p.pattern_factor, name: "pattern factor λ_p = 1/a_c",
      line: { color: C.roller, width: 2 }, yaxis: "y2" },
  ];
  const shapes = [];
  const hc = ctx.conv(ctx.state.get("pattern.contact_height"), hu);
  shapes.push({ type: "line", xref: "paper", x0: 0, x1: 1, yref: "y", y0: hc, y1: hc,
    line: { color: C.spindle, width: 1, dash: "dot" } });
  const layout = baseLayout(ctx, {
    xaxis: axis("time t [s]", heldAxis(ctx, "xaxis", [p.t])), // the time grid follows the endpoint
    yaxis: axis(axisTitle("step height", hu), { rangemode: "tozero" }),
    yaxis2: axis("pattern factor λ_p", { overlaying: "y", side: "right", rangemode: "tozero", showgrid: false }),
    shapes,
    annotations: [{ text: "h_c", xref: "paper", x: 1, xanchor: "right", yref: "y", y: hc, yanchor: "bottom",
      showarrow: false, font: { color: C.spindle } }],
    margin: { l: 62, r: 56, t: 28, b: 46 },
  });
  return { traces, layout };
}

export const PLOTS = [
  {
    id: "torque-time", title: "Spindle and roller torque over time", wide: true,
    sources: ["simulate", "torques"], csv: "simulate", render: renderTorqueTime,
    options: [
      // choices, bounds and defaults are the server's (GET /api/simulate/options)
      { key: "friction", label: "friction", title: "Base torques: the exact steady torques, or the dynamic "
        + "distributed LuGre model started from rest (eqs. 2, 3; slower)",
        choiceText: { steady: "steady", dynamic: "dynamic LuGre" } },
      { key: "duration", label: "duration [s]", title: "Length of the simulated run" },
    ],
    explain: "Spindle torque M_s and roller torque M_r over a run: the base torque (the exact steady torque, or the "
      + "dynamic distributed LuGre model started from rest, eqs. 2, 3) plus the conditioner's periodic term "
      + "(eqs. 19–22) and the STI pattern term (eq. 34), shaded, when they are switched on. The dashed lines are the "
      + "steady torques by the exact integrals, by the "
      + "linearized friction of eq. (7) and by the fast-pad forms of eqs. (10) and (14): at normal settings they "
      + "nearly coincide, and the roller torque is an order of magnitude above the spindle torque (Remark 1).",
  },
  {
    id: "e-maps", title: "Integrals E_s and E_r over pad and carrier speed (Fig. 7)", wide: true,
    sources: ["map", "torques"], csv: "map", render: renderEMaps, fast: placeEMapMarkers,
    after: placeEMapMarkers,
    heavy: (data, ctx) => [data.map, ctx.units, data.torques.tool === "linear", ctx.width < EMAP_STACK_WIDTH],
    byWidth: (width) => width < EMAP_STACK_WIDTH, // drawn again when the plot crosses this width
    explain: "E_s (eq. 8) and E_r (eq. 13) turn the friction coefficient into spindle and roller torque "
      + "(M_s ≈ p c₀ E_s, F_r ≈ p c₀ E_r). E_r stays near πR² over the whole range, so the roller torque hardly "
      + "depends on the speeds, while E_s grows with carrier speed and falls with pad speed: M_s ∝ ω/v_p "
      + "(Remark 2). The red cross is the current setting.",
  },
  {
    id: "stribeck", title: "Stribeck curve and sliding speeds on the wafer",
    sources: ["friction"], csv: "friction", render: renderStribeck, fast: moveStribeckMarks,
    // the curve's axis: speeds, or in the Sommerfeld mode the So values (the speeds then follow p)
    heavy: (data, ctx) => {
      const f = data.friction, x = f.sommerfeld || f.speed;
      return [JSON.stringify([f.lubrication, x[0], x.at(-1), f.g, f.h]), ctx.units];
    },
    explain: "The Stribeck curve g(v) of eq. (4) and the steady friction coefficient h(v) = g(v)/θ + σ₂v, with the "
      + "tangent c₀ + c₁v at the pad speed that the linear method uses (eq. 6); in the Sommerfeld lubrication mode "
      + "both are drawn against So = η|v_r|/(pδ), with the boundary, mixed and hydrodynamic regimes marked. "
      + "The shaded band is the range of |v_r| (or So) over the wafer: far above the Stribeck velocity friction is "
      + "nearly Coulomb and the approximations are accurate; a band reaching down to v_s means a stick zone. "
      + "In the Sommerfeld mode a heavier load lowers So and moves the band toward boundary friction, so the "
      + "torques are no longer proportional to p.",
  },
  {
    id: "velocity-field", title: "Relative velocity |v_r| and friction directions on the wafer",
    sources: ["kinematics"], csv: "kinematics", render: renderField,
    explainByTool: {
      rotary: "The sliding speed |v_r| of the wafer over the rotating platen, seen from above: the platen turns at "
        + "ω_p about a center offset by e, so its surface moves at ω_p times the distance from that center, and the "
        + "wafer turns at ω on top. The arrows show the direction of the friction force the platen exerts on the "
        + "wafer; at equal speeds ω = ω_p the sliding speed is the same everywhere (the classic rotary result).",
      orbital: "The sliding speed |v_r| of the wafer over the orbiting pad, seen from above: every point of the pad "
        + "circles at the orbit radius and speed, and the wafer turns at ω on top. The arrows show the direction of "
        + "the friction force the pad exerts on the wafer.",
    },
    explain: "The sliding speed |v_r| of the wafer over the pad (eq. 1), seen from above with the pad moving in +x, "
      + "and arrows for the direction of the friction force the pad exerts on the wafer. On the +y side the "
      + "wafer surface moves against the pad and slides fastest; when the pad is slower than the wafer edge "
      + "(v_p < ωR) a stick point appears at r* = v_p/ω on the −y axis.",
  },
  {
    id: "trajectory", title: "Conditioner-disk path on the pad (Fig. 9)",
    sources: ["conditioning"], csv: "conditioning", render: renderTrajectory,
    explain: "Path of the conditioner-disk center over two sweeps: (a) on an infinitely long pad for the linear "
      + "and the radial-arm conditioner (eqs. 15–17), (b) on the belt of length L, where the path wraps around "
      + "every L/v_p. The pad moves so much faster than the sweep that both conditioners trace nearly the same path.",
  },
  {
    id: "factors", title: "Conditioning factors λ_s and λ_r (Fig. 11)",
    sources: ["conditioning"], csv: "conditioning", render: renderFactors,
    explain: "The fraction of the wafer under freshly conditioned pad, signed for the spindle (eq. 18) and unsigned "
      + "for the roller (eq. 21), with earlier belt passes counted with forgetting weights β^k (eq. 20). The spindle factor λ_s "
      + "swings about zero with a period near 2T_c, because a band on the +y side raises the spindle torque and "
      + "on the −y side lowers it; λ_r stays positive with a period near T_c.",
  },
  {
    id: "coverage", title: "Where the conditioner has worked the belt",
    sources: ["coverage"], csv: "coverage", render: renderCoverage,
    explain: "Time each point of the belt has spent under the conditioner disk after many sweeps, with the "
      + "wafer track between the dashed lines. The paper notes (footnote 8) that when v_p T_c / L is irrational "
      + "the disk eventually covers the whole pad; a ratio near a simple fraction leaves a stripe pattern that "
      + "conditions some of the track much more than the rest.",
  },
  {
    id: "pattern", title: "STI step height and pattern factor (Fig. 13)",
    sources: ["pattern"], csv: "pattern", render: renderPattern,
    explain: "Step height h(t) between active and trench oxide (eqs. 25, 29) and the pattern factor λ_p = 1/a_c, the "
      + "wafer area over the contact area (eqs. 28, 32). While the pad touches only the raised areas the local "
      + "pressure is higher and the torques are multiplied by λ_p^(n−1) (eq. 34); once the pad reaches the "
      + "trenches (h < h_c) the factor decays to 1.",
  },
];
