// The plot cards: one per entry of PLOTS, with its title, exports, options and explanation; which
// of them are on screen; drawing a card from the answers of its sources.

import { decimateTraces } from "./decimate.js";
import { update } from "./dom.js";
import { exportCsv, exportJson, exportPng, exportSvg, settingsText } from "./exports.js";
import { afterMove, moveTraces, onRerange, structureKey } from "./redraw.js";
import { accepts, field } from "./schema.js";
import { sourceKey } from "./sources.js";

const el = (id) => document.getElementById(id);

// Height [px] kept free at the top of a plot for plotly's mode bar, so that it covers no legend.
const MODEBAR_PX = 26;

function plotConfig(def) {
  return {
    responsive: true, displaylogo: false, showSendToCloud: false, showEditInChartStudio: false,
    modeBarButtonsToRemove: ["lasso2d", "select2d", "sendChartToCloud"],
    toImageButtonOptions: { format: "png", filename: def.id, scale: 2 },
    modeBarButtonsToAdd: [{
      name: "Download plot as SVG", icon: Plotly.Icons.disk,
      click: (gd) => Plotly.downloadImage(gd, { format: "svg", filename: def.id }),
    }],
  };
}

// A horizontal legend above the plot gets the rows it needs at this width, under the mode bar's strip:
// the top margin is set from the legend entries (plotly does not grow a fixed margin for a legend).
// `measured`: the top margin [px] the drawn legend needed the last time at this width with these
// entries, used when it is larger than the estimate.
export function fitTopLegend(traces, layout, width, fontSize, measured = 0) {
  const legend = layout.legend;
  if (!legend || legend.orientation !== "h" || (legend.y ?? 1) < 1) return layout;
  const size = legend.font?.size ?? fontSize;
  const entries = traces.filter((t) => t.showlegend !== false && t.name && !["heatmap", "contour"].includes(t.type));
  const margin = { ...(layout.margin || {}) };
  const avail = Math.max(120, width - (margin.l ?? 80) - (margin.r ?? 80));
  let rows = entries.length ? 1 : 0, used = 0;
  for (const t of entries) {
    const w = 50 + 0.62 * size * String(t.name).length;
    if (used > 0 && used + w > avail) { rows += 1; used = 0; }
    used += w;
  }
  margin.t = Math.max(margin.t ?? 0, MODEBAR_PX + Math.ceil(rows * (size * 1.35 + 4)) + 4, measured);
  return { ...layout, margin, legend: { ...legend, y: 1.0, yanchor: "bottom" } };
}

// The card's own export buttons are the keyboard's way; plotly's mode bar stays a pointer tool, out of
// the tab order (plotly builds it again on some redraws, hence the hook).
export function untabModebar(gd) {
  for (const b of gd.querySelectorAll(".modebar-btn")) b.tabIndex = -1;
  if (!gd.dataset.untabHook) {
    gd.dataset.untabHook = "1";
    gd.on("plotly_afterplot", () => { for (const b of gd.querySelectorAll(".modebar-btn")) b.tabIndex = -1; });
  }
}

export class PlotCards {
  // `simSchema`: the JSON Schema of the time-series options (GET /api/simulate/options), which
  // gives the option controls their choices and bounds; `context()` the drawing context.
  // `units`: the unit table, `front`: the registry's front-row parameters (what a PNG is stamped with).
  constructor({ host, plots, state, cache, simSchema, context, onError, units = null, front = [] }) {
    this.host = host;
    this.plots = plots;
    this.state = state;
    this.cache = cache;
    this.simSchema = simSchema;
    this.context = context;
    this.onError = onError;
    this.units = units;
    this.front = front;
    this.drawn = new Map(); // plot id -> key of what it shows
    this.heavy = new Map(); // plot id -> what its full drawing depended on (see PLOTS[].heavy)
    this.shown = new Map(); // plot id -> {traces, layout, key}: what plotly was handed (see redraw.js)
    this.legendTop = new Map(); // plot id -> {entries, t}: the top margin [px] its legend needed
    // plot element -> its width [px] as last laid out, reported by a ResizeObserver: reading clientWidth
    // while the drawing of another plot waits to be laid out would force a layout (1-2 ms a plot)
    this.widths = new WeakMap();
    this.sizer = "ResizeObserver" in window
      ? new ResizeObserver((entries) => { for (const e of entries) this.widths.set(e.target, e.target.clientWidth); })
      : null;
    // false: every drawing is a full Plotly.react (no moving of traces, no decimation); the page's
    // `?draw=full` measures against it
    this.fastDraw = true;
    this.visible = new Map(plots.map((p) => [p.id, true]));
    this.hidden = new Set(); // plots left out (neither fetched nor drawn)
    this.optionInputs = new Map(); // time-series option -> its input
    this.order = [];
    this.extra = []; // cards of other views placed after the plots (adopt)
    this.layout = null; // the last showOnly()
    // what another view lays over the plots: {key(def), traces(def, ctx)} (compare.js), or null
    this.overlay = null;
  }

  build() {
    for (const def of this.plots) {
      const card = document.createElement("article");
      card.className = "card" + (def.wide ? " wide" : "");
      card.id = `card-${def.id}`;
      card.dataset.plot = def.id;
      card.innerHTML = `<header><h2></h2><div class="exports">
          <button type="button" data-export="csv" title="Download the data of this plot as CSV">CSV</button>
          <button type="button" data-export="json" title="Download the data of this plot as JSON">JSON</button>
          <button type="button" data-export="png" title="Download this plot as a PNG picture, with its title and the settings">PNG</button>
          <button type="button" data-export="svg" title="Download this plot as an SVG drawing">SVG</button>
        </div></header>
        <div class="plot" id="plot-${def.id}" role="figure"></div>
        <p class="plot-error" hidden></p>
        <p class="explain"></p>`;
      card.querySelector("h2").textContent = def.title;
      if (def.options) card.querySelector(".exports").prepend(this.#optionControls(def));
      card.querySelector(".explain").textContent = def.explain;
      card.querySelector(".plot").setAttribute("aria-label", def.title);
      this.sizer?.observe(card.querySelector(".plot"));
      card.querySelector("[data-export=csv]").addEventListener("click", () => {
        exportCsv(def, this.state).catch((err) => this.onError(err));
      });
      card.querySelector("[data-export=json]").addEventListener("click", () => {
        exportJson(def, this.state, Object.fromEntries(def.sources.map((s) => [s, this.cache.data(s) ?? null])));
      });
      const gd = () => el(`plot-${def.id}`);
      card.querySelector("[data-export=png]").addEventListener("click", () => {
        exportPng(def, gd(), settingsText(this.state, this.units, this.front)).catch((err) => this.onError(err));
      });
      card.querySelector("[data-export=svg]").addEventListener("click", () => {
        exportSvg(def, gd()).catch((err) => this.onError(err));
      });
      this.host.appendChild(card);
      this.order.push(card);
    }
    this.built = true;
    for (const card of this.extra) this.#place(card);
    this.#followWidths();
    this.state.subscribe((change) => {
      if (change.kind === "units") return;
      for (const [k, input] of this.optionInputs) input.value = String(this.state.sim[k]);
    });
  }

  // A plot whose layout depends on its width (PLOTS[].byWidth) is drawn again when that changes.
  #followWidths() {
    if (!("ResizeObserver" in window)) return;
    const shape = new Map();
    const obs = new ResizeObserver((entries) => {
      for (const e of entries) {
        const def = this.plots.find((p) => `plot-${p.id}` === e.target.id);
        const now = def.byWidth(e.contentRect.width);
        if (e.contentRect.width > 0 && shape.has(def.id) && shape.get(def.id) !== now && e.target._fullLayout) {
          this.draw(def, true);
        }
        if (e.contentRect.width > 0) shape.set(def.id, now);
      }
    });
    for (const def of this.plots) if (def.byWidth) obs.observe(el(`plot-${def.id}`));
  }

  // Controls of the time-series options (friction model, duration), kept in the state and URL.
  #optionControls(def) {
    const box = document.createElement("span");
    box.className = "options";
    for (const opt of def.options) {
      const spec = field(this.simSchema, [], opt.key);
      const label = document.createElement("label");
      label.title = opt.title;
      label.append(`${opt.label} `);
      let input;
      if (spec.choices) {
        input = document.createElement("select");
        for (const value of spec.choices) {
          const o = document.createElement("option");
          o.value = value;
          o.textContent = opt.choiceText?.[value] ?? value;
          input.appendChild(o);
        }
      } else {
        input = document.createElement("input");
        input.type = "number";
        if (spec.min !== null) input.min = String(spec.min);
        if (spec.max !== null) input.max = String(spec.max);
        input.step = "any";
      }
      input.id = `opt-${opt.key}`;
      input.value = String(this.state.sim[opt.key]);
      input.addEventListener("change", () => {
        const v = spec.choices ? input.value : Number(input.value);
        if (!spec.choices && !accepts(spec, v)) { input.value = String(this.state.sim[opt.key]); return; }
        this.state.setSim(opt.key, v, { origin: "option" });
      });
      this.optionInputs.set(opt.key, input);
      label.appendChild(input);
      box.appendChild(label);
    }
    return box;
  }

  // A card of another view (an <article class="card" data-plot=id>) joins the grid after the plots
  // and is shown, hidden and ordered with them by showOnly().
  adopt(card) {
    this.extra.push(card);
    if (!this.built) return;
    this.#place(card);
    if (this.layout) this.showOnly(...this.layout);
  }

  #place(card) {
    this.host.appendChild(card);
    this.order.push(card);
  }

  // Follow which cards are on screen; `onNewlyVisible()` when one comes into view.
  observeVisibility(root, onNewlyVisible) {
    if (!("IntersectionObserver" in window)) return;
    const obs = new IntersectionObserver((entries) => {
      let newlyVisible = false;
      for (const e of entries) {
        const id = e.target.dataset.plot;
        const was = this.visible.get(id);
        this.visible.set(id, e.isIntersecting);
        if (e.isIntersecting && !was) newlyVisible = true;
      }
      if (newlyVisible) onNewlyVisible();
    }, { root, rootMargin: "0px" });
    for (const card of this.order) obs.observe(card);
  }

  // The plots an update draws: every one shown (`all`), or those on screen.
  due(all) { return this.plots.filter((p) => !this.hidden.has(p.id) && (all || this.visible.get(p.id))); }

  // Only the plots `ids`, in that order, marked (`highlight`); null: every plot, in the page's order.
  showOnly(ids, { highlight = false } = {}) {
    this.layout = [ids, { highlight }];
    this.hidden = new Set(ids ? this.plots.map((p) => p.id).filter((p) => !ids.includes(p)) : []);
    if (ids) for (const id of ids) { const card = el(`card-${id}`); if (card) this.host.appendChild(card); }
    for (const card of this.order) {
      const shown = !ids || ids.includes(card.dataset.plot);
      if (!ids || !shown) this.host.appendChild(card);
      card.hidden = !shown;
      card.classList.toggle("lesson-focus", Boolean(ids && highlight && shown));
      if (ids && shown) card.dataset.lessonOrder = String(ids.indexOf(card.dataset.plot) + 1);
      else delete card.dataset.lessonOrder;
    }
    this.resize();
  }

  // The width of a plot element [px]: as last reported, else read (and kept until the next report).
  #width(gd) {
    let w = this.widths.get(gd);
    if (w === undefined) this.widths.set(gd, w = gd.clientWidth);
    return w;
  }

  // Plotly sizes a plot when it draws; plots kept from before a layout change are resized here (and
  // their widths read anew at the next drawing).
  resize() {
    this.widths = new WeakMap();
    requestAnimationFrame(() => {
      for (const card of this.order) {
        const gd = card.querySelector(".plot");
        if (!card.hidden && gd && gd._fullLayout && window.Plotly) afterMove(gd, () => window.Plotly.Plots.resize(gd));
      }
    });
  }

  // Draw a plot from the answers held for `view` (a state, or the frozen state an update cycle
  // fetched for; default the store). Skipped while a source's answer is for another setting
  // (unless `force`) or when the plot already shows these answers. Returns null, or the promise of
  // a plot whose traces are being moved (plotly draws them in a moment).
  draw(def, force = false, view = this.state) {
    const cache = this.cache, state = view;
    if (!def.sources.every((s) => cache.has(s))) return;
    // during an update, wait until every source of the plot has answered: one draw per plot
    if (!force && !def.sources.every((s) => cache.isCurrent(s, state))) return;
    const over = this.overlay ? this.overlay.key(def) : "";
    const key = def.sources.map((s) => cache.key(s)).join("|") + `|${this.state.units}|${sourceKey("torques", state)}|${over}`;
    if (!force && this.drawn.get(def.id) === key) return;
    const gd = el(`plot-${def.id}`);
    const data = Object.fromEntries(def.sources.map((s) => [s, cache.data(s)]));
    const errBox = el(`card-${def.id}`).querySelector(".plot-error");
    // `drawn`: the figure this plot shows, {traces, layout} (its renderer may keep a range, plots.js)
    const ctx = { ...this.context(), state, width: this.#width(gd), drawn: this.shown.get(def.id) ?? null };
    let pending = null;
    try {
      // cheap path: when what is expensive to draw (e.g. the E maps) is unchanged, move only the markers
      const heavy = def.heavy ? [...def.heavy(data, ctx), over] : null;
      const before = this.heavy.get(def.id);
      if (!force && heavy && before && gd._fullData && heavy.every((x, i) => x === before[i])) {
        def.fast(gd, data, ctx);
      } else {
        pending = this.#plot(def, gd, data, ctx, force);
        this.heavy.set(def.id, heavy);
      }
      if (def.explainByTool) {
        const tool = state.get("tool.kind");
        const explain = el(`card-${def.id}`).querySelector(".explain");
        update(explain, "textContent", def.explainByTool[tool] ?? def.explain);
      }
      update(errBox, "hidden", true);
      gd.dataset.rendered = String(Number(gd.dataset.rendered || 0) + 1);
      this.drawn.set(def.id, key);
    } catch (err) {
      errBox.hidden = false;
      errBox.textContent = `Could not draw this plot: ${err.message}`;
      console.warn(err);
    }
    return pending;
  }

  // The figure of a plot handed to plotly: its lines cut to the plot's pixel columns, moved in
  // place when only their values changed (redraw.js), else drawn anew with Plotly.react.
  #plot(def, gd, data, ctx, force) {
    const { traces, layout } = def.render(data, ctx);
    const extra = this.overlay ? this.overlay.traces(def, ctx) : [];
    let all = extra.length ? [...traces, ...extra] : traces;
    const names = all.filter((t) => t.showlegend !== false && t.name).map((t) => t.name).join("\n");
    const entries = `${ctx.width}|${ctx.fontSize}|${names}`;
    const measured = this.fastDraw && this.legendTop.get(def.id)?.entries === entries ? this.legendTop.get(def.id).t : 0;
    const fitted = fitTopLegend(all, layout, ctx.width, ctx.fontSize, measured);
    if (this.fastDraw && ctx.width >= 100) { // not for a plot laid out at no width (a hidden view)
      const m = fitted.margin || {};
      all = decimateTraces(all, Math.max(1, ctx.width - (m.l ?? 80) - (m.r ?? 80)));
    }
    const moved = this.fastDraw && !force ? moveTraces(gd, this.shown.get(def.id), all, fitted) : false;
    if (moved) {
      this.shown.set(def.id, { traces: all, layout: fitted, key: structureKey(all, fitted) });
      return moved.then(() => { if (def.after) def.after(gd, data, ctx); });
    }
    // drawn anew once a move still being drawn is done (until then the next step draws anew too)
    this.shown.delete(def.id);
    return afterMove(gd, () => this.#react(def, gd, data, ctx, all, layout, fitted, entries));
  }

  #react(def, gd, data, ctx, all, layout, fitted, entries) {
    gd._ownRanges = {};
    gd._inPlace = false;
    const pristine = JSON.parse(JSON.stringify(fitted)); // plotly writes its ranges into the layout
    Plotly.react(gd, all, fitted, plotConfig(def));
    // where the estimate of the legend's rows fell short, the measured legend sets the margin
    const legendPx = gd._fullLayout?.legend?._height;
    if (fitted !== layout && legendPx && legendPx + MODEBAR_PX + 4 > fitted.margin.t) {
      const t = Math.ceil(legendPx + MODEBAR_PX + 4);
      Plotly.relayout(gd, { "margin.t": t });
      this.legendTop.set(def.id, { entries, t });
      pristine.margin.t = t;
    }
    untabModebar(gd);
    onRerange(gd, () => this.draw(def, true)); // drawn anew from the answers held
    if (def.after) def.after(gd, data, ctx);
    this.shown.set(def.id, { traces: all, layout: pristine, key: structureKey(all, pristine) });
  }

  drawAll() { for (const def of this.plots) this.draw(def, true); }

  // Dim the cards whose answers are for an older setting than `view`'s (all of them while `invalid`:
  // an entry the plots cannot show).
  markStale(invalid = false, view = this.state) {
    for (const def of this.plots) {
      el(`card-${def.id}`).classList.toggle("stale",
        invalid || !def.sources.every((s) => this.cache.isCurrent(s, view)));
    }
  }
}
