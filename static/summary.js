// The printable summary of a lesson run: for every prediction of the lessons taken, the question, the
// choice picked and whether it was right, the answer, the model's numbers behind it (in the units on
// screen, with the SI values), the equation and the settings the answer was shown at.
//
// Lessons report each answer shown (Lessons.onAnswer); the run is kept for the browser tab
// (sessionStorage), so a reload keeps it. "Print summary" opens the view over the page; printed
// (style.css, @media print) it is all that comes out, without the controls.

import { getJSON } from "./api.js";
import { dateTime, fmt } from "./format.js";
import { unitLabel } from "./units.js";

const el = (id) => document.getElementById(id);
const STORE = "cmp-lesson-run";

function make(tag, className, text) {
  const e = document.createElement(tag);
  if (className) e.className = className;
  if (text !== undefined) e.textContent = text;
  return e;
}

function flatPaths(nested) {
  return Object.entries(nested || {}).flatMap(([g, values]) => Object.keys(values).map((k) => `${g}.${k}`));
}

function at(nested, path) {
  const [g, k] = path.split(".");
  return nested?.[g]?.[k];
}

export class LessonSummary {
  constructor(lessons) {
    this.lessons = lessons;
    this.explorer = lessons.explorer;
    this.state = lessons.state;
    this.records = new Map(); // "lesson/index" -> {lesson, index, pick, params, answer, at}
    this.cache = new Map(); // lesson id -> the lesson
    try {
      for (const r of JSON.parse(sessionStorage.getItem(STORE) || "[]")) this.records.set(`${r.lesson}/${r.index}`, r);
    } catch (_err) { /* no storage, or nothing readable in it: a fresh run */ }
  }

  mount() {
    this.lessons.onAnswer = (record, { fresh }) => this.record(record, fresh);
    const view = make("section", "lesson-report");
    view.id = "lesson-report";
    view.hidden = true;
    view.setAttribute("role", "dialog");
    view.setAttribute("aria-labelledby", "report-title");
    view.tabIndex = -1;
    view.innerHTML = `
      <div class="report-actions">
        <button type="button" id="report-print">Print</button>
        <button type="button" id="report-clear" title="Forget the answers recorded so far">Start a new run</button>
        <button type="button" id="report-close">Close</button>
      </div>
      <h1 id="report-title">Lesson summary</h1>
      <p class="report-meta" id="report-meta"></p>
      <div id="report-body"></div>`;
    document.body.appendChild(view);
    el("report-print").addEventListener("click", () => window.print());
    el("report-close").addEventListener("click", () => this.close());
    el("report-clear").addEventListener("click", () => { this.records.clear(); this.#save(); this.render(); });
    view.addEventListener("keydown", (e) => {
      if (e.key === "Escape") { e.preventDefault(); e.stopPropagation(); this.close(); }
    });
    el("lesson-print")?.addEventListener("click", () => this.open());
  }

  // An answer shown; `fresh`: just revealed (a reload or a units switch showing it again keeps the first record).
  record(r, fresh) {
    const key = `${r.lesson}/${r.index}`;
    if (!fresh && this.records.has(key)) return;
    this.records.delete(key); // re-answered: it moves to the end of the run
    this.records.set(key, { ...r, at: new Date().toISOString() });
    this.#save();
    if (this.isOpen) this.render();
  }

  #save() {
    try { sessionStorage.setItem(STORE, JSON.stringify([...this.records.values()])); } catch (_err) { /* private mode */ }
  }

  get isOpen() { return Boolean(el("lesson-report") && !el("lesson-report").hidden); }

  async open() {
    this.opener = document.activeElement;
    document.body.classList.add("report-open");
    el("lesson-report").hidden = false;
    await this.render();
    el("lesson-report").focus({ preventScroll: true });
  }

  close() {
    el("lesson-report").hidden = true;
    document.body.classList.remove("report-open");
    this.opener?.focus?.();
  }

  async #lesson(id) {
    if (!this.cache.has(id)) this.cache.set(id, await getJSON(`/api/lessons/${encodeURIComponent(id)}`));
    return this.cache.get(id);
  }

  // The lessons of the run in the order of the list: every one with a recorded answer, and the open one.
  async render() {
    const ids = this.lessons.list.map((x) => x.id).filter((id) => id === this.lessons.lesson?.id
      || [...this.records.values()].some((r) => r.lesson === id));
    const body = el("report-body");
    const system = this.state.units === "si" ? "SI units" : "ft/min · rpm · psi";
    el("report-meta").textContent = `${dateTime(new Date().toISOString())} · numbers in ${system}, SI in brackets`;
    const sections = [];
    for (const id of ids) {
      try { sections.push(this.#section(await this.#lesson(id))); } catch (err) {
        sections.push(make("p", "report-error", `Lesson ${id} could not be loaded: ${err.message}`));
      }
    }
    body.replaceChildren(...sections);
    if (!ids.length) body.appendChild(make("p", "report-empty", "No lesson has been taken yet: open one under Lessons."));
  }

  #section(lesson) {
    const t = (x) => this.lessons.text(x);
    const sec = make("section", "report-lesson");
    sec.dataset.lesson = lesson.id;
    sec.appendChild(make("h2", "", lesson.title));
    const given = flatPaths(lesson.params);
    if (given.length) {
      sec.appendChild(make("p", "report-setting",
        `Lesson setting: ${given.map((p) => this.#param(p, at(lesson.params, p))).join(" · ")}`));
    }
    const list = make("ol", "report-steps");
    lesson.prediction.forEach((pr, index) => list.appendChild(this.#step(lesson, pr, index, t)));
    sec.appendChild(list);
    return sec;
  }

  #step(lesson, pr, index, t) {
    const r = this.records.get(`${lesson.id}/${index}`);
    const li = make("li", "report-step");
    li.dataset.step = String(index + 1);
    li.dataset.result = !r ? "open" : r.pick === null ? "shown" : r.pick === pr.answer ? "right" : "wrong";
    li.appendChild(make("h3", "", t(pr.question)));
    if (!r) {
      li.appendChild(make("p", "report-pick", "Not answered in this run."));
      return li;
    }
    const answer = t(pr.choices[pr.answer]);
    const pick = make("p", "report-pick");
    if (r.pick === null) pick.textContent = `No prediction picked; the answer shown: ${answer}.`;
    else if (r.pick === pr.answer) pick.textContent = `Picked: ${t(pr.choices[r.pick])}. Right.`;
    else pick.textContent = `Picked: ${t(pr.choices[r.pick])}. Not right: the answer is ${answer}.`;
    li.appendChild(pick);
    li.appendChild(this.#numbers(pr, r.answer));
    li.appendChild(make("p", "report-equation", pr.equation));
    const before = (p) => at(pr.params, p) ?? at(lesson.params, p) ?? at(this.state.defaults, p);
    const changes = flatPaths(pr.try).map((p) => `${this.#label(p)} ${this.#value(p, before(p))} → ${this.#value(p, at(r.params, p))}`);
    if (changes.length) li.appendChild(make("p", "report-change", `Change tried: ${changes.join(" · ")}`));
    const tool = at(r.params, "tool.kind");
    const shown = this.explorer.controls.front.filter((p) => {
      const spec = this.state.specs.get(p);
      return spec && !(spec.tools?.length && !spec.tools.includes(tool));
    });
    const paths = [...new Set([...shown, ...flatPaths(lesson.params), ...flatPaths(pr.params)])];
    li.appendChild(make("p", "report-settings",
      `Settings: ${paths.map((p) => this.#param(p, at(r.params, p))).join(" · ")}`));
    return li;
  }

  #numbers(pr, a) {
    const p = make("p", "report-numbers");
    const changed = Object.keys(pr.try || {}).length > 0;
    const display = this.lessons.displayUnit(a.unit);
    const conv = (x) => (display && typeof x === "number" ? this.explorer.units.toDisplay(x, display) : x);
    const num = (x) => (x === null || x === undefined ? "–" : Math.abs(x) < 1e-12 ? "0" : fmt(x, 4));
    const line = (f, unit) => {
      const u = unit ? ` ${unitLabel(unit)}` : "";
      return changed ? `${num(f(a.before))} → ${num(f(a.after))}${u}` : `${num(f(a.after))}${u}`;
    };
    let text = `Model: ${a.label} ${line(conv, display || a.unit)}`;
    if (display) text += ` [${line((x) => x, a.unit)}]`;
    if (changed && a.kind === "ratio") text += `, × ${fmt(a.measured, 4)}`;
    p.textContent = text;
    p.dataset.before = String(a.before);
    p.dataset.after = String(a.after);
    return p;
  }

  #label(path) { return this.state.specs.get(path)?.label ?? path; }

  #value(path, v) {
    const spec = this.state.specs.get(path);
    if (typeof v !== "number" || !spec) return v === null ? "auto" : String(v);
    const unit = this.state.unitOf(path);
    return `${fmt(this.explorer.units.toDisplay(v, unit), 4)} ${unitLabel(unit)}`.trim();
  }

  #param(path, v) { return `${this.#label(path)} ${this.#value(path, v)}`; }
}
