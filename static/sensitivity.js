// The sensitivity card: which knobs move an output (POST /api/sensitivity).
//
// The tornado shows the elasticities d ln y / d ln x of the chosen output at the current setting,
// largest |value| on top, each bar named by the parameter's symbol in the paper, with the server's
// one-line reading of it on hover and listed under the plot; it follows the sliders (it joins the
// explorer's update cycle while it is on screen). The Sobol' form estimates first-order and total
// indices with their confidence intervals over ranges (the slider ranges) of chosen parameters.

import { ApiError, EarlyRequest, isAbort, postJSON } from "./api.js";
import { fmt } from "./format.js";
import { FONT_FAMILY, PALETTE as C, plotFontSize } from "./palette.js";
import { untabModebar } from "./cards.js";
import { moveBarsInPlace } from "./inplace_bar.js";
import { onRerange } from "./redraw.js";

export const TORNADO_BARS = 12; // the largest this many are drawn; the rest are counted
const SAMPLES = [64, 128, 256, 512, 1024, 2048, 4096];
const STALE_MS = 200; // the tornado dims when its answer takes longer (in a drag it would flicker)

// Elasticities this close (relative) are equal to what the differences resolve (their truncation error
// is h^2 = 1e-6 times the curvature: 1/θ gives -1.000001) and to what the chart shows (a tenth of a
// pixel, three digits): parameters entering as one product (p R², v_p T_c / L) tie, and keep one
// order from one setting to the next.
const TIE = 1e-4;

// The bars of a tornado: [{path, value, kind, reason, symbol}], nonzero and finite, by |value|
// descending, ties by parameter path; `rest` counts those left out (zero or undefined, or past `limit`).
export function tornadoBars(answer, output, limit = TORNADO_BARS) {
  const el = answer.elasticities[output] || {};
  const all = Object.entries(el).filter(([, v]) => v !== null && Number.isFinite(v) && v !== 0)
    .map(([path, value]) => ({ path, value, kind: answer.kinds[path], reason: answer.reasons[output][path],
                               symbol: answer.parameter_info[path]?.symbol || path }))
    .sort((a, b) => Math.abs(b.value) - Math.abs(a.value));
  // each run of ties (each within TIE of the run's largest) in path order
  const bars = [];
  for (let i = 0; i < all.length;) {
    let j = i + 1;
    while (j < all.length && Math.abs(all[i].value) - Math.abs(all[j].value) <= TIE * Math.abs(all[i].value)) j++;
    bars.push(...all.slice(i, j).sort((a, b) => a.path.localeCompare(b.path)));
    i = j;
  }
  return { bars: bars.slice(0, limit), rest: Object.keys(el).length - Math.min(bars.length, limit) };
}

function layoutBase({ margin, ...extra }) {
  return { font: { family: FONT_FAMILY, size: plotFontSize() }, paper_bgcolor: "#fff", plot_bgcolor: "#fff",
           margin: { l: 90, r: 24, t: 30, b: 46, ...margin }, hovermode: "closest", ...extra };
}

const CONFIG = { responsive: true, displaylogo: false, showSendToCloud: false, showEditInChartStudio: false,
  modeBarButtonsToRemove: ["lasso2d", "select2d", "sendChartToCloud"] };

export class SensitivityCard {
  constructor(explorer, outputs) {
    this.explorer = explorer;
    this.state = explorer.state;
    this.registry = explorer.registry;
    this.outputs = [];
    this.output = "spindle_torque";
    this.ready = outputs.then((list) => { this.outputs = list; });
    this.drawnKey = null;
    this.dimTimer = null;
    this.shown = null; // the tornado as last handed to plotly or moved in place, {traces, layout}
    this.controller = null;
    this.onScreen = true;
    this.early = new EarlyRequest(); // the elasticities asked for ahead (prefetch)
    this.card = this.#build();
    explorer.addCard(this.card);
    explorer.addPart({ update: ({ state, all }) => this.update({ state, all }),
                       prefetch: ({ state }) => this.prefetch({ state }) });
    this.state.subscribe((change) => { if (change.kind !== "units") this.#fillChoices(); });
    // a lesson may name the output the card starts on
    document.addEventListener("cmp:lesson", (e) => { if (e.detail?.output) this.setOutput(e.detail.output); });
  }

  #build() {
    const card = document.createElement("article");
    card.className = "card wide whatif";
    card.id = "card-sensitivity";
    card.dataset.plot = "sensitivity";
    card.innerHTML = `<header><h2>Sensitivity: which knobs matter</h2>
        <span class="options"><label title="The output whose sensitivities are shown">output
          <select id="sens-output"></select></label></span></header>
      <div class="plot" id="plot-sensitivity" role="figure" aria-label="Tornado chart of the elasticities"></div>
      <p class="plot-error" hidden></p>
      <ol class="sens-reasons" id="sens-reasons" aria-label="What each bar says"></ol>
      <p class="explain">Each bar is the elasticity ∂ln y/∂ln x of the output at the current setting: the percent change of the
        output for one percent more of the parameter (central differences, §7), largest on top. A hatched bar belongs to a
        parameter at zero, where the change over its slider range is shown instead.</p>
      <details class="sobol" id="sobol-box"><summary>Global: Sobol' indices over ranges</summary>
        <form class="whatif-form" id="sobol-form">
          <fieldset><legend>parameters (over their slider ranges)</legend><span id="sobol-params"></span></fieldset>
          <label title="Base sample size N; the model runs N (d + 2) times">samples <select id="sobol-samples">
            ${SAMPLES.map((n) => `<option value="${n}"${n === 256 ? " selected" : ""}>${n}</option>`).join("")}</select></label>
          <button type="submit" class="primary" id="sobol-run">Run</button>
          <span class="whatif-status" id="sobol-status" role="status" aria-live="polite"></span>
        </form>
        <div class="plot" id="plot-sobol" role="figure" aria-label="Sobol' indices" hidden></div>
        <p class="plot-error" id="sobol-error" hidden></p>
        <p class="explain">First-order S1 (the share of the output's variance a parameter explains alone) and total ST
          (with all its interactions) over independent uniform inputs, with 95 % bootstrap intervals (§7).</p>
      </details>`;
    const $ = (id) => card.querySelector(`#${id}`);
    this.$ = $;
    $("sens-output").addEventListener("change", () => this.setOutput($("sens-output").value));
    $("sobol-form").addEventListener("submit", (e) => { e.preventDefault(); this.runSobol(); });
    if ("IntersectionObserver" in window) {
      new IntersectionObserver((entries) => {
        const was = this.onScreen;
        this.onScreen = entries.some((e) => e.isIntersecting);
        if (this.onScreen && !was) this.update({ all: true });
      }).observe(card);
    }
    return card;
  }

  async mount() {
    await this.ready;
    this.#fillChoices();
  }

  setOutput(name) {
    this.output = name;
    if (this.outputs.length) this.#fillChoices();
    this.update({ all: true });
  }

  #fillChoices() {
    if (!this.outputs.length) return;
    const kind = this.state.get("tool.kind");
    const list = this.outputs.filter((o) => o.tools.includes(kind));
    if (!list.some((o) => o.name === this.output)) this.output = list[0]?.name ?? "spindle_torque";
    const sel = this.$("sens-output");
    if (sel.dataset.kind !== kind) {
      sel.dataset.kind = kind;
      sel.innerHTML = "";
      for (const o of list) {
        const opt = document.createElement("option");
        opt.value = o.name;
        opt.textContent = o.label;
        opt.title = o.description;
        sel.appendChild(opt);
      }
      this.#fillSobolParams(kind);
    }
    sel.value = this.output;
  }

  #fillSobolParams(kind) {
    const box = this.$("sobol-params");
    const front = new Set(this.registry.front || []);
    box.innerHTML = "";
    for (const s of this.registry.parameters) {
      if (s.type !== "float" || s.slider_min === null || (s.tools?.length && !s.tools.includes(kind))) continue;
      const label = document.createElement("label");
      label.title = s.description;
      const cb = document.createElement("input");
      cb.type = "checkbox";
      cb.value = s.path;
      cb.checked = front.has(s.path);
      label.append(cb, ` ${s.symbol || s.label}`);
      box.appendChild(label);
    }
  }

  // ----------------------------------------------------------------- the tornado (local)
  #request(state) {
    return { ...state.params, sensitivity: { method: "local", outputs: [this.output] } };
  }

  // Ask for the elasticities at `state` now, for the update cycle that will draw it (the explorer's
  // next one during a drag), while the one before is drawn.
  prefetch({ state }) {
    if (this.card.hidden || !this.onScreen || !this.outputs.length) return;
    const body = this.#request(state);
    const key = JSON.stringify(body);
    if (key === this.drawnKey || key === this.pendingKey) return;
    this.early.ask(key, "/api/sensitivity", body);
  }

  // Part of the explorer's update cycle: the elasticities at the setting it draws (default the
  // store's), when on screen.
  async update({ state = this.state, all = false } = {}) {
    if (this.card.hidden || (!all && !this.onScreen)) return;
    await this.ready;
    this.#fillChoices();
    const body = this.#request(state);
    const key = JSON.stringify(body);
    if (key === this.drawnKey) return undefined;
    if (key === this.pendingKey) return this.pending;
    this.controller?.abort();
    const { controller, promise } = this.early.take(key, "/api/sensitivity", body);
    this.controller = controller;
    this.pendingKey = key;
    clearTimeout(this.dimTimer);
    this.dimTimer = setTimeout(() => this.card.classList.add("stale"), STALE_MS);
    this.pending = promise
      .then((answer) => { if (this.controller === controller) { this.drawnKey = key; return this.#drawTornado(answer); } })
      .catch((err) => { if (!isAbort(err)) this.#error(err); })
      .finally(() => {
        if (this.controller !== controller) return;
        clearTimeout(this.dimTimer);
        this.controller = null;
        this.pendingKey = null;
      });
    return this.pending;
  }

  #error(err) {
    this.card.classList.add("stale"); // the chart is of an older setting
    const box = this.card.querySelector(".plot-error");
    box.hidden = false;
    box.textContent = err instanceof ApiError ? err.detail.map((d) => d.msg).join(" · ") : err.message;
  }

  async #drawTornado(answer) {
    const out = this.output;
    const { bars, rest } = tornadoBars(answer, out);
    const gd = this.$("plot-sensitivity");
    this.card.querySelector(".plot-error").hidden = true;
    const label = answer.output_info?.[out]?.label ?? out;
    const traces = [{
      type: "bar", orientation: "h", y: bars.map((b) => b.symbol), x: bars.map((b) => b.value),
      customdata: bars.map((b) => b.reason), text: bars.map((b) => `${b.value > 0 ? "+" : ""}${fmt(b.value, 3)}`),
      textposition: "outside", cliponaxis: false, name: "elasticity",
      marker: { color: bars.map((b) => (b.value > 0 ? C.spindle : C.roller)),
                pattern: { shape: bars.map((b) => (b.kind === "elasticity" ? "" : "/")) } },
      hovertemplate: "%{y}: %{x:.4g}<br>%{customdata}<extra></extra>",
    }];
    const layout = layoutBase({
      xaxis: { title: { text: `elasticity of ${label}  (% per % of the parameter)` }, gridcolor: C.grid,
               zeroline: true, zerolinecolor: C.zeroline },
      yaxis: { type: "category", autorange: "reversed", automargin: true, categoryorder: "array",
               categoryarray: bars.map((b) => b.symbol) },
      // room on the right for the value label of a bar that grows over the next steps (inplace_bar.js)
      margin: { r: 48 }, showlegend: false, bargap: 0.25,
      annotations: rest ? [{ text: `${rest} more with no effect here`, xref: "paper", yref: "paper", x: 1, y: 0,
                             xanchor: "right", yanchor: "bottom", showarrow: false, font: { color: C.note } }] : [],
    });
    // the bars moved in place when only their lengths changed (inplace_bar.js), else drawn anew
    if (!this.explorer.fullDraw && moveBarsInPlace(gd, this.shown, traces, layout)) {
      this.shown = { traces, layout };
      gd._inPlace = true;
    } else {
      await this.#react(gd, traces, layout);
    }
    gd.dataset.rendered = String(Number(gd.dataset.rendered || 0) + 1);
    gd.dataset.output = out;
    const list = this.$("sens-reasons");
    // one item per bar, in the bars' order: built anew when the parameters or their order change,
    // else each item's text rewritten where it differs (the reasons quote values that move each step)
    const items = [...list.children];
    if (items.length !== bars.length || bars.some((b, i) => items[i].dataset.parameter !== b.path)) {
      list.replaceChildren(...bars.map((b) => {
        const li = document.createElement("li");
        li.dataset.parameter = b.path;
        li.append(document.createElement("strong"), "");
        return li;
      }));
    }
    bars.forEach((b, i) => {
      const [sym, text] = list.children[i].childNodes;
      if (sym.textContent !== `${b.symbol}: `) sym.textContent = `${b.symbol}: `;
      if (text.data !== b.reason) text.data = b.reason;
    });
    this.card.classList.remove("stale");
  }

  async #react(gd, traces, layout) {
    this.shown = { traces, layout: JSON.parse(JSON.stringify(layout)) }; // (plotly writes its ranges into the layout)
    gd._inPlace = false;
    await Plotly.react(gd, traces, layout, CONFIG);
    untabModebar(gd);
    // after bars moved in place, an autoscale or a resize draws the chart anew from what it shows
    // (new arrays: plotly recomputes its extremes)
    onRerange(gd, () => {
      const { traces: shown, layout: drawn } = this.shown;
      this.#react(gd, shown.map((t) => ({ ...t, x: [...t.x] })), JSON.parse(JSON.stringify(drawn)));
    });
  }

  // ----------------------------------------------------------------- Sobol' indices
  async runSobol() {
    const params = [...this.$("sobol-params").querySelectorAll("input:checked")].map((x) => x.value);
    const status = this.$("sobol-status"), err = this.$("sobol-error");
    err.hidden = true;
    if (params.length < 2) { status.textContent = "Pick at least two parameters."; return; }
    const samples = Number(this.$("sobol-samples").value);
    const body = { ...this.state.params, sensitivity: { method: "sobol", outputs: [this.output], parameters: params,
                                                        samples, seed: 0 } };
    const t0 = performance.now();
    status.innerHTML = `<span class="spinner dark"></span> ${(samples * (params.length + 2)).toLocaleString()} model runs… <span class="elapsed"></span>`;
    const tick = setInterval(() => {
      const e = status.querySelector(".elapsed");
      if (e) e.textContent = `${((performance.now() - t0) / 1000).toFixed(1)} s`;
    }, 100);
    this.$("sobol-run").disabled = true;
    try {
      const answer = await postJSON("/api/sensitivity", body);
      await this.#drawSobol(answer);
      status.textContent = `${answer.evaluations.toLocaleString()} runs in ${((performance.now() - t0) / 1000).toFixed(1)} s`;
    } catch (e) {
      status.textContent = "";
      err.hidden = false;
      err.textContent = e instanceof ApiError ? e.detail.map((d) => d.msg).join(" · ") : e.message;
    } finally {
      clearInterval(tick);
      this.$("sobol-run").disabled = false;
    }
  }

  async #drawSobol(answer) {
    const out = answer.outputs[0];
    const idx = answer.indices[out];
    const order = Object.keys(idx).sort((a, b) => (idx[b].ST ?? 0) - (idx[a].ST ?? 0));
    const sym = (p) => answer.parameter_info[p]?.symbol || p;
    const bar = (k, name, color) => ({
      type: "bar", orientation: "h", name, y: order.map(sym), x: order.map((p) => idx[p][k]),
      error_x: { type: "data", array: order.map((p) => idx[p][`${k}_conf`] ?? 0), visible: true, color: C.ink },
      marker: { color }, customdata: order.map((p) => answer.parameter_info[p]?.description ?? p),
      hovertemplate: `${name} %{x:.3f}<br>%{customdata}<extra>%{y}</extra>`,
    });
    const gd = this.$("plot-sobol");
    gd.hidden = false;
    const layout = layoutBase({
      barmode: "group", legend: { orientation: "h", x: 0, y: 1, yanchor: "bottom" },
      xaxis: { title: { text: `share of the variance of ${answer.output_info?.[out]?.label ?? out}` }, gridcolor: C.grid,
               range: [Math.min(0, ...order.map((p) => (idx[p].S1 ?? 0) - (idx[p].S1_conf ?? 0))) - 0.02, 1.05] },
      yaxis: { type: "category", autorange: "reversed", automargin: true },
    });
    await Plotly.react(gd, [bar("S1", "first order S1", C.spindle), bar("ST", "total ST", C.roller)], layout, CONFIG);
    untabModebar(gd);
    gd.dataset.rendered = String(Number(gd.dataset.rendered || 0) + 1);
  }
}
