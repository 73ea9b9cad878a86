// Drawing a slider step's new values straight into the SVG plotly made, when nothing else about the
// plot changes: same traces, same styles, the axes keeping their ranges. Plotly.animate would still
// run its defaults and calc passes over the whole figure, a transition frame and a timer (about
// 20 ms a step for the torque plot), and a Plotly.react of a heatmap 50-100 ms; writing the `d`
// attribute of each line and fill, the position of each marker and the pixels of a heatmap's image
// costs about a millisecond, and the browser then paints one frame.
//
// Only the simplest traces take this path: scatter lines (linear segments, no text or error bars;
// with gaps where nothing is filled), scatter markers of one size and angle, over linear or log
// axes, filled to nothing or to the previous line (`tonexty`); heatmaps drawn pixel per brick
// (`zsmooth: "fast"`) on a given colour range. The y values may change, and the x values where the
// axis has a fixed range, and a heatmap's z, its colour range and its colour bar's ticks
// (inplace_heatmap.js). Anything else is left to plotly (returns false).
// Plotly's own records are updated alongside (the traces' values and customdata, the calcdata
// read by hover), so hover shows the new values; what only a full pass recomputes (the autorange
// extremes) is made right by a full drawing when the plot is autoscaled or resized (cards.js).

import { paintHeatmap } from "./inplace_heatmap.js";

const LINEAR_OR_LOG = new Set(["linear", "log"]);
// the positions of shapes and annotations that moveMarksInPlace may move
export const SHAPE_AT = ["x0", "x1", "y0", "y1"], NOTE_AT = ["x", "y"];
export const finite = (v) => typeof v === "number" && Number.isFinite(v);
const gap = (x, y) => !finite(x) || !finite(y);
export const isData = (v) => Array.isArray(v) || ArrayBuffer.isView(v);

function plain(fd) {
  if (!fd || fd.type !== "scatter" || fd.visible !== true || fd.error_x?.visible || fd.error_y?.visible) return false;
  if (fd.mode === "markers") {
    // (a point plotly hid outside the axes or turned toward its neighbour is plotly's to draw)
    const m = fd.marker || {};
    return !Array.isArray(m.size) && !Array.isArray(m.angle) && !Array.isArray(m.symbol) && fd.fill === "none"
      && fd.cliponaxis !== false && (m.angleref ?? "up") === "up";
  }
  return fd.mode === "lines" && (fd.line?.shape ?? "linear") === "linear"
    && (fd.fill === "none" || fd.fill === "tonexty") && !fd._ownFill && !fd.stackgroup;
}

// a value's position along an axis [px, to a hundredth]
export const px = (ax, v) => Math.round(ax.c2p(v) * 100) / 100;

// The line path in the plot area's pixels ("M x,y L x,y ..."), reversed when `rev`, or null when a
// value is not finite (e.g. a value <= 0 on a log axis).
function path(x, y, xa, ya, rev) {
  const n = y.length, parts = new Array(n);
  for (let j = 0; j < n; j++) {
    if (gap(x[j], y[j])) return null;
    const p = px(xa, x[j]), q = px(ya, y[j]);
    if (!Number.isFinite(p) || !Number.isFinite(q)) return null;
    parts[rev ? n - 1 - j : j] = `${p},${q}`;
  }
  return "M" + parts.join("L");
}

// The paths of a line broken at its gaps, one per run of two or more points (plotly draws one
// `.js-line` each), or null when a run has a single point or a value has no pixel.
function segments(x, y, xa, ya) {
  const out = [];
  let run = [];
  const close = () => {
    if (run.length === 1) return false;
    if (run.length) out.push("M" + run.join("L"));
    run = [];
    return true;
  };
  for (let j = 0; j < y.length; j++) {
    if (gap(x[j], y[j])) { if (!close()) return null; continue; }
    const p = px(xa, x[j]), q = px(ya, y[j]);
    if (!Number.isFinite(p) || !Number.isFinite(q)) return null;
    run.push(`${p},${q}`);
  }
  return close() ? out : null;
}

// The fill element between `fd` and the line it fills to (plotly keeps it on the earlier trace).
const fillOf = (fd) => (fd.fill === "tonexty" && fd._prevtrace ? fd._prevtrace._nextFill : null);
const node = (sel) => (sel && typeof sel.node === "function" ? sel.node() : null);
const axes = (fl, fd) => [fl[`xaxis${fd.xaxis.slice(1)}`], fl[`yaxis${fd.yaxis.slice(1)}`]];

// Whether two (nested) arrays hold the same values.
export function sameValues(a, b) {
  if (a === b) return true;
  if (!isData(a) || !isData(b) || a.length !== b.length) return false;
  for (let i = 0; i < a.length; i++) {
    const u = a[i], v = b[i];
    if (u !== v && !(isData(u) && sameValues(u, v)) && !(Number.isNaN(u) && Number.isNaN(v))) return false;
  }
  return true;
}

// The new positions of a markers trace's points: [[element, transform]], or null.
function markerMoves(fd, cd, t, xa, ya) {
  const points = node(cd[0].node3)?.querySelectorAll("path.point");
  if (!points || points.length !== t.y.length) return null;
  const out = [];
  for (let j = 0; j < t.y.length; j++) {
    if (gap(t.x[j], t.y[j])) return null;
    const p = px(xa, t.x[j]), q = px(ya, t.y[j]);
    // plotly hides points outside the axes' ranges: those are its to draw
    if (!(p >= 0 && p <= xa._length && q >= 0 && q <= ya._length)) return null;
    out.push([points[j], `translate(${p},${q})`]);
  }
  return out;
}

// Draw `traces[i]` for each index of `changed` (only their x, y, z and customdata differ from what
// plotly drew) into the plot `gd`. Returns true when drawn, false (having changed nothing) otherwise.
export function drawInPlace(gd, changed, traces) {
  const full = gd._fullData, calc = gd.calcdata, fl = gd._fullLayout;
  if (!full || !calc || !fl || full.length !== traces.length) return false;
  const byIndex = new Map(full.map((fd) => [fd.index, fd]));
  const vals = new Map(); // fullData trace -> its new [x, y] values (the others draw as drawn)
  const work = [], writes = [];
  for (const i of changed) {
    const fd = byIndex.get(i), cd = calc[i], t = traces[i];
    if (!fd || !cd || cd[0]?.trace !== fd) return false;
    const [xa, ya] = axes(fl, fd);
    if (!xa || !ya || !LINEAR_OR_LOG.has(xa.type) || !LINEAR_OR_LOG.has(ya.type)) return false;
    if (fd.type === "heatmap") {
      // only z may move: the bricks stay where they are, hover's data with them
      const hover = !("customdata" in t) || sameValues(t.customdata, fd.customdata);
      if (!sameValues(t.x, fd.x) || !sameValues(t.y, fd.y) || !hover) return false;
      const paint = paintHeatmap(fd, cd, t, xa, ya, gd);
      if (!paint) return false;
      writes.push(paint);
      continue;
    }
    const xMoves = !sameValues(t.x, fd.x);
    if (!plain(fd) || cd.length !== t.y.length || !t.x || t.x.length !== t.y.length) return false;
    if (xMoves && xa.autorange !== false) return false; // the x axis would follow the data
    // a line may break at other points (its runs are drawn as the paths plotly made), a fill or a marker not
    const fixedGaps = fd.mode === "markers" || fd.fill !== "none" || fd._nexttrace;
    if (fixedGaps) for (let j = 0; j < cd.length; j++) if (gap(cd[j].x, cd[j].y) !== gap(t.x[j], t.y[j])) return false;
    if (fd.mode === "markers") {
      const moves = markerMoves(fd, cd, t, xa, ya);
      if (!moves) return false;
      writes.push(() => { for (const [el, tr] of moves) el.setAttribute("transform", tr); });
      work.push({ fd, cd, t });
      continue;
    }
    const lines = node(cd[0].node3)?.querySelectorAll(".js-line");
    const width = fd.line?.width ?? 2;
    if (!lines || (width > 0 && lines.length === 0)) return false;
    vals.set(fd, [t.x, t.y]);
    work.push({ fd, cd, t, xa, ya, lines, xMoves });
  }
  // every line a changed fill runs along: the changed traces and their neighbours in fill order
  const paths = new Map(), revs = new Map();
  const along = (fd, rev) => {
    const store = rev ? revs : paths;
    if (!store.has(fd)) {
      const [xa, ya] = axes(fl, fd);
      const [x, y] = vals.get(fd) ?? [fd.x, fd.y];
      store.set(fd, plain(fd) && fd.mode === "lines" ? path(x, y, xa, ya, rev) : null);
    }
    return store.get(fd);
  };
  const fillBetween = (lower, upper) => { // `upper` fills down to `lower`
    const el = node(lower._nextFill);
    if (!el || upper._prevtrace !== lower || upper.fill !== "tonexty") return false;
    const a = along(upper, false), b = along(lower, true);
    if (!a || !b) return false;
    writes.push(() => el.setAttribute("d", `${a}L${b.slice(1)}Z`));
    return true;
  };
  for (const { fd, xMoves, lines } of work) {
    if (!lines) continue;
    const filled = fillOf(fd) || (fd._nexttrace && !vals.has(fd._nexttrace));
    if (filled && xMoves) return false; // a fill's other edge keeps the old x
    if (fillOf(fd) && !fillBetween(fd._prevtrace, fd)) return false;
    if (fd._nexttrace && !vals.has(fd._nexttrace) && !fillBetween(fd, fd._nexttrace)) return false;
  }
  for (const w of work) {
    if (!w.lines || !w.lines.length) continue;
    const d = w.lines.length === 1 && !w.t.y.some((v, j) => gap(w.t.x[j], v))
      ? [along(w.fd, false)] : segments(w.t.x, w.t.y, w.xa, w.ya);
    if (!d || d.some((s) => !s)) return false;
    if (d.length === w.lines.length) writes.push(() => d.forEach((s, k) => w.lines[k].setAttribute("d", s)));
    // a line broken at other points into more or fewer runs than plotly drew: all of them in the
    // first path (one subpath each, drawn alike), the others empty
    else writes.push(() => w.lines.forEach((el, k) => el.setAttribute("d", k ? "" : d.join(""))));
  }
  // all checks passed: write the drawing, then plotly's records
  for (const write of writes) write();
  for (const { fd, cd, t } of work) {
    for (let j = 0; j < cd.length; j++) { // plotly's calcdata holds undefined at a gap
      const none = gap(t.x[j], t.y[j]);
      cd[j].x = none ? undefined : t.x[j];
      cd[j].y = none ? undefined : t.y[j];
    }
    fd.x = t.x;
    fd.y = t.y;
    if (fd._input) { fd._input.x = t.x; fd._input.y = t.y; }
    if ("customdata" in t) { fd.customdata = t.customdata; if (fd._input) fd._input.customdata = t.customdata; }
  }
  return true;
}

// Move the shapes and annotations of the plot `gd` to where `marks` ({shapes, annotations}, the same
// ones as drawn but for their positions) puts them, in plotly's SVG: a relayout of a shape's or an
// annotation's position recomputes the whole figure (its edit type includes calc). Rects and lines
// and annotations placed on the paper or on a linear or log axis, a position on an axis inside its
// range (plotly's autorange would otherwise grow to hold it); any other difference returns false,
// having changed nothing.

export function moveMarksInPlace(gd, marks) {
  const fl = gd._fullLayout, layout = gd.layout, s = fl?._size;
  if (!fl || !s || !layout) return false;
  // a position along x or y in the page's pixels, or NaN where this path cannot place it
  // (an annotation's position on a log axis is given as its log10, a shape's as the value)
  const at = (ref, v, letter, inRange = true, note = false) => {
    if (!Number.isFinite(v)) return NaN;
    if ((ref || "paper") === "paper") return letter === "x" ? s.l + s.w * v : s.t + s.h * (1 - v);
    if (!new RegExp(`^${letter}\\d*$`).test(ref)) return NaN;
    const ax = fl[`${letter}axis${ref.slice(1)}`];
    if (!ax || !LINEAR_OR_LOG.has(ax.type)) return NaN;
    const p = note ? ax.l2p(v) : ax.l2p(ax.d2l(v));
    return !inRange || (p >= -0.5 && p <= ax._length + 0.5) ? ax._offset + p : NaN;
  };
  // an annotation's shift along x or y from where plotly drew it
  // (plotly leaves an annotation it drew outside the axis range blank: both ends inside)
  const shift = (ref, v, drawn, letter) => (v === drawn ? 0 : at(ref, v, letter, true, true) - at(ref, drawn, letter, true, true));
  const writes = [];
  for (const key of ["shapes", "annotations"]) {
    const was = layout[key] || [], now = marks[key] || [], full = fl[key] || [];
    if (was.length !== now.length || full.length !== now.length) return false;
    const moving = key === "shapes" ? SHAPE_AT : NOTE_AT;
    for (let i = 0; i < now.length; i++) {
      const a = now[i], b = was[i];
      if (Object.keys(a).some((k) => !moving.includes(k) && JSON.stringify(a[k]) !== JSON.stringify(b[k]))) return false;
      if (moving.every((k) => a[k] === b[k])) continue;
      const moved = Object.fromEntries(moving.filter((k) => k in a).map((k) => [k, a[k]]));
      if (key === "shapes") {
        const el = gd.querySelector(`.shapelayer path[data-index="${i}"]`);
        if (!el || !["rect", "line"].includes(a.type)) return false;
        const [x0, x1] = [at(a.xref, a.x0, "x"), at(a.xref, a.x1, "x")];
        const [y0, y1] = [at(a.yref, a.y0, "y"), at(a.yref, a.y1, "y")];
        if (![x0, x1, y0, y1].every(Number.isFinite)) return false;
        const d = a.type === "rect" ? `M${x0},${y0}H${x1}V${y1}H${x0}Z` : `M${x0},${y0}L${x1},${y1}`;
        writes.push(() => { el.setAttribute("d", d); Object.assign(b, moved); Object.assign(full[i], moved); });
      } else {
        const el = gd.querySelector(`.annotation[data-index="${i}"]`);
        if (!el) return false;
        // moved by the offset from where plotly drew it (a new element: at the layout's position)
        if (el.__drawnAt === undefined) el.__drawnAt = { x: full[i].x, y: full[i].y };
        const dx = shift(a.xref, a.x, el.__drawnAt.x, "x"), dy = shift(a.yref, a.y, el.__drawnAt.y, "y");
        if (!Number.isFinite(dx) || !Number.isFinite(dy)) return false;
        writes.push(() => { el.setAttribute("transform", `translate(${dx},${dy})`); Object.assign(b, moved); Object.assign(full[i], moved); });
      }
    }
  }
  for (const w of writes) w();
  return true;
}
