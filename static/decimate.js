// Decimation of a plotted series to the pixel columns of its plot: plotly draws every point it is
// handed, but a line of more points than there are columns of pixels looks the same when only the
// lowest and the highest point of each column are kept (in their order).
// Pure functions; the data themselves (exports, hover of the full answer) are left as they are.

// The indices of `y` (over ascending `x`) to keep when the x range is drawn `columns` pixels wide:
// per column its lowest and its highest point (in their order), and the first and the last point
// of the series; null values (gaps in a line) are kept. A series with no more than `2 * columns`
// points is kept whole. Returns an array of ascending indices, at most 2 a column besides the ends
// and the gaps.
export function minMaxIndices(x, y, columns) {
  const n = Math.min(x.length, y.length);
  const all = () => Array.from({ length: n }, (_, i) => i);
  const cols = Math.max(1, Math.floor(columns));
  if (n <= 2 * cols) return all();
  let x0 = Infinity, x1 = -Infinity;
  for (let i = 0; i < n; i++) {
    const v = x[i];
    if (typeof v !== "number" || !Number.isFinite(v)) continue;
    if (v < x0) x0 = v;
    if (v > x1) x1 = v;
  }
  if (!(x1 > x0)) return all();
  const scale = cols / (x1 - x0);
  const keep = [];
  let col = -1, lo = -1, hi = -1;
  const flush = () => {
    if (lo < 0) return;
    if (lo !== hi) keep.push(Math.min(lo, hi), Math.max(lo, hi));
    else keep.push(lo);
    lo = hi = -1;
  };
  for (let i = 0; i < n; i++) {
    const xv = x[i], yv = y[i];
    if (typeof xv !== "number" || !Number.isFinite(xv) || typeof yv !== "number" || !Number.isFinite(yv)) {
      flush(); // a gap: keep it, and the column around it starts again
      keep.push(i);
      col = -1;
      continue;
    }
    const c = Math.min(cols - 1, Math.floor((xv - x0) * scale));
    if (c !== col) { flush(); col = c; }
    if (lo < 0) { lo = hi = i; }
    if (yv < y[lo]) lo = i;
    if (yv > y[hi]) hi = i;
  }
  flush();
  if (keep[0] !== 0) keep.unshift(0);
  if (keep[keep.length - 1] !== n - 1) keep.push(n - 1);
  return keep;
}

// `values` at the `indices` (a new array); a non-array is returned as it is.
export function pick(values, indices) {
  if (!Array.isArray(values) && !ArrayBuffer.isView(values)) return values;
  return indices.map((i) => values[i]);
}

// The traces of a plot with each line series cut to the pixel columns of its plot area (`columns`
// [px]): scatter traces in lines mode over ascending x, with per-point arrays (y, customdata, text)
// picked alike. Other traces, and traces short enough already, are handed back as they are.
export function decimateTraces(traces, columns) {
  return traces.map((t) => {
    if ((t.type ?? "scatter") !== "scatter" || !Array.isArray(t.x) || !Array.isArray(t.y)) return t;
    if (!String(t.mode ?? "lines").includes("lines") || String(t.mode ?? "").includes("markers")) return t;
    if (t.x.length <= 2 * columns || !ascending(t.x)) return t;
    const idx = minMaxIndices(t.x, t.y, columns);
    if (idx.length === t.x.length) return t;
    const out = { ...t, x: pick(t.x, idx), y: pick(t.y, idx) };
    for (const k of ["customdata", "text", "hovertext"]) if (Array.isArray(t[k])) out[k] = pick(t[k], idx);
    return out;
  });
}

function ascending(x) {
  let prev = -Infinity;
  for (const v of x) {
    if (v === null || v === undefined) continue;
    if (!(v >= prev)) return false;
    prev = v;
  }
  return true;
}
