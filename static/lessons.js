// Guided lessons (lessons/*.toml through /api/lessons): a menu, a panel beside the plots, predictions.
//
// Opening a lesson sets its parameters on top of the defaults (through the explorer's store, as the
// sliders do), shows only its plots (explorer.showOnly) in its order (and the 3D view when the lesson asks for it) and
// marks them. Each prediction is asked with the sliders locked; the learner picks a choice, and
// "Show me" applies the prediction's `try` change, then shows whether the pick was right, the
// explanation, the equation and the model's own numbers before and after (from the answer endpoint).
// The URL carries lesson=<id>&step=<n> (1-based) and, once the answer is shown, pick=<choice>
// (1-based; 0: shown without a pick, as a presenter may), so reloading or sharing the address returns
// to the same place. Each step is an entry of the browser's history: Back and Forward step through
// the lesson, restoring the step and the settings its address holds.
//
// Quantities in a lesson's text ({{0.70 m/s}}, lesson_text.js) and the model's numbers are shown in
// the units on screen, the units of the plots; every answer shown is recorded for the printable
// summary (summary.js, `onAnswer`).

import { getJSON } from "./api.js";
import { fmt } from "./format.js";
import { lessonText } from "./lesson_text.js";
import { unitLabel } from "./units.js";

const el = (id) => document.getElementById(id);
const clone = (x) => JSON.parse(JSON.stringify(x));

// `b` laid over `a`, group by group ({group: {key: value}}).
function merged(a, b) {
  const out = clone(a || {});
  for (const [g, values] of Object.entries(b || {})) out[g] = { ...(out[g] || {}), ...values };
  return out;
}

function intParam(q, name) {
  const raw = q.get(name);
  if (raw === null || !/^\d+$/.test(raw)) return null;
  return Number(raw);
}

// A model number for the answer: significant digits, float noise below 1e-12 shown as zero.
function shown(x) {
  if (x === null || x === undefined) return "–";
  return Math.abs(x) < 1e-12 ? "0" : fmt(x, 4);
}

export class Lessons {
  constructor(explorer) {
    this.explorer = explorer;
    this.state = explorer.state;
    this.list = [];
    this.lessons = new Map(); // id -> lesson (from the API)
    this.answers = new Map(); // "id/index" -> answer
    this.lesson = null;
    this.step = 0;
    this.pick = null;
    this.revealed = false;
    this.saved = null; // what the explorer showed before the first lesson was opened
    this.seq = 0; // guards the answer request against a newer step
    this.onAnswer = null; // (record) => void, once the model's numbers behind a shown answer are in
    this.onLeave = null; // () => void, after the lesson is left (the presenter lays the plots out again)
  }

  // Lesson text with its quantities in the units on screen, on one line.
  text(raw) { return lessonText(String(raw ?? "").replace(/\s*\n\s*/g, " "), { state: this.state, units: this.explorer.units }); }

  // Before the explorer starts: the list, and the lesson of the URL applied to the state.
  async init() {
    this.explorer.addQueryPart(() => this.query());
    try {
      this.list = (await getJSON("/api/lessons")).lessons;
    } catch (err) {
      console.warn("lessons unavailable:", err);
      return;
    }
    const q = new URLSearchParams(window.location.search);
    const id = q.get("lesson");
    if (!id) return;
    if (!this.list.some((x) => x.id === id)) {
      this.notice = `There is no lesson "${id}"; the lessons are listed under Lessons.`;
      return;
    }
    try {
      const lesson = await this.#get(id);
      this.saved = this.state.snapshot();
      this.lesson = lesson;
      const n = lesson.prediction.length;
      const step = intParam(q, "step");
      this.step = step !== null && step >= 1 && step <= n ? step - 1 : 0;
      const pick = intParam(q, "pick");
      const choices = lesson.prediction[this.step].choices.length;
      this.pick = pick !== null && pick >= 1 && pick <= choices ? pick - 1 : null;
      this.revealed = this.pick !== null || pick === 0;
      this.state.replace(this.#stepParams(), { origin: "lesson" });
      this.explorer.showOnly(lesson.plots, { highlight: true });
      this.#announce();
    } catch (err) {
      this.notice = `The lesson could not be opened: ${err.message}`;
      this.lesson = null;
    }
  }

  // After the explorer has built its cards: the menu, the panel, and the URL's lesson on screen.
  mount() {
    this.#buildMenu();
    this.#buildPanel();
    if (this.notice) {
      const box = el("global-error");
      box.hidden = false;
      box.textContent = this.notice;
    }
    if (this.lesson) {
      this.#layout();
      this.#render();
      if (this.revealed) this.#showAnswer(false);
    }
    window.addEventListener("popstate", () => this.#fromLocation());
    this.state.subscribe((change) => { // the lesson's quantities follow the units switch
      if (change.kind !== "units" || !this.lesson) return;
      this.#render();
      if (this.revealed) this.#showAnswer(false);
    });
  }

  // Back or Forward: the lesson, step and answer of the address, with the settings it holds.
  async #fromLocation() {
    const q = new URLSearchParams(window.location.search);
    const id = q.get("lesson");
    if (!id || !this.list.some((x) => x.id === id)) {
      if (this.lesson) this.leave({ history: false });
      return;
    }
    let lesson;
    try { lesson = await this.#get(id); } catch (_err) { return; }
    if (!this.lesson) this.saved = this.state.snapshot();
    const n = lesson.prediction.length;
    const step = intParam(q, "step");
    this.lesson = lesson;
    this.step = step !== null && step >= 1 && step <= n ? step - 1 : 0;
    const pick = intParam(q, "pick");
    const choices = lesson.prediction[this.step].choices.length;
    this.pick = pick !== null && pick >= 1 && pick <= choices ? pick - 1 : null;
    this.revealed = this.pick !== null || pick === 0;
    this.seq += 1;
    this.state.fromQuery(window.location.search, { origin: "lesson" });
    this.#layout();
    this.#render();
    if (this.revealed) this.#showAnswer(false);
  }

  // A new entry of the browser's history for the step about to be shown (the current one keeps its address).
  #pushEntry() {
    window.history.pushState(null, "", window.location.pathname + window.location.search);
  }

  query() {
    if (!this.lesson) return "";
    const q = new URLSearchParams({ lesson: this.lesson.id, step: String(this.step + 1) });
    if (this.revealed) q.set("pick", String(this.pick === null ? 0 : this.pick + 1));
    return q.toString();
  }

  async #get(id) {
    if (!this.lessons.has(id)) this.lessons.set(id, await getJSON(`/api/lessons/${encodeURIComponent(id)}`));
    return this.lessons.get(id);
  }

  #stepParams() {
    const pr = this.lesson.prediction[this.step];
    const base = merged(merged(this.state.defaults, this.lesson.params), pr.params);  // the question's setting
    return this.revealed ? merged(base, pr.try) : base;
  }

  // ----------------------------------------------------------------- menu
  #buildMenu() {
    const button = el("lessons-button");
    const menu = el("lessons-menu");
    if (!button || !menu) return;
    menu.innerHTML = "";
    const list = document.createElement("ol");
    for (const item of this.list) {
      const li = document.createElement("li");
      const a = document.createElement("a");
      a.href = `/?lesson=${encodeURIComponent(item.id)}`;
      a.dataset.lesson = item.id;
      a.innerHTML = "<span class=\"lesson-item-title\"></span><span class=\"lesson-item-summary\"></span>";
      a.querySelector(".lesson-item-title").textContent = item.title;
      a.querySelector(".lesson-item-summary").textContent = item.summary;
      a.addEventListener("click", (e) => {
        if (e.ctrlKey || e.metaKey || e.shiftKey || e.button !== 0) return; // a new tab or window
        e.preventDefault();
        this.#closeMenu();
        this.open(item.id);
      });
      li.appendChild(a);
      list.appendChild(li);
    }
    menu.appendChild(list);
    button.hidden = this.list.length === 0;
    button.addEventListener("click", () => (menu.hidden ? this.#openMenu() : this.#closeMenu()));
    menu.addEventListener("keydown", (e) => {
      const links = [...menu.querySelectorAll("a")];
      const i = links.indexOf(document.activeElement);
      if (e.key === "Escape") { e.preventDefault(); this.#closeMenu(); button.focus(); }
      else if (e.key === "ArrowDown") { e.preventDefault(); links[(i + 1) % links.length].focus(); }
      else if (e.key === "ArrowUp") { e.preventDefault(); links[(i - 1 + links.length) % links.length].focus(); }
    });
    document.addEventListener("click", (e) => {
      if (!menu.hidden && !menu.contains(e.target) && !button.contains(e.target)) this.#closeMenu();
    });
  }

  #openMenu() {
    const menu = el("lessons-menu");
    menu.hidden = false;
    el("lessons-button").setAttribute("aria-expanded", "true");
    for (const a of menu.querySelectorAll("a")) {
      if (a.dataset.lesson === this.lesson?.id) a.setAttribute("aria-current", "true");
      else a.removeAttribute("aria-current");
    }
    (menu.querySelector("a[aria-current]") || menu.querySelector("a"))?.focus();
  }

  #closeMenu() {
    el("lessons-menu").hidden = true;
    el("lessons-button").setAttribute("aria-expanded", "false");
  }

  // ----------------------------------------------------------------- panel
  #buildPanel() {
    const panel = el("lesson-panel");
    panel.innerHTML = `
      <div class="lesson-head">
        <p class="lesson-count" id="lesson-count"></p>
        <button type="button" id="lesson-leave" title="Back to the explorer as it was">Leave lesson</button>
      </div>
      <h2 id="lesson-title" tabindex="-1"></h2>
      <p class="lesson-summary" id="lesson-summary"></p>
      <div class="lesson-look" role="note" aria-label="What to look at">
        <h3>Look at</h3><p id="lesson-look"></p>
      </div>
      <section class="lesson-prediction" aria-labelledby="lesson-question">
        <p class="lesson-step" id="lesson-step"></p>
        <h3 id="lesson-question"></h3>
        <p class="lesson-hint" id="lesson-hint">Pick your prediction first: the sliders unlock when you press “Show me”.</p>
        <div class="lesson-choices" id="lesson-choices" role="group" aria-labelledby="lesson-question"></div>
        <button type="button" id="lesson-show" class="lesson-show" disabled>Show me</button>
        <div class="lesson-answer" id="lesson-answer" hidden>
          <p class="lesson-verdict" id="lesson-verdict" tabindex="-1"></p>
          <p class="lesson-numbers" id="lesson-numbers" aria-live="polite"></p>
          <p class="lesson-equation"><code id="lesson-equation"></code></p>
          <p class="lesson-explanation" id="lesson-explanation"></p>
          <p class="lesson-hint" id="lesson-after"></p>
        </div>
      </section>
      <nav class="lesson-nav" aria-label="Lesson steps">
        <button type="button" id="lesson-prev">← Previous</button>
        <button type="button" id="lesson-next">Next →</button>
      </nav>
      <p class="lesson-tools"><button type="button" id="lesson-print" title="A printable record of this lesson run: each question, the pick, the model's numbers and the settings">Print summary</button></p>`;
    el("lesson-leave").addEventListener("click", () => this.leave());
    el("lesson-show").addEventListener("click", () => this.reveal());
    el("lesson-prev").addEventListener("click", () => this.#go(-1));
    el("lesson-next").addEventListener("click", () => this.#go(+1));
  }

  async open(id, step = 0) {
    let lesson;
    try {
      lesson = await this.#get(id);
    } catch (err) {
      const box = el("global-error");
      box.hidden = false;
      box.textContent = `The lesson could not be opened: ${err.message}`;
      return;
    }
    if (!this.lesson) this.saved = this.state.snapshot();
    const first = !this.lesson || this.lesson.id !== id;
    this.#pushEntry();
    this.lesson = lesson;
    this.#toStep(Math.min(Math.max(step, 0), lesson.prediction.length - 1));
    this.#layout();
    if (first) el("lesson-title").focus();
  }

  #toStep(step) {
    this.step = step;
    this.pick = null;
    this.revealed = false;
    this.seq += 1;
    this.state.replace(this.#stepParams(), { sim: this.state.simDefaults, origin: "lesson" });
    this.#render();
  }

  #go(delta) {
    const n = this.lesson.prediction.length;
    const target = this.step + delta;
    if (target >= 0 && target < n) {
      this.#pushEntry();
      this.#toStep(target);
      el("lesson-question").focus?.();
      return;
    }
    const i = this.list.findIndex((x) => x.id === this.lesson.id) + Math.sign(delta);
    if (i < 0) return;
    if (i >= this.list.length) { this.leave(); return; }
    this.#get(this.list[i].id).then((l) => this.open(l.id, delta < 0 ? l.prediction.length - 1 : 0));
  }

  // A presenter's "next": show the answer of the open question (with or without a pick), else go on.
  advance() {
    if (!this.lesson) return;
    if (!this.revealed) this.reveal({ anyway: true });
    else this.#go(+1);
  }

  back() { if (this.lesson) this.#go(-1); }

  // The other views learn which lesson is open (`cmp:lesson`; e.g. the output it studies).
  #announce() {
    document.dispatchEvent(new CustomEvent("cmp:lesson", { detail: { id: this.lesson.id, output: this.lesson.output } }));
  }

  // Only the lesson's plots, in its order and marked; the 3D view as the lesson says.
  #layout() {
    const lesson = this.lesson;
    this.explorer.showOnly(lesson.plots, { highlight: true });
    this.#announce();
    const scene = el("scene-3d");
    if (scene) {
      scene.hidden = !lesson.scene;
      scene.classList.toggle("lesson-focus", Boolean(lesson.scene));
    }
    document.body.classList.add("in-lesson");
    el("lesson-panel").hidden = false;
  }

  #render() {
    const lesson = this.lesson;
    const pr = lesson.prediction[this.step];
    const index = this.list.findIndex((x) => x.id === lesson.id);
    el("lesson-count").textContent = `Lesson ${index + 1} of ${this.list.length}`;
    el("lesson-title").textContent = lesson.title;
    el("lesson-summary").textContent = this.text(lesson.summary);
    el("lesson-look").textContent = this.text(lesson.look);
    el("lesson-step").textContent = `Prediction ${this.step + 1} of ${lesson.prediction.length}`;
    el("lesson-question").textContent = this.text(pr.question);
    el("lesson-question").tabIndex = -1;
    const box = el("lesson-choices");
    box.innerHTML = "";
    pr.choices.forEach((text, i) => {
      const b = document.createElement("button");
      b.type = "button";
      b.className = "lesson-choice";
      b.dataset.choice = String(i);
      b.textContent = this.text(text);
      b.setAttribute("aria-pressed", String(this.pick === i));
      b.disabled = this.revealed;
      b.addEventListener("click", () => this.choose(i));
      box.appendChild(b);
    });
    el("lesson-show").disabled = this.revealed || this.pick === null;
    el("lesson-show").hidden = this.revealed;
    el("lesson-hint").hidden = this.revealed;
    el("lesson-answer").hidden = true;
    this.#lockControls(!this.revealed);
    const last = index === this.list.length - 1 && this.step === lesson.prediction.length - 1;
    el("lesson-prev").disabled = index === 0 && this.step === 0;
    el("lesson-next").textContent = this.step < lesson.prediction.length - 1 ? "Next prediction →"
      : last ? "Finish" : "Next lesson →";
    this.explorer.syncUrl();
  }

  // While a prediction is open the sliders wait: predict first, then explore.
  #lockControls(locked) {
    const aside = el("controls");
    aside.inert = locked;
    aside.classList.toggle("lesson-locked", locked);
  }

  choose(i) {
    if (this.revealed) return;
    this.pick = i;
    for (const b of el("lesson-choices").querySelectorAll("button")) {
      b.setAttribute("aria-pressed", String(Number(b.dataset.choice) === i));
    }
    el("lesson-show").disabled = false;
  }

  // Show the answer; `anyway`: also without a pick (a presenter showing the class the answer).
  reveal({ anyway = false } = {}) {
    if (!this.lesson || this.revealed || (this.pick === null && !anyway)) return;
    this.revealed = true;
    this.state.replace(this.#stepParams(), { origin: "lesson" });
    this.#render();
    this.#showAnswer(true);
  }

  async #showAnswer(focus) {
    const lesson = this.lesson, index = this.step, seq = this.seq;
    const pr = lesson.prediction[index];
    const right = this.pick === pr.answer;
    for (const b of el("lesson-choices").querySelectorAll("button")) {
      const i = Number(b.dataset.choice);
      b.classList.toggle("correct", i === pr.answer);
      b.classList.toggle("wrong", i === this.pick && !right);
    }
    const verdict = el("lesson-verdict");
    const answer = this.text(pr.choices[pr.answer]);
    verdict.className = `lesson-verdict ${this.pick === null ? "shown" : right ? "right" : "wrong"}`;
    verdict.textContent = this.pick === null ? `The answer: ${answer}.` : right ? `Right: ${answer}.`
      : `Not quite: the answer is “${answer}”.`;
    el("lesson-explanation").textContent = this.text(pr.explanation);
    el("lesson-equation").textContent = pr.equation;
    el("lesson-after").textContent = Object.keys(pr.try || {}).length
      ? "The change is applied to the plots, and the sliders are free: try other values."
      : "The plots already show the answer, and the sliders are free: try other values.";
    const numbers = el("lesson-numbers");
    numbers.textContent = "The model's numbers: computing…";
    el("lesson-answer").hidden = false;
    if (focus) {
      verdict.focus({ preventScroll: true });
      el("lesson-answer").scrollIntoView({ block: "nearest" });
    }
    const key = `${lesson.id}/${index}`;
    const pick = this.pick, params = this.state.params;
    try {
      if (!this.answers.has(key)) {
        this.answers.set(key, await getJSON(`/api/lessons/${encodeURIComponent(lesson.id)}/predictions/${index}/answer`));
      }
    } catch (err) {
      if (seq === this.seq) numbers.textContent = `The model's numbers could not be fetched: ${err.message}`;
      return;
    }
    if (seq !== this.seq) return; // the learner has moved on
    const a = this.answers.get(key);
    const changed = Object.keys(pr.try || {}).length > 0;
    numbers.dataset.quantity = a.quantity;
    numbers.dataset.before = String(a.before);
    numbers.dataset.after = String(a.after);
    numbers.innerHTML = "";
    const lead = document.createElement("span");
    lead.className = "lesson-quantity";
    lead.textContent = `Model: ${a.label} `;
    const values = document.createElement("strong");
    values.className = "lesson-values";
    numbers.append(lead, values);
    // in the units of the plots first; the SI values the model computed beside them when they differ
    const display = this.displayUnit(a.unit);
    const text = (unit, conv) => {
      const u = unit ? ` ${unitLabel(unit)}` : "";
      return changed ? `${shown(conv(a.before))} → ${shown(conv(a.after))}${u}` : `${shown(conv(a.after))}${u}`;
    };
    const conv = (x) => (x === null || x === undefined ? x : this.explorer.units.toDisplay(x, display));
    values.textContent = display ? text(display, conv) : text(a.unit, (x) => x);
    if (display) {
      const also = document.createElement("span");
      also.className = "lesson-display-units";
      also.textContent = ` (${text(a.unit, (x) => x)})`;
      numbers.appendChild(also);
    }
    if (changed && a.kind === "ratio") {
      const r = document.createElement("span");
      r.className = "lesson-ratio";
      r.textContent = ` (× ${fmt(a.measured, 4)})`;
      numbers.appendChild(r);
    }
    this.onAnswer?.({ lesson: lesson.id, index, pick, params, answer: a }, { fresh: focus });
  }

  // The unit the page shows a quantity of SI unit `unit` in, when it is another one (ft/min for m/s); null otherwise.
  displayUnit(unit) {
    if (!unit) return null;
    const spec = [...this.state.specs.values()].find((s) => s.unit === unit);
    const display = spec ? this.state.unitOf(spec.path) : null;
    return display && display !== unit ? display : null;
  }

  // `history`: a new entry of the browser's history for the explorer without the lesson (Back returns
  // to the lesson); false when Back itself left the lesson (the address then holds the settings).
  leave({ history = true } = {}) {
    if (!this.lesson) return;
    if (history) this.#pushEntry();
    this.lesson = null;
    this.seq += 1;
    this.explorer.showOnly(null);
    const scene = el("scene-3d");
    if (scene) { scene.hidden = false; scene.classList.remove("lesson-focus"); }
    document.body.classList.remove("in-lesson");
    el("lesson-panel").hidden = true;
    this.#lockControls(false);
    const saved = this.saved;
    this.saved = null;
    if (!history) {
      this.state.fromQuery(window.location.search, { origin: "lesson" });
    } else if (saved) {
      this.state.restore(saved, { origin: "lesson" });
    } else {
      this.explorer.syncUrl();
    }
    this.onLeave?.();
    if (history) el("lessons-button")?.focus();
  }
}
