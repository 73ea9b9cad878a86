// The sweep card: outputs of the model over one or two registry parameters (POST /api/sweep).
//
// The learner picks the parameters (range in the unit on screen, from the slider range, and the
// number of points) and the outputs (GET /api/outputs, those of the tool kind). One parameter
// draws one line per output, each on its own axis; two draw the chosen output as a heatmap or
// contour map. The current setting and the pinned snapshots are marked; a click on the plot moves
// the sliders there. `last` holds the timing of the last sweep (click to drawn, [ms]), also sent
// as the `cmp:sweep` event.

import { ApiError, isAbort, postForBlob, postJSON, saveBlob } from "./api.js";
import { fmt } from "./format.js";
import { FONT_FAMILY, PALETTE as C, plotFontSize, rootFontSize } from "./palette.js";
import { unitLabel } from "./units.js";
import { untabModebar } from "./cards.js";

const LINE_COLORS = [C.spindle, C.roller, C.linear, C.fast, "#9b5de5", "#5b6b7b"];

// `n` values from `lo` to `hi` [SI], evenly spaced or (log) evenly in ln x.
export function gridValues(lo, hi, n, log = false) {
  if (n <= 1) return [lo];
  const out = [];
  for (let i = 0; i < n; i++) {
    const f = i / (n - 1);
    out.push(log ? lo * Math.pow(hi / lo, f) : lo + (hi - lo) * f);
  }
  out[n - 1] = hi;
  return out.map((v) => Number(v.toPrecision(12)));
}

// Parameters a sweep can vary for a tool kind: numbers with a slider range that apply to it.
export function sweepable(registry, kind) {
  return registry.parameters.filter((s) => (s.type === "float" || s.type === "int") && s.slider_min !== null
    && s.slider_max !== null && (!s.tools || !s.tools.length || s.tools.includes(kind)));
}

export class SweepCard {
  // `outputs`: a promise of GET /api/outputs; `compare`: the snapshots to mark (compare.js).
  constructor(explorer, outputs, compare) {
    this.explorer = explorer;
    this.state = explorer.state;
    this.units = explorer.units;
    this.registry = explorer.registry;
    this.compare = compare;
    this.outputs = [];
    this.ready = outputs.then((list) => { this.outputs = list; });
    this.result = null; // {body, data, axes}
    this.controller = null;
    this.last = null;
    this.card = this.#build();
    explorer.addCard(this.card);
    this.state.subscribe((change) => this.#changed(change));
    compare?.onChange(() => this.#marks());
  }

  #build() {
    const card = document.createElement("article");
    card.className = "card wide whatif";
    card.id = "card-sweep";
    card.dataset.plot = "sweep";
    card.innerHTML = `<header><h2>Sweep: outputs over one or two parameters</h2><div class="exports">
        <button type="button" id="sweep-csv" data-export="csv" title="Download the sweep as CSV" disabled>CSV</button></div></header>
      <form class="whatif-form" id="sweep-form">
        <fieldset><legend>vary</legend>
          <div class="sweep-axis" data-axis="0"></div>
          <div class="sweep-axis" data-axis="1"></div>
        </fieldset>
        <fieldset class="sweep-outputs"><legend>outputs</legend><span id="sweep-outputs"></span></fieldset>
        <label title="How a two-parameter sweep is drawn">map <select id="sweep-style">
          <option value="heatmap">heatmap</option><option value="contour">contour</option></select></label>
        <label title="Which output the map shows">show <select id="sweep-show"></select></label>
        <button type="submit" class="primary" id="sweep-run">Sweep</button>
        <span class="whatif-status" id="sweep-status" role="status" aria-live="polite"></span>
      </form>
      <div class="plot" id="plot-sweep" role="figure" aria-label="Sweep"></div>
      <p class="plot-error" hidden></p>
      <p class="explain">Each output of the model (the exact steady torques and the quantities of §7) over a grid of one or two
        parameters, the others held at the current setting. The vertical line (or the cross) is the current setting and
        the coloured ones the pinned snapshots; click the plot to move the sliders there.</p>`;
    for (const box of card.querySelectorAll(".sweep-axis")) {
      const i = Number(box.dataset.axis);
      box.innerHTML = `<select id="sweep-param-${i}" aria-label="${i ? "second" : "first"} parameter"></select>
        <label>from <input type="number" step="any" id="sweep-from-${i}"></label>
        <label>to <input type="number" step="any" id="sweep-to-${i}"></label>
        <span class="unit" id="sweep-unit-${i}"></span>
        <label>points <input type="number" min="2" max="200" step="1" id="sweep-n-${i}" value="${i ? 50 : 100}"></label>`;
    }
    const $ = (id) => card.querySelector(`#${id}`);
    this.$ = $;
    card.querySelector("form").addEventListener("submit", (e) => { e.preventDefault(); this.run(); });
    for (const i of [0, 1]) $(`sweep-param-${i}`).addEventListener("change", () => this.#rangeFromSlider(i));
    $("sweep-csv").addEventListener("click", () => this.exportCsv());
    $("sweep-style").addEventListener("change", () => this.#draw());
    $("sweep-show").addEventListener("change", () => this.#draw());
    return card;
  }

  // After the page is built: the choices of the tool kind.
  async mount() {
    await this.ready;
    this.#fillChoices();
  }

  #kind() { return this.state.get("tool.kind"); }

  #fillChoices() {
    const kind = this.#kind();
    if (this.kind === kind) return;
    this.kind = kind;
    const specs = sweepable(this.registry, kind);
    for (const i of [0, 1]) {
      const sel = this.$(`sweep-param-${i}`);
      const before = sel.value;
      sel.innerHTML = i ? "<option value=\"\">(none: a 1-D sweep)</option>" : "";
      for (const s of specs) {
        const o = document.createElement("option");
        o.value = s.path;
        o.textContent = `${s.label}${s.symbol ? ` (${s.symbol})` : ""}`;
        sel.appendChild(o);
      }
      sel.value = specs.some((s) => s.path === before) ? before : i ? "" : (specs[0]?.path ?? "");
      this.#rangeFromSlider(i);
    }
    const box = this.$("sweep-outputs");
    const before = new Set([...box.querySelectorAll("input:checked")].map((x) => x.value));
    box.innerHTML = "";
    const drive = { linear: "roller_torque", rotary: "platen_torque", orbital: "orbital_drive_torque" }[kind];
    for (const o of this.outputs.filter((x) => x.tools.includes(kind))) {
      const label = document.createElement("label");
      label.title = `${o.description} (${o.equation})`;
      const box1 = document.createElement("input");
      box1.type = "checkbox";
      box1.value = o.name;
      box1.checked = before.size ? before.has(o.name) : o.name === "spindle_torque" || o.name === drive;
      label.append(box1, ` ${o.label}`);
      box.appendChild(label);
    }
  }

  #spec(i) {
    const path = this.$(`sweep-param-${i}`).value;
    return path ? this.state.specs.get(path) : null;
  }

  #rangeFromSlider(i) {
    const spec = this.#spec(i);
    for (const id of [`sweep-from-${i}`, `sweep-to-${i}`, `sweep-n-${i}`]) this.$(id).disabled = !spec;
    if (!spec) { this.$(`sweep-unit-${i}`).textContent = ""; return; }
    const unit = this.state.unitOf(spec.path);
    this.$(`sweep-from-${i}`).value = fmt(this.units.toDisplay(spec.slider_min, unit), 5);
    this.$(`sweep-to-${i}`).value = fmt(this.units.toDisplay(spec.slider_max, unit), 5);
    this.$(`sweep-unit-${i}`).textContent = unitLabel(unit);
    if (spec.type === "int") {
      this.$(`sweep-n-${i}`).value = String(Math.min(Number(this.$(`sweep-n-${i}`).value), spec.slider_max - spec.slider_min + 1));
    }
  }

  // The request of the form: the current setting with `sweep.vary` and `sweep.outputs`.
  request() {
    const vary = {};
    for (const i of [0, 1]) {
      const spec = this.#spec(i);
      if (!spec || vary[spec.path]) continue;
      const unit = this.state.unitOf(spec.path);
      const lo = this.units.toSI(Number(this.$(`sweep-from-${i}`).value), unit);
      const hi = this.units.toSI(Number(this.$(`sweep-to-${i}`).value), unit);
      const n = Math.max(2, Math.min(200, Math.round(Number(this.$(`sweep-n-${i}`).value) || 2)));
      let values = gridValues(lo, hi, n, spec.scale === "log" && lo > 0 && hi > 0);
      if (spec.type === "int") values = [...new Set(values.map(Math.round))];
      vary[spec.path] = values;
    }
    const outputs = [...this.$("sweep-outputs").querySelectorAll("input:checked")].map((x) => x.value);
    return { ...this.state.params, sweep: { vary, outputs: outputs.length ? outputs : ["spindle_torque"] } };
  }

  async run() {
    const t0 = performance.now();
    const body = this.request();
    this.controller?.abort();
    const controller = new AbortController();
    this.controller = controller;
    const points = Object.values(body.sweep.vary).reduce((n, v) => n * v.length, 1);
    const status = this.$("sweep-status");
    status.innerHTML = `<span class="spinner dark"></span> computing ${points.toLocaleString()} points… <span class="elapsed"></span>`;
    const tick = setInterval(() => {
      const e = status.querySelector(".elapsed");
      if (e) e.textContent = `${((performance.now() - t0) / 1000).toFixed(1)} s`;
    }, 100);
    const err = this.card.querySelector(".plot-error");
    err.hidden = true;
    try {
      const data = await postJSON("/api/sweep", body, controller.signal);
      const tServer = performance.now();
      this.result = { body, data };
      this.$("sweep-csv").disabled = false;
      const show = this.$("sweep-show");
      const was = show.value;
      show.innerHTML = "";
      for (const o of data.outputs) {
        const opt = document.createElement("option");
        opt.value = o;
        opt.textContent = this.#outputLabel(o);
        show.appendChild(opt);
      }
      if (data.outputs.includes(was)) show.value = was;
      await this.#draw();
      const ms = performance.now() - t0;
      this.last = { ms, serverMs: tServer - t0, points, shape: data.shape };
      status.textContent = `${points.toLocaleString()} points in ${(ms / 1000).toFixed(2)} s`;
      this.card.classList.remove("stale");
      document.dispatchEvent(new CustomEvent("cmp:sweep", { detail: this.last }));
    } catch (e) {
      if (isAbort(e)) return;
      status.textContent = "";
      err.hidden = false;
      err.textContent = e instanceof ApiError ? e.detail.map((d) => d.msg).join(" · ") : `The sweep failed: ${e.message}`;
    } finally {
      clearInterval(tick);
      if (this.controller === controller) this.controller = null;
    }
  }

  async exportCsv() {
    if (!this.result) return;
    const names = Object.keys(this.result.body.sweep.vary).map((p) => p.split(".")[1]);
    try {
      saveBlob(await postForBlob("/api/sweep?format=csv", this.result.body), `sweep-${names.join("-")}.csv`);
    } catch (e) {
      const err = this.card.querySelector(".plot-error");
      err.hidden = false;
      err.textContent = e.message;
    }
  }

  #outputLabel(name) { return this.outputs.find((o) => o.name === name)?.label ?? name; }

  #axisTitle(path) {
    const spec = this.state.specs.get(path);
    const u = unitLabel(this.state.unitOf(path));
    return `${spec.label}${spec.symbol ? ` ${spec.symbol}` : ""}${u ? ` [${u}]` : ""}`;
  }

  #conv(path, si) { return this.units.toDisplay(si, this.state.unitOf(path)); }

  // ----------------------------------------------------------------- drawing
  async #draw() {
    if (!this.result || !window.Plotly) return;
    const { data } = this.result;
    const gd = this.$("plot-sweep");
    const size = rootFontSize();
    const layout = {
      font: { family: FONT_FAMILY, size: plotFontSize() }, paper_bgcolor: "#fff", plot_bgcolor: "#fff",
      margin: { l: 70, r: 24, t: 30, b: 50 }, hovermode: "closest", showlegend: true,
      legend: { orientation: "h", x: 0, y: 1.0, yanchor: "bottom" },
    };
    let traces;
    const params = data.parameters;
    const px = params[0], specX = this.state.specs.get(px);
    const x = this.#conv(px, data.columns[px]);
    const xType = specX.scale === "log" ? "log" : "linear";
    if (params.length === 1) {
      const n = data.outputs.length, gap = 0.06;
      const h = (1 - gap * (n - 1)) / n;
      traces = data.outputs.map((o, k) => ({
        type: "scatter", mode: "lines", x, y: data.columns[o], name: this.#outputLabel(o), xaxis: "x",
        yaxis: k ? `y${k + 1}` : "y", line: { color: LINE_COLORS[k % LINE_COLORS.length], width: 2 },
        hovertemplate: `${this.#outputLabel(o)} %{y:.5g} ${unitLabel(data.units[o])}<br>%{x:.4g}<extra></extra>`,
      }));
      layout.xaxis = { title: { text: this.#axisTitle(px) }, type: xType, gridcolor: C.grid, anchor: `y${n > 1 ? n : ""}` };
      data.outputs.forEach((o, k) => {
        const top = 1 - k * (h + gap);
        layout[k ? `yaxis${k + 1}` : "yaxis"] = {
          domain: [Math.max(0, top - h), top], gridcolor: C.grid, zeroline: false, automargin: true,
          title: { text: `${this.#outputLabel(o).split(" ").slice(-1)[0]} [${unitLabel(data.units[o]) || "–"}]`, font: { size: size * 0.75 } },
          ...(k ? { anchor: "x" } : {}),
        };
      });
      layout.height = undefined;
    } else {
      const py = params[1];
      const [n1, n2] = data.shape;
      const show = this.$("sweep-show").value || data.outputs[0];
      const col = data.columns[show];
      const xs = x.filter((_, i) => i % n2 === 0);
      const ys = this.#conv(py, data.columns[py].slice(0, n2));
      const z = ys.map((_, j) => xs.map((__, i) => col[i * n2 + j])); // rows along the second parameter
      const contour = this.$("sweep-style").value === "contour";
      traces = [{
        type: contour ? "contour" : "heatmap", x: xs, y: ys, z, colorscale: "Viridis", name: this.#outputLabel(show),
        showlegend: false, ...(contour ? { contours: { showlabels: true } } : { zsmooth: false }),
        colorbar: { thickness: 10, title: { text: `${unitLabel(data.units[show])}`, side: "right" } },
        hovertemplate: `%{x:.4g}, %{y:.4g}<br>${this.#outputLabel(show)} %{z:.5g} ${unitLabel(data.units[show])}<extra></extra>`,
      }];
      layout.xaxis = { title: { text: this.#axisTitle(px) }, type: xType, gridcolor: C.grid };
      layout.yaxis = { title: { text: this.#axisTitle(py) }, gridcolor: C.grid,
                       type: this.state.specs.get(py).scale === "log" ? "log" : "linear" };
      layout.annotations = [{ text: this.#outputLabel(show), xref: "paper", yref: "paper", x: 0, y: 1, yanchor: "bottom",
                              xanchor: "left", showarrow: false }];
      void n1;
    }
    this.base = traces.length;
    const marks = this.#markTraces();
    Object.assign(layout, { shapes: this.#markShapes() });
    await Plotly.react(gd, [...traces, ...marks], layout, { responsive: true, displaylogo: false,
      showSendToCloud: false, showEditInChartStudio: false,
      modeBarButtonsToRemove: ["lasso2d", "select2d", "sendChartToCloud"] });
    untabModebar(gd);
    gd.dataset.rendered = String(Number(gd.dataset.rendered || 0) + 1);
    if (!gd.dataset.clickHook) {
      gd.dataset.clickHook = "1";
      gd.on("plotly_click", (ev) => this.#clicked(ev));
    }
  }

  // The current setting and the snapshots: vertical lines (1-D) or markers (2-D).
  #points() {
    const snaps = this.compare ? this.compare.snapshots : [];
    return [{ name: "current", color: C.marker, params: this.state.params },
      ...snaps.map((s) => ({ name: s.name, color: s.color, params: s.params }))];
  }

  #value(params, path) { const [g, k] = path.split("."); return params[g][k]; }

  #markShapes() {
    const params = this.result?.data.parameters;
    if (!params || params.length !== 1) return [];
    return this.#points().map((p) => {
      const v = this.#conv(params[0], this.#value(p.params, params[0]));
      return { type: "line", xref: "x", yref: "paper", x0: v, x1: v, y0: 0, y1: 1,
               line: { color: p.color, width: p.name === "current" ? 1.5 : 1.3, dash: p.name === "current" ? "solid" : "dash" } };
    });
  }

  #markTraces() {
    const params = this.result?.data.parameters;
    if (!params || params.length !== 2) return [];
    return this.#points().map((p) => ({
      type: "scatter", mode: "markers+text", name: p.name, text: [p.name === "current" ? "" : p.name],
      textposition: "top center", textfont: { color: p.color },
      x: [this.#conv(params[0], this.#value(p.params, params[0]))], y: [this.#conv(params[1], this.#value(p.params, params[1]))],
      marker: { symbol: "x-thin-open", size: 13, line: { width: 3, color: p.color }, color: p.color },
      hovertemplate: `${p.name} %{x:.4g}, %{y:.4g}<extra></extra>`,
    }));
  }

  // Move the marks without drawing the sweep again.
  #marks() {
    const gd = this.$("plot-sweep");
    if (!this.result || !gd._fullLayout) return;
    if (this.result.data.parameters.length === 1) { Plotly.relayout(gd, { shapes: this.#markShapes() }); return; }
    const marks = this.#markTraces();
    const idx = gd.data.map((_, i) => i).slice(this.base);
    Plotly.deleteTraces(gd, idx).then(() => Plotly.addTraces(gd, marks));
  }

  // A click on the plot sets the swept parameters to the point clicked.
  #clicked(ev) {
    const pt = ev.points?.[0];
    if (!pt || !this.result) return;
    const params = this.result.data.parameters;
    const coords = params.length === 1 ? [pt.x] : [pt.x, pt.y];
    params.forEach((path, i) => {
      const spec = this.state.specs.get(path);
      let si = this.units.toSI(Number(coords[i]), this.state.unitOf(path));
      si = spec.type === "int" ? Math.round(si) : Number(si.toPrecision(10));
      this.state.set(path, si, { origin: "sweep" });
    });
  }

  #changed(change) {
    if (change.kind === "units") {
      for (const i of [0, 1]) this.#rangeFromSlider(i);
      this.#draw();
      return;
    }
    if (this.outputs.length) this.#fillChoices();
    if (!this.result) return;
    // the sweep was made at another setting of the parameters it holds fixed
    const varied = new Set(this.result.data.parameters);
    const base = this.result.body;
    const same = [...this.state.specs.values()].every((s) => varied.has(s.path)
      || base[s.group][s.key] === this.state.params[s.group][s.key]);
    this.card.classList.toggle("stale", !same);
    this.#marks();
  }
}
