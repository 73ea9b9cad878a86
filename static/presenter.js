// Presenter mode, for a projector: large type, only the plots in question (a lesson's, or those chosen
// in the explorer) sized to the screen, no parameters sidebar, top bar or methods table, and the
// keyboard (or a presentation remote) to step through a lesson.
//
// Reached from the toolbar's "Present" button and from the address, `present=1` (a lesson's plots,
// or the first plots of the page) or `present=<plot>,<plot>` (those plots), so it can be bookmarked.
// Keys while presenting: → or Page Down shows the answer of the open question, then goes on to the
// next one; ← or Page Up goes back; 1-9 pick a choice; Esc leaves presenter mode.

const el = (id) => document.getElementById(id);

function typing(target) {
  return target instanceof HTMLElement
    && (target.isContentEditable || ["INPUT", "SELECT", "TEXTAREA"].includes(target.tagName));
}

export class Presenter {
  constructor(explorer, lessons, summary) {
    this.explorer = explorer;
    this.lessons = lessons;
    this.summary = summary;
    this.on = false;
    this.chosen = null; // plot ids shown in the explorer while presenting (null: the default)
  }

  // Before the explorer starts: the address's presenter mode, and its part of the address.
  init() {
    this.explorer.addQueryPart(() => this.query());
    const raw = new URLSearchParams(window.location.search).get("present");
    if (raw === null || raw === "0") return;
    this.on = true;
    const ids = raw === "1" ? [] : raw.split(",").filter(Boolean);
    this.chosen = ids.length ? ids : null;
    if (!this.lessons.lesson) this.explorer.showOnly(this.#plots());
  }

  query() {
    if (!this.on) return "";
    return `present=${this.chosen ? this.chosen.map(encodeURIComponent).join(",") : "1"}`;
  }

  // After the lessons have mounted: the button, the presenter's bar and the keys.
  mount() {
    const known = new Set(this.#ids());
    if (this.chosen) this.chosen = this.chosen.filter((id) => known.has(id));
    if (this.chosen && !this.chosen.length) this.chosen = null;
    const button = el("present-button");
    button?.addEventListener("click", () => this.enter());
    this.#buildBar();
    this.lessons.onLeave = () => { if (this.on) this.explorer.showOnly(this.#plots()); this.#title(); this.fit(); };
    document.addEventListener("cmp:lesson", () => { this.#title(); if (this.on) this.fit(); });
    this.explorer.onUpdated(() => this.#title());
    document.addEventListener("keydown", (e) => this.#key(e));
    window.addEventListener("resize", () => { if (this.on) this.fit(); });
    if (this.on) this.#apply();
  }

  #ids() { return this.explorer.cards.order.map((c) => c.dataset.plot); }

  // The plots shown in the explorer while presenting: those chosen, else the first two of the page.
  #plots() {
    if (this.chosen) return this.chosen;
    const ids = this.#ids();
    return ids.length ? ids.slice(0, 2) : ["torque-time", "e-maps"];
  }

  // Presenter mode on; `ids`: the explorer's plots to show (default: those on screen now, at most four).
  enter(ids = null) {
    if (!this.on && !ids && !this.lessons.lesson) {
      const cards = this.explorer.cards;
      const seen = this.#ids().filter((id) => !cards.hidden.has(id) && cards.visible.get(id)
        && !el(`card-${id}`)?.hidden);
      if (seen.length) ids = seen.slice(0, 4);
    }
    if (ids) this.chosen = ids;
    this.on = true;
    this.#apply();
    this.explorer.syncUrl();
  }

  leave() {
    if (!this.on) return;
    this.on = false;
    document.documentElement.classList.remove("presenting");
    el("presenter-bar").hidden = true;
    el("present-button")?.setAttribute("aria-pressed", "false");
    el("plots").style.removeProperty("--plot-height");
    el("plots").style.removeProperty("grid-template-columns");
    if (!this.lessons.lesson) this.explorer.showOnly(null);
    this.#redraw();
    this.explorer.syncUrl();
    el("present-button")?.focus();
  }

  #apply() {
    document.documentElement.classList.add("presenting");
    el("presenter-bar").hidden = false;
    el("present-button")?.setAttribute("aria-pressed", "true");
    if (!this.lessons.lesson) this.explorer.showOnly(this.#plots());
    this.#title();
    this.fit();
  }

  // ----------------------------------------------------------------- the bar
  #buildBar() {
    const bar = document.createElement("div");
    bar.id = "presenter-bar";
    bar.className = "presenter-bar";
    bar.setAttribute("role", "region");
    bar.setAttribute("aria-label", "Presenter mode");
    bar.hidden = true;
    bar.innerHTML = `
      <p class="presenter-title" id="presenter-title"></p>
      <p class="presenter-keys" id="presenter-keys"></p>
      <details class="presenter-plots" id="presenter-plots"><summary>Plots</summary>
        <fieldset id="presenter-plot-list"><legend class="visually-hidden">Plots shown</legend></fieldset></details>
      <button type="button" id="presenter-print">Print summary</button>
      <button type="button" id="presenter-exit" title="Leave presenter mode (Esc)">Leave presenter mode</button>`;
    document.querySelector(".topbar").after(bar);
    const list = el("presenter-plot-list");
    for (const card of this.explorer.cards.order) {
      const id = card.dataset.plot;
      const label = document.createElement("label");
      const box = document.createElement("input");
      box.type = "checkbox";
      box.value = id;
      box.id = `present-plot-${id}`;
      box.addEventListener("change", () => {
        const picked = [...list.querySelectorAll("input:checked")].map((b) => b.value);
        this.chosen = picked.length ? picked : null;
        if (!this.lessons.lesson) this.explorer.showOnly(this.#plots());
        this.explorer.syncUrl();
        this.fit();
      });
      label.append(box, ` ${card.querySelector("h2")?.textContent ?? id}`);
      list.appendChild(label);
    }
    el("presenter-print").addEventListener("click", () => this.summary?.open());
    el("presenter-exit").addEventListener("click", () => this.leave());
  }

  // (after every update cycle: each text and flag written only where it changes)
  #title() {
    if (!el("presenter-title")) return;
    const l = this.lessons.lesson;
    const put = (id, key, value) => { if (el(id)[key] !== value) el(id)[key] = value; };
    put("presenter-title", "textContent", l ? `${l.title} · prediction ${this.lessons.step + 1} of ${l.prediction.length}`
      : "CMP Friction Explorer");
    put("presenter-keys", "textContent", l ? "→ / Page Down: answer, then next · ← / Page Up: back · 1–9: pick · Esc: leave"
      : "Esc: leave presenter mode");
    put("presenter-plots", "hidden", Boolean(l));
    put("presenter-print", "hidden", !l && !this.summary?.records.size);
    const shown = new Set(this.#plots());
    for (const box of el("presenter-plot-list").querySelectorAll("input")) box.checked = shown.has(box.value);
  }

  // ----------------------------------------------------------------- the plots fill the screen
  // The plots shown fill the area under the headline: in the number of columns that gives each the
  // largest plot of a landscape shape (width up to 1.5 times its height), equal shares of the height.
  fit() {
    if (!this.on) return;
    requestAnimationFrame(() => {
      const plots = el("plots"), main = el("main");
      const cards = [...plots.children].filter((c) => c.classList.contains("card") && !c.hidden);
      if (!cards.length) return;
      const gd = cards[0].querySelector(".plot");
      const chrome = gd ? cards[0].offsetHeight - gd.offsetHeight : 60;
      const gap = parseFloat(getComputedStyle(plots).rowGap) || 10;
      const top = plots.getBoundingClientRect().top - main.getBoundingClientRect().top + main.scrollTop;
      const pad = parseFloat(getComputedStyle(main).paddingBottom) || 0;
      const avail = main.clientHeight - top - pad - 4, width = plots.clientWidth;
      const narrow = window.matchMedia("(max-width: 899px)").matches;
      let best = { score: -1, cols: 1, height: 300 };
      for (let cols = 1; cols <= (narrow ? 1 : Math.min(cards.length, 3)); cols++) {
        const rows = Math.ceil(cards.length / cols);
        const w = (width - (cols - 1) * gap) / cols;
        const h = Math.floor((avail - rows * chrome - (rows - 1) * gap) / rows);
        const score = Math.min(w, 1.5 * h);
        if (w >= 380 && score > best.score) best = { score, cols, height: h };
      }
      const height = narrow ? Math.min(Math.max(best.height, 300), 480) : Math.max(best.height, 260);
      plots.style.setProperty("--plot-height", `${height}px`);
      plots.style.gridTemplateColumns = `repeat(${best.cols}, minmax(0, 1fr))`;
      this.#redraw();
    });
  }

  // Draw the shown plots again: at their new size, and with type the size of the page's.
  #redraw() {
    const cards = this.explorer.cards;
    for (const def of cards.due(true)) cards.draw(def, true);
    cards.resize();
  }

  // ----------------------------------------------------------------- keys
  #key(e) {
    if (!this.on || e.defaultPrevented || e.ctrlKey || e.metaKey || e.altKey || typing(e.target)) return;
    if (this.summary?.isOpen) return;
    const lessons = this.lessons;
    if (e.key === "Escape") {
      const help = el("help-popover");
      if (help && !help.hidden) return; // Esc closes the help first
      e.preventDefault();
      this.leave();
    } else if (lessons.lesson && (e.key === "ArrowRight" || e.key === "PageDown")) {
      e.preventDefault();
      lessons.advance();
    } else if (lessons.lesson && (e.key === "ArrowLeft" || e.key === "PageUp")) {
      e.preventDefault();
      lessons.back();
    } else if (lessons.lesson && /^[1-9]$/.test(e.key)) {
      const i = Number(e.key) - 1;
      if (i < lessons.lesson.prediction[lessons.step].choices.length) { e.preventDefault(); lessons.choose(i); }
    }
  }
}
