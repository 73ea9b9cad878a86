// Redrawing a plot whose traces and layout keep their structure (same traces, same styles, same x,
// same layout) while only their y values move: a slider step on most plots. Plotly.react would
// compute and draw the whole figure again (defaults, axes, legend, every trace); here only the
// traces whose values changed are handed to plotly, as a transition without a full redraw, and the
// y axes are given new ranges only when the data leave the range shown or shrink well inside it.
// When no axis needs a new range and the traces are plain lines, the new values are written
// straight into plotly's SVG paths (inplace.js) and plotly is not called at all.

import { NOTE_AT, SHAPE_AT, drawInPlace, isData, moveMarksInPlace, sameValues } from "./inplace.js";
import { moveAxesInPlace } from "./inplace_axis.js";

// Per-point arrays: their values are compared one by one, not as part of the structure.
const DATA_KEYS = new Set(["x", "y", "z", "customdata", "text", "hovertext"]);
const MOVING = ["y", "customdata"]; // what a move may change; any other difference redraws
const IN_PLACE_ONLY = ["x", "z"]; // what may also change when the move is drawn in place (inplace.js)
const PAD = 0.08; // a range set here leaves this fraction of the data span free on each side
export const SHRINK = 0.5; // the range is set again when the data span fewer than this fraction of it
// A range set because the data left it leaves them this fraction of their span of room on the side
// they left by: data that keep growing through a drag set new ranges every few steps, not at each.
export const GROW = 0.25;

// (the positions of shapes and annotations, SHAPE_AT and NOTE_AT, a move may change: drawn in place)
// What else a heatmap may change when its move is drawn in place: its colour range and its colour
// bar's ticks (inplace_heatmap.js).
const colours = (t) => (t.type === "heatmap"
  ? JSON.stringify([t.zmin, t.zmax, t.colorbar?.tickvals, t.colorbar?.ticktext]) : "");
const withoutColours = (t) => (t.type === "heatmap" ? { ...t, zmin: undefined, zmax: undefined,
  colorbar: t.colorbar && { ...t.colorbar, tickvals: undefined, ticktext: undefined } } : t);
const without = (o, keys) => Object.fromEntries(Object.entries(o).filter(([k]) => !keys.includes(k)));

// The marks of a layout with their positions left out.
function marksKey(layout) {
  return { shapes: (layout.shapes || []).map((m) => without(m, SHAPE_AT)),
           annotations: (layout.annotations || []).map((m) => without(m, NOTE_AT)) };
}

// An axis whose range the figure gives (held over small steps, plots.js): a new range is drawn in
// place (inplace_axis.js) or the figure is drawn anew.
const AXIS = /^[xy]axis\d*$/;
const held = (a) => Boolean(a) && Array.isArray(a.range) && a.autorange !== true;
const heldFree = (layout) => Object.fromEntries(Object.entries(layout)
  .map(([k, v]) => [k, AXIS.test(k) && held(v) ? { ...v, range: undefined } : v]));

// The held axes of `layout` whose range differs from the one in `before`: {xaxis: [lo, hi], ...}.
function heldMoves(before, layout) {
  const out = {};
  for (const [name, a] of Object.entries(layout)) {
    if (!AXIS.test(name) || !held(a)) continue;
    const was = before?.[name]?.range;
    if (!Array.isArray(was) || was[0] !== a.range[0] || was[1] !== a.range[1]) out[name] = a.range.slice();
  }
  return out;
}

// The structure of a figure: traces and layout with every per-point array replaced by its length,
// the shapes and annotations without their positions, the heatmaps without their colour ranges,
// the axes whose range the figure gives without it.
export function structureKey(traces, layout) {
  const frame = { ...heldFree(layout), ...marksKey(layout) };
  return JSON.stringify([traces.map(withoutColours), frame], (k, v) => (DATA_KEYS.has(k) && isData(v) ? v.length : v));
}

// Whether a shape or an annotation of `layout` stands elsewhere than in `before`.
function marksMoved(before, layout) {
  const at = (l) => JSON.stringify([(l.shapes || []).map((m) => SHAPE_AT.map((k) => m[k])),
                                    (l.annotations || []).map((m) => NOTE_AT.map((k) => m[k]))]);
  return at(before) !== at(layout);
}

// The range [lo, hi] of the finite values of `arrays` (with 0 when `toZero`), or null.
function extent(arrays, toZero) {
  let lo = toZero ? 0 : Infinity, hi = toZero ? 0 : -Infinity;
  for (const a of arrays) {
    for (const v of a) {
      if (typeof v !== "number" || !Number.isFinite(v)) continue;
      if (v < lo) lo = v;
      if (v > hi) hi = v;
    }
  }
  return hi >= lo ? [lo, hi] : null;
}

// The layout name of a trace's y axis: "y2" -> "yaxis2".
const yAxisName = (t) => `yaxis${(t.yaxis || "y").slice(1)}`;

// New y ranges for the axes whose data left the range shown or shrank well inside it:
// {yaxis2: {range: [lo, hi]}, ...}, or null when an axis cannot be kept by this path (not linear).
// An axis the user zoomed (a fixed range this module did not set) is left alone.
export function rangeUpdates(fullLayout, layout, traces, ours) {
  const byAxis = new Map();
  for (const t of traces) {
    if (!isData(t.y) || t.visible === false) continue;
    const name = yAxisName(t);
    if (!byAxis.has(name)) byAxis.set(name, []);
    byAxis.get(name).push(t.y);
  }
  const out = {};
  for (const [name, arrays] of byAxis) {
    const ax = fullLayout[name];
    if (!ax || !ax.range) return null;
    if (ax.type !== "linear") return null;
    const set = ours[name];
    const userFixed = layout[name]?.autorange === false
      && !(set && set[0] === ax.range[0] && set[1] === ax.range[1]);
    if (userFixed) continue;
    const ext = extent(arrays, ax.rangemode === "tozero");
    if (!ext) continue;
    const reversed = ax.range[0] > ax.range[1];
    const [r0, r1] = reversed ? [ax.range[1], ax.range[0]] : ax.range;
    const [d0, d1] = ext;
    if (d0 >= r0 && d1 <= r1 && (d1 - d0) >= SHRINK * (r1 - r0)) continue;
    const span = d1 - d0 || Math.abs(d1) * 0.1 || 1;
    let lo = d0 - (d0 < r0 ? GROW : PAD) * span, hi = d1 + (d1 > r1 ? GROW : PAD) * span;
    if (ax.rangemode === "tozero" && d0 >= 0) lo = 0;
    out[name] = { range: reversed ? [hi, lo] : [lo, hi] }; // an axis drawn reversed stays reversed
  }
  return out;
}

// Move the plot `gd`, drawn from `before` (its traces and structure key), to `traces` and `layout`
// without redrawing it. Returns a promise that resolves once plotly has drawn the move, or false
// (having done nothing) when the structure or a value other than y, customdata, x and z (and a
// heatmap's colour range and ticks) changed, when one of those but y and customdata changed and
// the move cannot be drawn in place (inplace.js), when an axis is not
// linear, or when nothing is drawn yet.
export function moveTraces(gd, before, traces, layout) {
  if (!before || !gd._fullLayout || !gd._fullData || typeof Plotly.animate !== "function") return false;
  if (before.traces.length !== traces.length || before.key !== structureKey(traces, layout)) return false;
  const changed = [];
  let onlyInPlace = false;
  for (let i = 0; i < traces.length; i++) {
    const a = before.traces[i], b = traces[i];
    let moved = false;
    for (const k of DATA_KEYS) {
      if (sameValues(a[k], b[k])) continue;
      if (!MOVING.includes(k) && !IN_PLACE_ONLY.includes(k)) return false;
      moved = true;
      onlyInPlace ||= IN_PLACE_ONLY.includes(k);
    }
    if (b.type === "heatmap" && colours(a) !== colours(b)) moved = onlyInPlace = true;
    if (moved) changed.push(i);
  }
  // a mark that moved is written into the drawing, or plotly draws the figure anew
  const marks = before.layout && marksMoved(before.layout, layout);
  const fixed = heldMoves(before.layout, layout); // (a held axis keeps the range the figure gives it)
  if (!changed.length && !marks && !Object.keys(fixed).length) return Promise.resolve();
  gd._ownRanges = gd._ownRanges || {};
  const ranges = rangeUpdates(gd._fullLayout, gd.layout, traces, gd._ownRanges);
  if (ranges === null) return false;
  for (const name of Object.keys(fixed)) delete ranges[name];
  const axes = { ...Object.fromEntries(Object.entries(ranges).map(([k, v]) => [k, v.range])), ...fixed };
  if (!moves.has(gd) && (!marks || moveMarksInPlace(gd, layout))) {
    if (!Object.keys(axes).length) {
      if (!changed.length || inPlace(gd, changed, traces)) return Promise.resolve();
    } else if (axesInPlace(gd, axes, ranges, changed, traces)) return Promise.resolve();
  }
  // x, z, a mark or a held axis moved: plotly draws the figure anew
  if (onlyInPlace || marks || Object.keys(fixed).length) return false;
  for (const [name, { range }] of Object.entries(ranges)) gd._ownRanges[name] = range;
  const data = changed.map((i) => Object.fromEntries(MOVING.filter((k) => k in traces[i]).map((k) => [k, traces[i][k]])));
  const move = Plotly.animate(gd, { data, traces: changed, layout: ranges },
    { transition: { duration: 0 }, frame: { duration: 0, redraw: false }, mode: "immediate" })
    .catch(() => {}) // rejected when a newer move interrupts it: that one draws
    .finally(() => { if (moves.get(gd) === move) moves.delete(gd); });
  moves.set(gd, move);
  return move;
}

// New ranges `axes` ({name: [lo, hi]}; those of `ranges` set by this module) drawn in place with
// every line on them (inplace_axis.js).
function axesInPlace(gd, axes, ranges, changed, traces) {
  if (!moveAxesInPlace(gd, axes, changed, (indices) => drawInPlace(gd, indices, traces))) return false;
  for (const name of Object.keys(ranges)) gd._ownRanges[name] = axes[name];
  gd._inPlace = true;
  return true;
}

function inPlace(gd, changed, traces) {
  if (moves.has(gd) || !drawInPlace(gd, changed, traces)) return false;
  gd._inPlace = true; // autorange extremes are plotly's, from an older drawing (see onRerange)
  return true;
}

// Draw the new values of `traces[i]`, i in `changed` (only y and customdata differ), straight into
// the plot's paths (inplace.js) when no y axis needs a new range; returns whether it did.
export function moveInPlace(gd, traces, changed) {
  if (!gd._fullLayout) return false;
  const ranges = rangeUpdates(gd._fullLayout, gd.layout, traces, gd._ownRanges || {});
  return ranges !== null && !Object.keys(ranges).length && inPlace(gd, changed, traces);
}

// Call `redraw()` when plotly ranges the plot `gd` anew itself (an autoscale, a double click, a resize)
// after values were drawn in place (`gd._inPlace`): plotly's autorange extremes are from an older
// drawing then. Registered once per plot element.
export function onRerange(gd, redraw) {
  if (gd.__onRerange) return;
  gd.__onRerange = true;
  gd.on("plotly_relayout", (ev) => {
    if (gd._inPlace && ev && Object.keys(ev).some((k) => k === "autosize" || k.endsWith("autorange"))) redraw();
  });
}

// plot element -> the promise of the move plotly is drawing (its transition runs in the next frames)
const moves = new WeakMap();

// Whether plotly is still drawing a move of `gd`.
export const moving = (gd) => moves.has(gd);

// Run `draw()` (a Plotly.react, a resize, a relayout) once the move being drawn in `gd` is done: the
// move's frame would otherwise reach for elements the drawing has replaced. Returns null when `draw`
// ran at once, else the promise of its run.
export function afterMove(gd, draw) {
  const move = moves.get(gd);
  if (!move) { draw(); return null; }
  return move.then(() => draw());
}
