// A horizontal bar chart's new lengths written straight into the SVG plotly drew (the tornado of the
// sensitivity card, which follows every slider step): a Plotly.react of its bars costs 13-18 ms a step,
// moving a dozen bars and their labels well under one.
//
// Only a chart drawn as plotly drew it the last time (same bars, names, colours and layout) whose bar
// lengths, value labels and hover data change is drawn here, and only while the range plotly chose
// holds it: every bar inside it, each label (outside its bar) no further left than the plot area and
// the labels of plotly's own drawing and no further right than the right margin (a bar that grows
// takes its label into it, as plotly draws a label past the axes on a fixed range), the bars
// spanning at least half the range (else plotly's
// autorange would draw them much larger). Then each bar's path is moved along the value axis, each
// label rewritten and set beside the bar's new end at the distance plotly left, and plotly's records
// (values, labels, hover data, calcdata) follow, so hover, a resize and an export show the new values.
// Bars that change places (the tornado's order follows |value|) or sign are moved alike when only the
// order of the same categories, the bars' colours and their values change, no bar has a pattern, and
// the category labels are plain text: each slot's bar, colour, value label and category label are
// written anew, and the axis's categories follow (hover, a resize and plotly's next drawing keep them).
// Anything else returns false, having changed nothing.

import { SHRINK, structureKey } from "./redraw.js";
import { finite, isData, px, sameValues } from "./inplace.js";
// plotly's drawing (its full layout, made anew by each Plotly.react) -> how far its labels may reach [px]
const drawnReach = new WeakMap();
const EDGE_PX = 4; // a label stays this far inside the figure's right edge

// The bar chart `gd` (drawn from `before` = {traces, layout}) moved to `traces`, `layout`; true when done.
export function moveBarsInPlace(gd, before, traces, layout) {
  const fl = gd._fullLayout, full = gd._fullData, calc = gd.calcdata;
  if (!before || !fl || !full || !calc || traces.length !== 1 || full.length !== 1 || before.traces.length !== 1) return false;
  const fd = full[0], cd = calc[0], t = traces[0];
  const reordered = structureKey(before.traces, before.layout) !== structureKey(traces, layout);
  if (reordered && !sameBarsElsewhere(gd, before, traces, layout)) return false;
  if (fd.type !== "bar" || fd.orientation !== "h" || fd.visible !== true || cd[0]?.trace !== fd) return false;
  if (!isData(t.x) || !(reordered || sameValues(t.y, fd.y)) || t.x.length !== cd.length || fd.base !== undefined) return false;
  if ((fd.marker?.cornerradius ?? 0) !== 0 || fd.textposition !== "outside" || cd.some((d) => d.b !== 0)) return false;
  const xa = fl.xaxis, s = fl._size;
  if (!xa || xa.type !== "linear" || !xa.range || xa.range[0] >= xa.range[1]) return false;
  const [r0, r1] = xa.range;
  let lo = 0, hi = 0;
  for (const v of t.x) {
    if (!finite(v)) return false;
    lo = Math.min(lo, v);
    hi = Math.max(hi, v);
  }
  if (lo < r0 || hi > r1 || hi - lo < SHRINK * (r1 - r0)) return false;
  const points = [...gd.querySelectorAll(".barlayer .trace.bars .point")];
  if (points.length !== cd.length) return false;
  const base = px(xa, 0);
  const writes = [], labels = [];
  for (let j = 0; j < cd.length; j++) {
    const di = cd[j], v = t.x[j], bar = points[j].querySelector("path"), label = points[j].querySelector("text.bartext");
    // a bar whose value changes sign (its colour too: a new structure) has its label on the other side
    if (!bar || v === 0 || (!reordered && Math.sign(v) !== Math.sign(di.s))) return false;
    const end = px(xa, v);
    const drawn = /^M([-\d.]+),([-\d.]+)V([-\d.]+)H([-\d.]+)V([-\d.]+)Z$/.exec(bar.getAttribute("d") || "");
    if (!drawn || !Number.isFinite(end)) return false;
    const [, , y0, y1, wasEnd] = drawn;
    writes.push(() => bar.setAttribute("d", `M${base},${y0}V${y1}H${end}V${y0}Z`));
    const text = t.text?.[j];
    if (!label) {
      if (text) return false;
      continue;
    }
    const at = /^translate\(([-\d.e]+),([-\d.e]+)\)$/.exec(label.getAttribute("transform") || "");
    if (!at || typeof text !== "string" || /[<&\n]/.test(text)) return false;
    // the distance plotly left between the bar's end and its label
    const half = label.getComputedTextLength() / 2, cx = Number(at[1]), side = Math.sign(v);
    labels.push({ label, text, was: label.textContent, side, gap: Math.sign(di.s) * (cx - Number(wasEnd)) - half, end,
                  y: at[2], left: cx - half, right: cx + half });
  }
  // the labels' new widths, measured with their new texts (all written first: one layout), written back
  // when one of them would stand further out than that
  if (!drawnReach.has(fl)) {
    drawnReach.set(fl, [Math.min(0, ...labels.map((l) => l.left)),
                        Math.max(s.w + s.r - EDGE_PX, ...labels.map((l) => l.right))]);
  }
  const [left, right] = drawnReach.get(fl);
  for (const l of labels) if (l.text !== l.was) l.label.textContent = l.text;
  for (const l of labels) {
    const width = l.label.getComputedTextLength();
    l.cx = l.end + l.side * (l.gap + width / 2);
    if (!(l.cx - width / 2 >= left - 0.5 && l.cx + width / 2 <= right + 0.5)) {
      for (const m of labels) m.label.textContent = m.was;
      return false;
    }
  }
  for (const { label, text, cx, y } of labels) {
    writes.push(() => {
      label.setAttribute("data-unformatted", text);
      label.setAttribute("transform", `translate(${cx},${y})`);
    });
  }
  if (reordered) writes.push(...slotWrites(gd, points, t));
  for (const w of writes) w();
  for (let j = 0; j < cd.length; j++) {
    const di = cd[j], v = t.x[j];
    di.s = di.s1 = di.x = v;
    if (t.text) di.tx = t.text[j];
  }
  const moved = { x: t.x, text: t.text, customdata: t.customdata };
  if (reordered) Object.assign(moved, { y: t.y });
  for (const [k, v] of Object.entries(moved)) {
    if (v === undefined) continue;
    fd[k] = v;
    if (fd._input) fd._input[k] = v;
  }
  return true;
}

// Whether the chart `before` and the one of `traces`, `layout` differ only in the order of the same
// categories (y, the axis's category array) and in the bars' colours, with no patterns, and the
// category labels drawn are plain text (they are rewritten in place).
function sameBarsElsewhere(gd, before, traces, layout) {
  const t = traces[0], was = before.traces[0];
  const bare = (tr, lay) => {
    const { pattern, ...marker } = tr.marker || {};
    const shapes = pattern?.shape;
    if (pattern && !(Array.isArray(shapes) ? shapes.every((x) => !x) : !shapes)) return null;
    const { categoryarray, ...yaxis } = lay.yaxis || {};
    return structureKey([{ ...tr, y: tr.y?.length, marker: { ...marker, color: undefined } }], { ...lay, yaxis });
  };
  const a = bare(was, before.layout), b = bare(t, layout);
  if (a === null || a !== b || !isData(t.y) || !Array.isArray(t.marker?.color)) return false;
  const cats = gd._fullLayout.yaxis?._categories;
  if (!Array.isArray(cats) || cats.length !== t.y.length || new Set(t.y).size !== t.y.length) return false;
  if ([...cats].sort().join("\n") !== [...t.y].sort().join("\n")) return false;
  if (JSON.stringify(layout.yaxis?.categoryarray) !== JSON.stringify(t.y)) return false;
  return tickLabels(gd) !== null;
}

// The category labels drawn on the y axis, by category (null when one is not plain text).
function tickLabels(gd) {
  const out = new Map();
  for (const text of gd.querySelectorAll(".yaxislayer-above .ytick text")) {
    const name = text.getAttribute("data-unformatted");
    if (name === null || text.childElementCount || text.textContent !== name) return null;
    out.set(name, text);
  }
  return out;
}

// Writes that put the bars of `t` into the slots (categories) drawn: each slot's colour and category
// label, and the axis's categories and the trace's colours in plotly's records.
function slotWrites(gd, points, t) {
  const fl = gd._fullLayout, fd = gd._fullData[0], cd = gd.calcdata[0], ya = fl.yaxis;
  const ticks = tickLabels(gd), cats = [...ya._categories], color = t.marker.color;
  return [() => {
    for (let j = 0; j < cats.length; j++) {
      const tick = ticks.get(cats[j]);
      if (tick && cats[j] !== t.y[j]) {
        tick.textContent = t.y[j];
        tick.setAttribute("data-unformatted", t.y[j]);
      }
      if (cd[j].mc !== color[j]) points[j].querySelector("path").style.fill = color[j];
      cd[j].mc = cd[j].mcc = color[j];
    }
    ya._categories = [...t.y];
    ya._categoriesMap = Object.fromEntries(t.y.map((c, j) => [c, j]));
    ya.categoryarray = [...t.y];
    if (gd.layout.yaxis) gd.layout.yaxis.categoryarray = [...t.y];
    fd.marker.color = color;
    if (fd._input?.marker) fd._input.marker = { ...fd._input.marker, color };
  }];
}
