// Downloads of a plot: CSV of its data from the API (the same request the plot draws from), JSON of
// what the page holds, PNG stamped with the title and the settings, SVG.

import { postForBlob, saveBlob } from "./api.js";
import { fmt } from "./format.js";
import { FONT_FAMILY } from "./palette.js";
import { csvRequest } from "./sources.js";
import { unitLabel } from "./units.js";

// The parameters whose unit on screen a CSV's columns of the same SI unit are written in: what the
// plot's axes show (speeds as the pad speed, lengths as the plot's own length).
export const CSV_UNITS = {
  simulate: [],
  map: ["process.pad_speed", "process.carrier_speed"],
  friction: ["process.pad_speed"],
  kinematics: ["wafer.radius", "process.pad_speed"],
  conditioning: ["conditioner.half_range"],
  coverage: ["conditioner.half_range"],
  pattern: ["pattern.initial_step_height", "process.pressure"],
};

// Significant digits of an exported number: more than any measurement, without float noise.
export const CSV_DIGITS = 10;

// The query asking for a CSV in the units on screen: `&digits=10&unit=m/s:ft/min&...`.
export function csvUnitsQuery(source, state) {
  const q = [`digits=${CSV_DIGITS}`];
  for (const path of CSV_UNITS[source] || []) {
    const spec = state.specs.get(path);
    const unit = state.unitOf(path);
    if (spec && unit !== spec.unit) q.push(`unit=${encodeURIComponent(`${spec.unit}:${unit}`)}`);
  }
  return q.join("&");
}

export async function exportCsv(def, state) {
  const { url, body } = csvRequest(def.csv, state);
  saveBlob(await postForBlob(`${url}&${csvUnitsQuery(def.csv, state)}`, body), `${def.id}.csv`);
}

// `data`: {source: answer or null} of the plot's sources.
export function exportJson(def, state, data) {
  const doc = { plot: def.id, title: def.title, units: "SI", parameters: state.params, data };
  saveBlob(new Blob([JSON.stringify(doc, null, 1)], { type: "application/json" }), `${def.id}.json`);
}

// The settings a picture is stamped with: the front-row parameters in the units on screen.
export function settingsText(state, units, front) {
  const parts = [];
  for (const path of front) {
    const spec = state.specs.get(path);
    const v = state.get(path);
    if (!spec || v === undefined) continue;
    const unit = state.unitOf(path);
    const shown = typeof v === "number" ? `${fmt(units.toDisplay(v, unit), 4)} ${unitLabel(unit)}`.trim() : String(v);
    parts.push(`${spec.label} ${shown}`);
  }
  parts.push(`tool ${state.get("tool.kind")}`);
  return parts.join(" · ");
}

// The figure of a plot as it is on screen: its data and layout with every axis at the range shown.
// Plotly draws an image anew from the figure, and an axis drawn in place (inplace.js) or kept by a
// move (redraw.js) would otherwise take the range plotly's autorange gives the data now.
export function shownFigure(gd) {
  const layout = { ...gd.layout };
  for (const [name, ax] of Object.entries(gd._fullLayout || {})) {
    if (!/^[xy]axis\d*$/.test(name) || !Array.isArray(ax?.range)) continue;
    layout[name] = { ...(gd.layout[name] || {}), range: ax.range.slice(), autorange: false };
  }
  return { data: gd.data, layout };
}

// PNG of a plot with its title and the settings written above it (a picture that says what it shows).
export async function exportPng(def, gd, stamp) {
  const scale = 2, width = gd.clientWidth, height = gd.clientHeight, band = 46;
  const url = await Plotly.toImage(shownFigure(gd), { format: "png", width, height, scale });
  const img = new Image();
  await new Promise((resolve, reject) => { img.onload = resolve; img.onerror = reject; img.src = url; });
  const canvas = document.createElement("canvas");
  canvas.width = width * scale;
  canvas.height = (height + band) * scale;
  const g = canvas.getContext("2d");
  g.scale(scale, scale);
  g.fillStyle = "#fff";
  g.fillRect(0, 0, width, height + band);
  g.fillStyle = "#1c2733";
  g.font = `700 15px ${FONT_FAMILY}`;
  g.fillText(def.title, 10, 19, width - 20);
  g.fillStyle = "#5b6b7b";
  g.font = `12px ${FONT_FAMILY}`;
  g.fillText(stamp, 10, 38, width - 20);
  g.drawImage(img, 0, band, width, height);
  const blob = await new Promise((resolve) => canvas.toBlob(resolve, "image/png"));
  saveBlob(blob, `${def.id}.png`);
}

export function exportSvg(def, gd) {
  return Plotly.downloadImage(shownFigure(gd), { format: "svg", filename: def.id, width: gd.clientWidth,
                                                  height: gd.clientHeight });
}
