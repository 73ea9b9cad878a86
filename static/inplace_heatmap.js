// A heatmap's new z values painted into the image plotly drew for it (inplace.js), when only z and
// its colour range changed and the colour range is given (`zmin`/`zmax`): plotly draws a heatmap
// with `zsmooth: "fast"` as an image of one pixel per brick, the browser scaling it to the plot. The
// colours follow plotly's colour scale function: each channel linear between the scale's stops over
// [zmin, zmax], clamped at the ends; a brick with no value is transparent. Returns the function that
// writes the image and plotly's records, or null when this heatmap is plotly's to draw.
//
// A new colour range moves the colour bar's tick labels (its gradient spans the range whatever it
// is): when the bar's ticks are given as values and texts (`tickmode: "array"`, no tick marks) and
// the widest label keeps its width, plotly would lay the figure out as drawn, and each label is
// written where plotly's axis of the bar puts its value.

import { textWidths } from "./inplace_axis.js";

const finite = (v) => typeof v === "number" && Number.isFinite(v);
const node = (sel) => (sel && typeof sel.node === "function" ? sel.node() : null);

// "rgb(8,29,88)" / "rgba(8,29,88,0.5)" / "#440154" / "#fff" -> [r, g, b, a 0..255], or null
function rgba(color) {
  const text = String(color).replace(/\s+/g, "");
  const hex = /^#([0-9a-f]{3}|[0-9a-f]{6})$/i.exec(text);
  if (hex) {
    const h = hex[1].length === 3 ? [...hex[1]].map((c) => c + c).join("") : hex[1];
    return [0, 2, 4].map((i) => parseInt(h.slice(i, i + 2), 16)).concat(255);
  }
  const m = /^rgba?\(([^)]+)\)$/.exec(text);
  if (!m) return null;
  const v = m[1].split(",").map(Number);
  if (v.length < 3 || v.some((c) => !Number.isFinite(c))) return null;
  return [v[0], v[1], v[2], Math.round((v.length > 3 ? v[3] : 1) * 255)];
}

// The trace's colour scale as [[fraction, rgba]], reversed when plotly draws it reversed.
function stops(fd) {
  let scale = fd.colorscale;
  if (!Array.isArray(scale) || scale.length < 2) return null;
  if (fd.reversescale) scale = scale.map(([f, c]) => [1 - f, c]).reverse();
  const out = scale.map(([f, c]) => [Number(f), rgba(c)]);
  return out.every(([f, c]) => Number.isFinite(f) && c) ? out : null;
}

const sameList = (a, b) => a === b || (Array.isArray(a) && Array.isArray(b) && a.length === b.length
  && a.every((v, i) => v === b[i]));

const ascending = (a) => a.every((v, i) => finite(v) && (i === 0 || v > a[i - 1]));

const isArray = (a) => Array.isArray(a) && a.length > 0;
// The width [px] of the widest of `labels` in `font`.
const widest = (labels, font) => Math.max(...textWidths(labels, font));

// The colour bar of the heatmap `fd` moved to the colour range and ticks of `t`: the function that
// writes its labels and plotly's records of it, or null when plotly has to draw the bar.
function barMove(gd, fd, t) {
  const cb = fd.colorbar, ax = cb?._axis, tb = t.colorbar || {};
  const { zmin, zmax } = t, vals = tb.tickvals, text = tb.ticktext;
  if (fd.showscale === false) return () => {}; // no bar drawn
  if (!ax || cb.orientation !== "v" || cb.ticks || !cb.showticklabels) return null;
  if (cb.tickmode !== "array" || tb.tickmode !== "array") return null;
  if (!isArray(vals) || !isArray(text) || vals.length !== text.length) return null;
  // ticks inside the range, ascending (plotly shows those and no others), labels of plain text
  if (vals.some((v, i) => !finite(v) || v < zmin || v > zmax || (i > 0 && v <= vals[i - 1]))) return null;
  if (text.some((s) => typeof s !== "string" || !/^[\u2212\-+0-9.,eE ]+$/.test(s))) return null;
  const layer = gd.querySelector(`.cb${fd.uid} .cbaxis`);
  const groups = layer ? [...layer.querySelectorAll(`:scope > g.${ax._id}tick`)] : [];
  const drawn = groups.map((g) => g.querySelector("text"));
  if (!groups.length || drawn.some((el) => !el || el.children.length)) return null;
  const labels = drawn.map((el) => el.textContent);
  if (!ax.tickfont || Math.abs(widest(text, ax.tickfont) - widest(labels, ax.tickfont)) > 0.01) return null;
  // plotly's scale of a vertical axis (set_convert.js): l2p(v) = round(b + m v, 2 decimals)
  const m = ax._length / (zmin - zmax), b = -m * zmax;
  const at = (v) => ax._offset + Math.round((b + m * v) * 100) / 100;
  if (!Number.isFinite(m) || !Number.isFinite(ax._offset)) return null;
  return () => {
    for (let k = groups.length; k < vals.length; k++) { // more ticks: copies of the last one drawn
      const g = groups[k - 1].cloneNode(true);
      layer.appendChild(g);
      groups.push(g);
      drawn.push(g.querySelector("text"));
    }
    groups.splice(vals.length).forEach((g) => g.remove());
    vals.forEach((v, k) => {
      const g = groups[k], el = drawn[k], y = at(v);
      el.textContent = text[k];
      el.setAttribute("data-unformatted", text[k]);
      el.setAttribute("transform", `translate(0,${y})`);
      // plotly's data on its elements (a later drawing joins on them)
      const d = { ...(g.__data__ || groups[0].__data__ || {}), x: v, text: text[k] };
      g.__data__ = d;
      el.__data__ = d;
    });
    ax.range = [zmin, zmax];
    ax._m = m;
    ax._b = b;
    cb.tickvals = vals;
    cb.ticktext = text;
    if (cb._zrange) cb._zrange = [zmin, zmax];
    const input = fd._input?.colorbar;
    if (input) { input.tickvals = vals; input.ticktext = text; }
  };
}

export function paintHeatmap(fd, cd, t, xa, ya, gd) {
  const c0 = cd[0], z = t.z;
  if (fd.zsmooth !== "fast" || fd.zauto !== false || t.zauto === true) return null;
  if (!finite(t.zmin) || !finite(t.zmax) || t.zmax <= t.zmin) return null;
  const moved = t.zmin !== fd.zmin || t.zmax !== fd.zmax || !sameList(t.colorbar?.tickvals, fd.colorbar?.tickvals)
    || !sameList(t.colorbar?.ticktext, fd.colorbar?.ticktext);
  const bar = moved ? barMove(gd, fd, t) : null;
  if (moved && !bar) return null;
  // (the caller has checked that only z moved) no gaps filled in, no labels in the cells
  if (fd.connectgaps || fd.texttemplate || fd.text) return null;
  if (!Array.isArray(z) || !Array.isArray(c0.z) || z.length !== c0.z.length || !z.length) return null;
  const m = z.length, n = z[0].length;
  if (z.some((row) => !Array.isArray(row) || row.length !== n) || c0.z.some((row) => row.length !== n)) return null;
  // one brick per x and y value, both ascending on axes that are not reversed: image row 0 is the top
  if (!Array.isArray(t.x) || !Array.isArray(t.y) || t.x.length !== n || t.y.length !== m) return null;
  if (!ascending(t.x) || !ascending(t.y) || fd.transpose || xa.range[0] > xa.range[1] || ya.range[0] > ya.range[1]) return null;
  const image = node(c0.node3)?.querySelector("image");
  const scale = stops(fd);
  if (!image || !scale) return null;
  const { zmin, zmax } = t;
  for (const row of z) for (const v of row) if (finite(v) && (v < zmin || v > zmax)) return null;
  const canvas = document.createElement("canvas");
  canvas.width = n;
  canvas.height = m;
  // a canvas in memory, not on the GPU: reading it back (toDataURL) then waits for no GPU process, which
  // a busy WebGL view (the 3D view, rendered in software) can hold up for seconds
  const context = canvas.getContext("2d", { willReadFrequently: true });
  const pixels = context.createImageData(n, m);
  const px = pixels.data;
  for (let j = 0; j < m; j++) {
    const row = z[j], base = (m - 1 - j) * n;
    for (let i = 0; i < n; i++) {
      const v = row[i];
      if (!finite(v)) continue; // transparent
      const f = (v - zmin) / (zmax - zmin);
      let k = 1;
      while (k < scale.length - 1 && f > scale[k][0]) k++;
      const [f0, a] = scale[k - 1], [f1, b] = scale[k];
      const u = f1 > f0 ? Math.min(1, Math.max(0, (f - f0) / (f1 - f0))) : 1;
      const o = (base + i) * 4;
      for (let c = 0; c < 4; c++) px[o + c] = Math.round(a[c] + (b[c] - a[c]) * u);
    }
  }
  context.putImageData(pixels, 0, 0);
  const href = canvas.toDataURL("image/png");
  const clean = z.map((row) => row.map((v) => (finite(v) ? v : undefined))); // plotly's calcdata for hover
  return () => {
    image.setAttribute("href", href);
    bar?.();
    c0.z = clean;
    fd.z = t.z;
    fd.zmin = zmin;
    fd.zmax = zmax;
    if (fd._input) Object.assign(fd._input, { z: t.z, zmin, zmax });
  };
}
