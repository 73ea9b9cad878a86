// An axis given a new range without plotly drawing the figure anew: its tick labels, grid lines
// and zero line written where plotly would draw them, and every line on it drawn again
// (inplace.js). Plotly.animate of a new y range runs its defaults and calc passes over the whole
// figure and a transition (40-75 ms a step for the torque plot on a busy machine); this costs
// about a millisecond.
//
// The ticks are plotly's own choice for a linear axis in its auto mode (axes.js of plotly.js:
// prepTicks, autoTicks, tickFirst, calcTicks, numFormat): about one per 40 px along a y axis,
// 80 px along an x axis, spaced 1, 2 or 5 times a power of ten, labelled to two digits past the
// spacing's largest digit, trailing zeros dropped. Before anything is written, the ticks this
// module gives the range drawn are checked against the ones plotly drew there (values and texts):
// an axis formatted otherwise is left to plotly. It is also left to plotly when the new labels
// would move the layout: a y axis whose widest label changes width (its margin and title move with
// it), labels reaching past the margins, x labels that would overlap (plotly turns them), labels
// with an exponent or a unit prefix.

const finite = (v) => typeof v === "number" && Number.isFinite(v);
const MINUS = "\u2212";

// plotly's Lib.roundUp: the first of the ascending `set` above `v` (its last when none is)
function roundUp(v, set) {
  let lo = 0, hi = set.length - 1;
  for (let n = 0; lo < hi && n++ < 100;) {
    const mid = Math.floor((lo + hi) / 2);
    if (set[mid] <= v) lo = mid + 1; else hi = mid;
  }
  return set[lo];
}

// plotly's Lib.increment: x + delta without the floating-point tail of the sum
function increment(x, delta) {
  const inv = 1 / Math.abs(delta);
  let out = inv > 1 ? (inv * x + inv * delta) / inv : x + delta;
  if (String(out).length > 16 && String(out).length >= String(delta).length + String(x).length) {
    const p = parseFloat(out).toPrecision(12);
    if (p.indexOf("e+") === -1) out = +p;
  }
  return out;
}

// plotly's Lib.numSeparate: the decimal point and thousands separator of `separators`
function separate(text, separators) {
  const [int, dec] = text.split(".");
  let head = int;
  const thousands = separators.charAt(1);
  if (thousands && (dec !== undefined || head.length > 4)) {
    while (/(\d+)(\d{3})/.test(head)) head = head.replace(/(\d+)(\d{3})/, `$1${thousands}$2`);
  }
  return dec === undefined ? head : head + separators.charAt(0) + dec;
}

// A tick label as plotly writes it with no exponent (numFormat), or null where it would use one.
function label(v, round, separators) {
  const e = 10 ** -round / 2;
  let a = Math.abs(v), text;
  if (a < e) return "0";
  a += e;
  if (round === 0) text = String(Math.floor(a));
  else if (round < 0) text = String(Math.round(a)).slice(0, round) + "0".repeat(-round);
  else {
    text = String(a);
    if (/e/i.test(text)) return null;
    const dp = text.indexOf(".") + 1;
    if (dp) text = text.slice(0, dp + round).replace(/\.?0+$/, "");
  }
  return (v < 0 ? MINUS : "") + separate(text, separators);
}

// The ticks plotly gives the linear axis `ax` (auto mode) over `range`: {dtick, round, vals: [{x,
// text}]}, or null when their labels would carry an exponent.
export function autoTicks(ax, range) {
  const [r0, r1] = range, span = Math.abs(r1 - r0), rev = r1 < r0;
  if (!(span > 0) || !Number.isFinite(span)) return null;
  const nt = Math.min(9, Math.max(4, ax._length / (ax._id.charAt(0) === "y" ? 40 : 80))) + 1;
  const rough = span / nt, base = 10 ** Math.floor(Math.log(rough) / Math.LN10);
  const dtick = base * roundUp(rough / base, [2, 5, 10]);
  const round = 2 - Math.floor(Math.log(dtick) / Math.LN10 + 0.01);
  const maxend = Math.max(Math.abs(r0), Math.abs(r1));
  if (Math.abs(Math.floor(Math.log(maxend) / Math.LN10 + 0.01)) > (ax.minexponent ?? 3)) return null;
  const pad = (r1 - r0) * 1e-4, start = r0 - pad, end = r1 + pad;
  const vals = [];
  let prev = null;
  for (let x = (rev ? Math.floor : Math.ceil)(start / dtick) * dtick; rev ? x >= end : x <= end;
    x = increment(x, rev ? -dtick : dtick)) {
    if (vals.length > Math.max(1000, ax._length) || x === prev) break;
    prev = x;
    const text = label(x, round, ax._separators);
    if (text === null) return null;
    vals.push({ x, text });
  }
  return { dtick, round, vals };
}

// Whether plotly drew the axis with what this module would write: the features below left out, and
// the ticks of the range drawn equal to autoTicks's.
function drawnAlike(fl, ax) {
  if (ax.type !== "linear" || ax.tickmode !== "auto" || ax.nticks || ax.ticks || !ax.showticklabels
      || !ax.visible || ax.tickformat || (ax.exponentformat ?? "B") !== "B" || ax.tickprefix || ax.ticksuffix
      || ax.ticklabelstep > 1 || ax.ticklabelmode === "period" || ax.rangebreaks?.length || ax.labelalias
      || (ax.minor && (ax.minor.ticks || ax.minor.showgrid)) || ax.ticklabelindex || ax.tickson === "boundaries"
      || ax.showdividers || ax._minDtick > 0 || (ax.ticklabelposition ?? "outside") !== "outside"
      || ax.ticklabelshift || ax.ticklabelstandoff || ax.separatethousands || ax.mirror || ax.showline
      || ax.anchor === "free" || ax.autoshift || ax.overlaying || ax.matches || ax.scaleanchor
      || String(ax.ticklabeloverflow || "").includes("domain") || typeof ax.setScale !== "function"
      || typeof ax._separators !== "string" || ax._separators.charAt(0) !== ".") return false;
  if ((ax._tickAngles || {})[`${ax._id}tick`] !== 0) return false; // labels turned by plotly
  // no other axis overlays it or matches it, no axis line (one at zero hides the zero line)
  for (const [name, other] of Object.entries(fl)) {
    if (!/^[xy]axis\d*$/.test(name) || !other) continue;
    if (other.showline || other.overlaying === ax._id || other.matches === ax._id || other.scaleanchor === ax._id) return false;
  }
  const now = autoTicks(ax, ax.range), drawn = ax._vals;
  const tol = Math.abs(ax.range[1] - ax.range[0]) * 1e-9;
  return Boolean(now && Array.isArray(drawn) && drawn.length === now.vals.length
    && now.vals.every((t, i) => Math.abs(t.x - drawn[i].x) <= tol && t.text === drawn[i].text));
}

let measurer = null;
// The widths [px] of `labels` in `font` ({family, size, weight}), measured on a canvas (no layout).
export function textWidths(labels, font) {
  measurer ||= document.createElement("canvas").getContext("2d");
  measurer.font = `${font.weight === "bold" ? "bold " : ""}${font.size}px ${font.family}`;
  return labels.map((s) => measurer.measureText(s).width);
}

// Whether plotly would lay the figure out as drawn with the labels `vals` on `ax` (its scale set
// to the new range) instead of `drawn` (at `drawnAt`, their pixel positions along the axis).
// Plotly's automargin pushes a margin by what a label reaches past it, plus PUSH_PAD: the labels may
// not reach so far that a push would change a margin, neither the new ones nor the ones drawn (whose
// push would go).
const PUSH_PAD = 12; // plotly's Plots.autoMargin pad [px]
const SIDES = { width: "lr", height: "tb", left: "l", right: "r", top: "t", bottom: "b" };

// The margins the labels of `ax` may push: {l, r, t, b} (automargin true, or its flags: "height", ...).
function pushed(ax, fl) {
  if (!ax.automargin || fl.margin?.autoexpand === false) return {};
  const flags = ax.automargin === true ? "lrtb" : String(ax.automargin).split("+").map((f) => SIDES[f] || "").join("");
  return Object.fromEntries([...flags].map((c) => [c, true]));
}
function keepsLayout(fl, ax, vals, drawn, drawnAt) {
  const font = ax.tickfont, y = ax._id.charAt(0) === "y";
  if (!font || !font.size) return false;
  const w = textWidths(vals.map((t) => t.text), font), w0 = textWidths(drawn.map((t) => t.text), font);
  const at = vals.map((t) => ax.l2p(t.x));
  const sides = pushed(ax, fl), s = fl._size, len = ax._length;
  if (y) {
    if (!ax.automargin) return true;
    // the widest label sets the left margin and the title's place; a label near an end reaches past
    // it by at most a line's height
    if (Math.abs(Math.max(0, ...w) - Math.max(0, ...w0)) > 0.01) return false;
    const near = (ps) => ps.some((p) => p < font.size || p > len - font.size);
    return !(near(at) || near(drawnAt)) || Math.min(sides.t ? s.t : Infinity, sides.b ? s.b : Infinity) > font.size + PUSH_PAD + 1;
  }
  // x labels: plotly turns them when two neighbours' boxes [p - w/2, p + w/2 + 2] touch (2 px to spare)
  for (let i = 0; i + 1 < vals.length; i++) if (at[i + 1] - w[i + 1] / 2 - (at[i] + w[i] / 2 + 2) <= 2) return false;
  // what a label reaches past the left and the right end of the axis pushes that side's margin
  const fits = (ps, ws) => ps.every((p, i) => (!sides.l || ws[i] / 2 - p + PUSH_PAD + 1 < s.l)
    && (!sides.r || p + ws[i] / 2 - len + PUSH_PAD + 1 < s.r));
  return fits(at, w) && fits(drawnAt, w0);
}

// The elements of `layer` matching `selector`, as many as `n`: the ones drawn, copies of the last
// of them added, the rest removed. Null when there is none to copy.
function resized(layer, selector, n) {
  const els = layer ? [...layer.querySelectorAll(selector)] : [];
  if (n > els.length && !els.length) return null;
  return () => {
    for (let k = els.length; k < n; k++) els.push(layer.appendChild(els[k - 1].cloneNode(true)));
    els.splice(n).forEach((el) => el.remove());
    return els;
  };
}

// The function that writes the axis `ax`, its scale already set to the new range, with the ticks
// `ticks` (autoTicks): labels, grid lines in every subplot it spans, zero line; null when plotly
// must draw it.
function axisWrites(gd, fl, ax, ticks, drawnAt) {
  const id = ax._id, y = id.charAt(0) === "y", vals = ticks.vals;
  if (!keepsLayout(fl, ax, vals, ax._vals, drawnAt)) return null;
  const pos = (v) => ax._offset + ax.l2p(v);
  const move = (v) => (y ? `translate(0,${pos(v)})` : `translate(${pos(v)},0)`);
  const old = ax._vals[0] || {};
  const datum = (t) => ({ ...old, x: t.x, text: t.text });
  const plan = [];
  const layer = fl._plots[ax._mainSubplot]?.[`${id.charAt(0)}axislayer`]?.node();
  const groups = layer ? [...layer.querySelectorAll(`:scope > g.${id}tick`)] : [];
  if (groups.some((g) => { const t = g.querySelector("text"); return !t || t.children.length || t.style.display === "none"; })) return null;
  const labels = resized(layer, `:scope > g.${id}tick`, vals.length);
  if (!labels) return null;
  plan.push(() => labels().forEach((g, k) => {
    const text = g.querySelector("text"), d = datum(vals[k]);
    text.textContent = vals[k].text;
    text.setAttribute("data-unformatted", vals[k].text);
    text.setAttribute("transform", move(vals[k].x));
    g.__data__ = d;
    text.__data__ = d;
  }));
  // grid lines: ticks more than a pixel inside the ends, but for the one under a zero line
  const zero = ax.zeroline && ax.range[0] * ax.range[1] <= 0;
  let grid = ax.showgrid ? vals.filter((t) => ax.l2p(t.x) > 1 && ax.l2p(t.x) < ax._length - 1) : [];
  if (zero) { const i = grid.findIndex((t) => Math.abs(t.x) < ticks.dtick / 100); if (i >= 0) grid = grid.filter((_, k) => k !== i); }
  const seen = new Set();
  for (const sp of ax._subplotsWith || []) {
    const plot = fl._plots[sp], counter = plot?.[`${y ? "x" : "y"}axis`];
    if (!plot || !counter || seen.has(counter._mainAxis?._id)) continue;
    seen.add(counter._mainAxis?._id);
    const lines = resized(plot.gridlayer?.select(`.${id}`)?.node(), `path.${id}grid`, grid.length);
    const zl = (ax.zerolinelayer === "above traces" ? plot.zerolinelayerAbove : plot.zerolinelayer)?.node();
    const zeroPath = zl?.querySelector(`path.${id}zl`);
    if (!lines || (zero && !zeroPath)) return null;
    plan.push(() => {
      lines().forEach((el, k) => { el.setAttribute("transform", move(grid[k].x)); el.__data__ = datum(grid[k]); });
      if (zero) zeroPath.setAttribute("transform", move(0));
      else zeroPath?.remove();
    });
  }
  return () => {
    for (const write of plan) write();
    Object.assign(ax, { dtick: ticks.dtick, tick0: 0, _tickround: ticks.round, _tmin: vals[0]?.x, _tmax: vals.at(-1)?.x });
    ax._vals = vals.map(datum);
    ax._gridVals = grid.map(datum);
  };
}

// Give the axes `ranges` ({yaxis2: [lo, hi], ...}) of the plot `gd` their new ranges in place and
// draw every trace on them (and the traces `changed`) with `draw(indices)` (inplace.js's drawInPlace,
// which writes nothing when it returns false). Returns whether it did; false having changed nothing.
export function moveAxesInPlace(gd, ranges, changed, draw) {
  const fl = gd._fullLayout, names = Object.keys(ranges);
  if (!fl || !fl._plots || !fl._size || !gd._fullData) return false;
  const axes = names.map((n) => fl[n]);
  if (axes.some((ax) => !ax || !drawnAlike(fl, ax))) return false;
  const ids = new Set(axes.map((ax) => ax._id));
  const refs = (m) => ids.has(m.xref) || ids.has(m.yref);
  if ((fl.shapes || []).some(refs) || (fl.annotations || []).some(refs) || (fl.images || []).some(refs)) return false;
  const on = (fd) => ids.has(fd.xaxis) || ids.has(fd.yaxis);
  if ((gd._fullData || []).some((fd) => on(fd) && fd.visible === true && fd.type !== "scatter")) return false;
  const saved = axes.map((ax) => ({ range: ax.range.slice(), at: ax._vals.map((t) => ax.l2p(t.x)) }));
  const restore = () => axes.forEach((ax, k) => { ax.range = saved[k].range; ax.setScale(); });
  const writes = [];
  axes.forEach((ax, k) => { ax.range = ranges[names[k]].slice(); ax.setScale(); });
  for (const [k, ax] of axes.entries()) {
    const ticks = autoTicks(ax, ax.range);
    const write = ticks && axisWrites(gd, fl, ax, ticks, saved[k].at);
    if (!write) { restore(); return false; }
    writes.push(write);
  }
  // the lines on the axes, but those with nothing drawn (a legend entry with no point)
  const drawn = (fd) => Array.from(fd.y || [], (v, j) => finite(v) && finite(fd.x?.[j])).some(Boolean);
  const traces = new Set(changed);
  for (const fd of gd._fullData) if (on(fd) && fd.visible === true && drawn(fd)) traces.add(fd.index);
  if (!draw([...traces].sort((a, b) => a - b))) { restore(); return false; }
  for (const write of writes) write();
  axes.forEach((ax, k) => {
    const range = ranges[names[k]].slice();
    Object.assign(ax, { autorange: false, _r: range.slice(), _rl: range.slice() });
    gd.layout[names[k]] = Object.assign(gd.layout[names[k]] || {}, { range, autorange: false });
    if (ax._input && ax._input !== gd.layout[names[k]]) Object.assign(ax._input, { range, autorange: false });
  });
  return true;
}
