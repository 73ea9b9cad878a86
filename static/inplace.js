// Drawing a slider step's new y values straight into the SVG paths plotly made, when nothing else
// about the plot changes: same traces, same x, the y axes keeping their ranges. Plotly.animate
// would still run its defaults and calc passes over the whole figure, a transition frame and a
// timer (about 20 ms a step for the torque plot); writing the `d` attribute of each line and of
// the fills between lines costs about a millisecond, and the browser then paints one frame.
//
// Only the simplest traces take this path: scatter lines (linear segments, no markers, text or
// error bars) over linear or log axes, filled to nothing or to the previous line (`tonexty`), with finite
// values and one calcdata point per value. Anything else is left to plotly (returns false).
// Plotly's own records are updated alongside (the traces' y and customdata, the calcdata points
// read by hover), so hover shows the new values; what only a full pass recomputes (the autorange
// extremes) is made right by a full drawing when the plot has been still a moment (cards.js).

const LINEAR_OR_LOG = new Set(["linear", "log"]);
const finite = (v) => typeof v === "number" && Number.isFinite(v);

function plain(fd) {
  return fd && fd.type === "scatter" && fd.visible === true && fd.mode === "lines"
    && (fd.line?.shape ?? "linear") === "linear" && !fd.error_x?.visible && !fd.error_y?.visible
    && (fd.fill === "none" || fd.fill === "tonexty") && !fd._ownFill && !fd.stackgroup;
}

// The trace's line path in the plot area's pixels ("M x,y L x,y ..."), reversed when `rev`, or null
// when a value is not finite.
function path(x, y, xa, ya, rev) {
  const n = y.length, parts = new Array(n);
  for (let j = 0; j < n; j++) {
    const xv = x[j], yv = y[j];
    if (!finite(xv) || !finite(yv)) return null;
    const px = Math.round(xa.c2p(xv) * 100) / 100, py = Math.round(ya.c2p(yv) * 100) / 100;
    if (!Number.isFinite(px) || !Number.isFinite(py)) return null; // e.g. a value <= 0 on a log axis
    parts[rev ? n - 1 - j : j] = `${px},${py}`;
  }
  return "M" + parts.join("L");
}

// The fill element between `fd` and the line it fills to (plotly keeps it on the earlier trace).
const fillOf = (fd) => (fd.fill === "tonexty" && fd._prevtrace ? fd._prevtrace._nextFill : null);
const node = (sel) => (sel && typeof sel.node === "function" ? sel.node() : null);

// Draw `traces[i]` for each index of `changed` (only their y and customdata differ from what plotly
// drew) into the plot `gd`. Returns true when drawn, false (having changed nothing) otherwise.
export function drawInPlace(gd, changed, traces) {
  const full = gd._fullData, calc = gd.calcdata, fl = gd._fullLayout;
  if (!full || !calc || !fl || full.length !== traces.length) return false;
  const byIndex = new Map(full.map((fd) => [fd.index, fd]));
  const ys = new Map(); // fullData trace -> its y values to draw (new or as drawn)
  const work = [];
  for (const i of changed) {
    const fd = byIndex.get(i), cd = calc[i], t = traces[i];
    if (!plain(fd) || !cd || cd[0]?.trace !== fd || cd.length !== t.y.length) return false;
    const xa = fl[`xaxis${fd.xaxis.slice(1)}`], ya = fl[`yaxis${fd.yaxis.slice(1)}`];
    if (!xa || !ya || !LINEAR_OR_LOG.has(xa.type) || !LINEAR_OR_LOG.has(ya.type)) return false;
    const lines = node(cd[0].node3)?.querySelectorAll(".js-line");
    const width = fd.line?.width ?? 2;
    if (!lines || lines.length > 1 || (width > 0 && lines.length !== 1)) return false;
    ys.set(fd, t.y);
    work.push({ fd, cd, t, xa, ya, line: lines[0] || null });
  }
  // every line a changed fill runs along: the changed traces and their neighbours in fill order
  const paths = new Map(), revs = new Map();
  const along = (fd, rev) => {
    const store = rev ? revs : paths;
    if (!store.has(fd)) {
      const xa = fl[`xaxis${fd.xaxis.slice(1)}`], ya = fl[`yaxis${fd.yaxis.slice(1)}`];
      store.set(fd, plain(fd) ? path(fd.x, ys.get(fd) ?? fd.y, xa, ya, rev) : null);
    }
    return store.get(fd);
  };
  const fills = []; // [element, d]
  const fillBetween = (lower, upper) => { // `upper` fills down to `lower`
    const el = node(lower._nextFill);
    if (!el || upper._prevtrace !== lower || upper.fill !== "tonexty") return false;
    const a = along(upper, false), b = along(lower, true);
    if (!a || !b) return false;
    fills.push([el, `${a}L${b.slice(1)}Z`]);
    return true;
  };
  for (const { fd } of work) {
    if (fillOf(fd) && !fillBetween(fd._prevtrace, fd)) return false;
    if (fd._nexttrace && !ys.has(fd._nexttrace) && !fillBetween(fd, fd._nexttrace)) return false;
  }
  const lines = [];
  for (const w of work) {
    if (!w.line) continue;
    const d = along(w.fd, false);
    if (!d) return false;
    lines.push([w.line, d]);
  }
  // all checks passed: write the drawing, then plotly's records
  for (const [el, d] of lines) el.setAttribute("d", d);
  for (const [el, d] of fills) el.setAttribute("d", d);
  for (const { fd, cd, t } of work) {
    for (let j = 0; j < cd.length; j++) cd[j].y = t.y[j];
    fd.y = t.y;
    if (fd._input) fd._input.y = t.y;
    if ("customdata" in t) { fd.customdata = t.customdata; if (fd._input) fd._input.customdata = t.customdata; }
  }
  return true;
}

// Move the shapes and annotations of the plot `gd` to where `marks` ({shapes, annotations}, the same
// ones as drawn but for their x positions) puts them, in plotly's SVG: a relayout of a shape's or
// an annotation's x recomputes the whole figure (its edit type includes calc). Only rects and
// lines on the x axis spanning the plot's height (yref "paper") and annotations on the x axis; any
// other difference returns false, having changed nothing.
export function moveMarksInPlace(gd, marks) {
  const fl = gd._fullLayout, layout = gd.layout;
  if (!fl || !fl._size || !layout) return false;
  const writes = [];
  const xPx = (xa, v) => xa._offset + xa.l2p(xa.d2l(v));
  for (const key of ["shapes", "annotations"]) {
    const was = layout[key] || [], now = marks[key] || [], full = fl[key] || [];
    if (was.length !== now.length || full.length !== now.length) return false;
    for (let i = 0; i < now.length; i++) {
      const moving = key === "shapes" ? ["x0", "x1"] : ["x"];
      const a = now[i], b = was[i];
      if (Object.keys(a).some((k) => !moving.includes(k) && JSON.stringify(a[k]) !== JSON.stringify(b[k]))) return false;
      if (moving.every((k) => a[k] === b[k])) continue;
      const xa = fl[`xaxis${(a.xref || "x").slice(1)}`];
      if (!xa || !/^x\d*$/.test(a.xref || "") || !LINEAR_OR_LOG.has(xa.type)) return false;
      if (key === "shapes") {
        const el = gd.querySelector(`.shapelayer path[data-index="${i}"]`);
        if (!el || a.yref !== "paper" || !["rect", "line"].includes(a.type)) return false;
        const s = fl._size, yb = s.t + s.h * (1 - a.y0), yt = s.t + s.h * (1 - a.y1);
        const x0 = xPx(xa, a.x0), x1 = xPx(xa, a.x1);
        if (![x0, x1, yb, yt].every(Number.isFinite)) return false;
        const d = a.type === "rect" ? `M${x0},${yb}H${x1}V${yt}H${x0}Z` : `M${x0},${yb}L${x1},${yt}`;
        writes.push(() => { el.setAttribute("d", d); Object.assign(b, { x0: a.x0, x1: a.x1 }); Object.assign(full[i], { x0: a.x0, x1: a.x1 }); });
      } else {
        const el = gd.querySelector(`.annotation[data-index="${i}"]`);
        if (!el || !Number.isFinite(a.x)) return false;
        // moved by the offset from where plotly drew it (a new element: at the layout's x)
        if (el.__drawnX === undefined) el.__drawnX = full[i].x;
        const dx = xa.l2p(a.x) - xa.l2p(el.__drawnX);
        if (!Number.isFinite(dx)) return false;
        writes.push(() => { el.setAttribute("transform", `translate(${dx},0)`); b.x = a.x; full[i].x = a.x; });
      }
    }
  }
  for (const w of writes) w();
  return true;
}
