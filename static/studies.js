// Saved studies: the panel behind the toolbar's "Studies" button. It saves the explorer's whole state
// under a name on the server (/api/studies), lists the studies a page at a time, and opens, renames,
// deletes, exports and imports them.
//
// A study's state is one JSON object of "state parts", each under its name:
//   {version: 1, explorer: {...}, plots: {...}, monitor: {...}, compare: [...], sweeps: [...]}
// A view adds its part with one call, registerStatePart({name, save, load}):
//   save()       what the part holds now, as a JSON value (called on Save and Save as);
//   load(value)  put `value` back (on Open and Import, in the order the parts were registered, so after
//                the explorer's own); may return a promise. `value` is undefined when the study has no
//                such part: the part goes back to how the page started (nothing pinned, no sweeps).
// It returns the function that removes the part again. The parts of an opened study that no registered
// part reads (saved by a page with more views) are kept and saved back unchanged.
//
// The explorer's own parts, registered by StudiesPanel:
//   explorer: {params, units}  every parameter of the store [SI] and the units system ("eng" | "si")
//   plots:    {options}        the time-series options of the plot cards ({friction, duration})
// main() (app.js) registers the monitor's, MonitorView.saveState(): {form, log: {name, csv} | null, summary}.
//
// After a study is opened, saved, renamed or deleted the panel dispatches `cmp:study` ({action, study}).

import { ApiError, errorText, getFile, requestJSON, saveBlob } from "./api.js";
import { dateTime } from "./format.js";
import { UNIT_SYSTEMS } from "./state.js";

export const STATE_VERSION = 1;
const PAGE = 20; // studies per page of the list

const PARTS = new Map(); // name -> {name, save, load}, in the order registered
let carried = {}; // the parts of the last opened state that no registered part reads

// Add a state part (see above); returns the function that removes it.
export function registerStatePart({ name, save, load } = {}) {
  if (typeof name !== "string" || !name || name === "version") {
    throw new Error(`a state part needs a name other than "version", got ${JSON.stringify(name)}`);
  }
  if (typeof save !== "function" || typeof load !== "function") {
    throw new Error(`the state part "${name}" needs save() and load(value)`);
  }
  if (PARTS.has(name)) throw new Error(`a state part "${name}" is registered already`);
  const part = { name, save, load };
  PARTS.set(name, part);
  return () => { if (PARTS.get(name) === part) PARTS.delete(name); };
}

// The state to save: {version, <name>: save() of each part (one that gives undefined is left out)},
// with the carried parts.
export function collectState() {
  const state = { ...carried, version: STATE_VERSION };
  for (const part of PARTS.values()) {
    const value = part.save();
    if (value === undefined) delete state[part.name];
    else state[part.name] = value;
  }
  return state;
}

// Load every registered part from a saved `state`; resolves to [{part, error}] of the parts that failed
// (the others are loaded all the same). A state of another format version is refused with an Error.
export async function applyState(state) {
  if (!state || typeof state !== "object" || state.version !== STATE_VERSION) {
    throw new Error(`this study's state is not one this page reads (format version ${JSON.stringify(state?.version)}`
      + `; this page reads version ${STATE_VERSION})`);
  }
  carried = Object.fromEntries(Object.entries(state).filter(([k]) => k !== "version" && !PARTS.has(k)));
  const failures = [];
  for (const part of PARTS.values()) {
    try {
      await part.load(state[part.name]);
    } catch (error) {
      failures.push({ part: part.name, error });
    }
  }
  return failures;
}

// The parts of the explorer's store: parameters and units; the plot cards' time-series options.
function storeParts(store) {
  const origin = "study";
  return [
    { name: "explorer", save: () => ({ params: store.params, units: store.units }),
      load: (saved) => {
        store.setUnits(UNIT_SYSTEMS.includes(saved?.units) ? saved.units : "eng", { origin });
        store.restore({ params: saved?.params ?? store.defaults, sim: store.sim }, { origin });
      } },
    { name: "plots", save: () => ({ options: store.sim }),
      load: (saved) => store.restore({ params: store.params, sim: saved?.options ?? store.simDefaults }, { origin }) },
  ];
}

function button(text, action, label) {
  const b = document.createElement("button");
  b.type = "button";
  b.textContent = text;
  b.dataset.action = action;
  if (label) b.setAttribute("aria-label", label);
  return b;
}

export class StudiesPanel {
  // `button` opens and closes `panel`; `beforeOpen()` runs before a study is put back (main() leaves a
  // lesson there).
  constructor(explorer, { button: toggle, panel, beforeOpen = () => {} }) {
    this.explorer = explorer;
    this.toggleButton = toggle;
    this.panel = panel;
    this.beforeOpen = beforeOpen;
    this.current = null; // {id, name, version} of the open study
    this.offset = 0;
    this.total = 0;
    this.confirming = null; // id of the study whose deletion waits for its confirmation
    this.listed = []; // the studies the list shows
    this.listAsked = 0; // the number of the newest request for the list
    this.naming = null; // what the name form does: {action: "save-as"} or {action: "rename", id}
    for (const part of storeParts(explorer.state)) registerStatePart(part);
  }

  mount() {
    this.panel.innerHTML = `
      <div class="studies-head"><h2>Studies</h2>
        <button type="button" id="studies-close" aria-label="Close the studies panel">×</button></div>
      <p id="studies-current" class="studies-current"></p>
      <div class="studies-actions">
        <button type="button" id="studies-save" class="primary" title="Save the open study (or a new one)">Save</button>
        <button type="button" id="studies-save-as">Save as…</button>
        <button type="button" id="studies-import-button" title="Add a study from an exported file">Import…</button>
        <input type="file" id="studies-import" accept=".json,application/json" aria-label="Study file to import" hidden>
      </div>
      <form id="studies-name-form" class="studies-name-form" hidden>
        <label for="studies-name" id="studies-name-label">Name</label>
        <input type="text" id="studies-name" autocomplete="off">
        <button type="submit" class="primary" id="studies-name-ok">Save</button>
        <button type="button" id="studies-name-cancel">Cancel</button>
      </form>
      <p id="studies-status" class="studies-status" role="status" aria-live="polite"></p>
      <div id="studies-error" class="studies-error" role="alert" hidden>
        <p id="studies-error-text"></p>
        <div class="studies-conflict" id="studies-conflict" hidden>
          <button type="button" id="studies-reload">Reload the saved study</button>
          <button type="button" id="studies-save-new">Save mine as a new study</button>
        </div>
      </div>
      <h3 id="studies-list-title">Saved studies</h3>
      <ul id="studies-list" class="studies-list" aria-labelledby="studies-list-title"></ul>
      <div class="studies-pager">
        <button type="button" id="studies-prev">‹ Newer</button>
        <span id="studies-range"></span>
        <button type="button" id="studies-next">Older ›</button>
      </div>`;
    const on = (id, handler, event = "click") => this.#el(id).addEventListener(event, handler);
    this.toggleButton.addEventListener("click", () => this.toggle());
    on("studies-close", () => this.toggle(false));
    on("studies-save", () => this.save());
    on("studies-save-as", () => this.#askName({ action: "save-as" }, this.current ? `${this.current.name} (copy)` : ""));
    on("studies-import-button", () => this.#el("studies-import").click());
    on("studies-import", (e) => this.importFile(e.target.files[0]), "change");
    on("studies-name-form", (e) => { e.preventDefault(); this.#submitName(); }, "submit");
    on("studies-name-cancel", () => this.#closeName());
    on("studies-reload", () => this.open(this.current.id));
    on("studies-save-new", () => this.#askName({ action: "save-as" }, `${this.current?.name ?? "study"} (copy)`));
    on("studies-prev", () => this.#turnPage(-1));
    on("studies-next", () => this.#turnPage(1));
    on("studies-list", (e) => this.#listAction(e.target.closest("button[data-action]")));
    this.panel.addEventListener("keydown", (e) => { if (e.key === "Escape") this.toggle(false); });
    this.#showCurrent();
    this.toggleButton.disabled = false;
  }

  toggle(open = this.panel.hidden) {
    this.panel.hidden = !open;
    this.toggleButton.setAttribute("aria-expanded", String(open));
    if (open) {
      this.refresh();
      this.#el("studies-save").focus();
    } else {
      this.toggleButton.focus();
    }
  }

  // ----------------------------------------------------------------- the API
  async refresh() {
    const asked = ++this.listAsked; // an older answer arriving later is not shown over a newer one
    try {
      const page = await requestJSON("GET", `/api/studies?limit=${PAGE}&offset=${this.offset}`);
      if (asked !== this.listAsked) return undefined;
      if (!page.studies.length && page.total && this.offset) { // past the end (after a deletion)
        this.offset = Math.floor((page.total - 1) / PAGE) * PAGE;
        return this.refresh();
      }
      this.total = page.total;
      this.#showList(page.studies);
    } catch (err) {
      if (asked === this.listAsked) this.#fail(err, "The list of studies could not be read");
    }
    return undefined;
  }

  // Save the open study as a new version; without one, ask for a name (Save as).
  async save() {
    if (!this.current) return this.#askName({ action: "save-as" }, "");
    const { id, name, version } = this.current;
    try {
      const info = await requestJSON("PUT", `/api/studies/${id}`, { state: collectState(), version });
      this.#done("saved", { id, name: info.name, version: info.version }, `Saved “${info.name}” (version ${info.version}).`);
    } catch (err) {
      if (err instanceof ApiError && err.status === 409) return this.#conflict(name, err);
      if (err instanceof ApiError && err.status === 404) {
        this.current = null;
        this.#showCurrent();
        return this.#fail(err, `“${name}” is no longer on the server (deleted elsewhere); save yours as a new study`,
                          { saveNew: true });
      }
      this.#fail(err, `“${name}” could not be saved`);
    }
    return undefined;
  }

  async saveAs(name) {
    try {
      const { id } = await requestJSON("POST", "/api/studies", { name, state: collectState() });
      this.#closeName();
      const study = { id, name: name.trim(), version: 1 }; // the server keeps the name trimmed
      this.#done("saved", study, `Saved as “${study.name}”.`);
    } catch (err) {
      this.#fail(err, "The study could not be saved"); // the name form stays open to correct the name
    }
  }

  async open(id) {
    let study;
    try {
      study = await requestJSON("GET", `/api/studies/${encodeURIComponent(id)}`);
    } catch (err) {
      return this.#fail(err, "The study could not be opened");
    }
    return this.#restore(study);
  }

  async rename(id, name) {
    try {
      const open = this.current?.id === id;
      const version = open ? this.current.version : (await requestJSON("GET", `/api/studies/${id}`)).version;
      const info = await requestJSON("PUT", `/api/studies/${id}`, { name, version });
      this.#closeName();
      this.#done("renamed", open ? { id, name: info.name, version: info.version } : this.current,
                 `Renamed to “${info.name}”.`, { id, name: info.name, version: info.version });
    } catch (err) {
      if (err instanceof ApiError && err.status === 409 && this.current?.id === id) return this.#conflict(this.current.name, err);
      this.#fail(err, "The study could not be renamed");
    }
    return undefined;
  }

  async remove(id, name) {
    this.confirming = null;
    try {
      await requestJSON("DELETE", `/api/studies/${id}`);
      this.#done("deleted", this.current?.id === id ? null : this.current, `Deleted “${name}”.`, { id, name });
    } catch (err) {
      this.#fail(err, `“${name}” could not be deleted`);
    }
  }

  async exportStudy(id, name) {
    try {
      const { blob, filename } = await getFile(`/api/studies/${id}/export`, "study.cmp-study.json");
      saveBlob(blob, filename);
      this.#status(`Exported “${name}” as ${filename}.`);
    } catch (err) {
      this.#fail(err, `“${name}” could not be exported`);
    }
  }

  // Add the study of an exported file and open it.
  async importFile(file) {
    if (!file) return;
    this.#el("studies-import").value = "";
    let body;
    try {
      body = JSON.parse(await file.text());
    } catch (err) {
      this.#fail(err, `${file.name} is not a JSON file`);
      return;
    }
    try {
      const { id } = await requestJSON("POST", "/api/studies/import", body);
      if (await this.open(id)) this.#status(`Imported “${this.current.name}” from ${file.name}.`);
    } catch (err) {
      this.#fail(err, `${file.name} could not be imported`);
    }
  }

  // ----------------------------------------------------------------- what the panel shows
  // Put a loaded study back into the page; resolves to whether every part of it was.
  async #restore(study) {
    this.beforeOpen();
    this.#status(`Opening “${study.name}”…`);
    let failures;
    try {
      failures = await applyState(study.state);
    } catch (err) {
      this.#fail(err, `“${study.name}” could not be opened`);
      return false;
    }
    this.explorer.syncUrl();
    const opened = { id: study.id, name: study.name, version: study.version };
    this.#done("opened", opened, `Opened “${study.name}” (saved ${dateTime(study.updated)}).`);
    if (!failures.length) return true;
    this.#fail(new Error(failures.map((f) => `${f.part}: ${errorText(f.error)}`).join("\n")),
               `Opened “${study.name}”, but these parts could not be restored`);
    return false;
  }

  // After a change on the server: the open study, the message, the list and the `cmp:study` event.
  #done(action, current, message, study = current) {
    this.current = current;
    this.#showCurrent();
    this.#status(message);
    this.refresh();
    document.dispatchEvent(new CustomEvent("cmp:study", { detail: { action, study } }));
  }

  #conflict(name, err) {
    this.#fail(err, `“${name}” was changed elsewhere (in another tab or by someone else) since you opened it, `
      + "so it was not overwritten. Reload the saved study (your changes here are dropped) or save yours as a "
      + "new study", { reload: true, saveNew: true });
  }

  #showCurrent() {
    const c = this.current;
    this.#el("studies-current").textContent = c ? `Open study: “${c.name}” (version ${c.version})`
      : "No study open: Save as… keeps what the explorer shows under a name.";
  }

  #showList(studies) {
    this.listed = studies;
    const list = this.#el("studies-list");
    list.replaceChildren();
    for (const s of studies) {
      const item = document.createElement("li");
      item.dataset.id = s.id;
      item.dataset.name = s.name;
      if (s.id === this.current?.id) item.setAttribute("aria-current", "true");
      const open = button(s.name, "open", `Open the study “${s.name}”`);
      open.className = "studies-open";
      const time = document.createElement("time");
      time.dateTime = s.updated;
      time.textContent = dateTime(s.updated);
      const actions = document.createElement("span");
      actions.className = "studies-item-actions";
      actions.append(button("Rename", "rename", `Rename “${s.name}”`), button("Export", "export", `Export “${s.name}”`),
                     button("Delete", "delete", `Delete “${s.name}”`));
      item.append(open, time, actions);
      if (this.confirming === s.id) {
        const confirm = document.createElement("div");
        confirm.className = "studies-confirm";
        confirm.setAttribute("role", "group");
        confirm.setAttribute("aria-label", "Confirm the deletion");
        confirm.append(`Delete “${s.name}” for good? `, button("Delete for good", "confirm-delete"),
                       button("Keep it", "cancel-delete"));
        item.appendChild(confirm);
      }
      list.appendChild(item);
    }
    if (!studies.length) {
      const empty = document.createElement("li");
      empty.className = "studies-empty";
      empty.textContent = "No saved studies yet.";
      list.appendChild(empty);
    }
    const last = this.offset + studies.length;
    this.#el("studies-range").textContent = this.total ? `${this.offset + 1}–${last} of ${this.total}` : "";
    this.#el("studies-prev").disabled = this.offset === 0;
    this.#el("studies-next").disabled = last >= this.total;
    if (this.confirming) list.querySelector("[data-action=confirm-delete]")?.focus();
  }

  // One page newer (-1) or older (+1); the focus stays on the pager when its end is reached.
  async #turnPage(step) {
    this.offset = Math.max(0, this.offset + step * PAGE);
    await this.refresh();
    const [pressed, other] = step > 0 ? ["studies-next", "studies-prev"] : ["studies-prev", "studies-next"];
    if (this.#el(pressed).disabled) this.#el(other).focus();
  }

  #listAction(target) {
    if (!target) return;
    const item = target.closest("li");
    const { id, name } = item.dataset;
    const action = target.dataset.action;
    if (action === "open") this.open(id);
    else if (action === "rename") this.#askName({ action: "rename", id }, name, `New name of “${name}”`);
    else if (action === "export") this.exportStudy(id, name);
    else if (action === "delete" || action === "cancel-delete") {
      this.confirming = action === "delete" ? id : null; // shown at once, from the list held
      this.#showList(this.listed);
      if (action === "cancel-delete") this.#focusItem(id, "delete");
    } else if (action === "confirm-delete") this.remove(id, name);
  }

  #focusItem(id, action) {
    for (const item of this.#el("studies-list").children) {
      if (item.dataset.id === id) item.querySelector(`[data-action=${action}]`)?.focus();
    }
  }

  #askName(naming, value, label = "Name of the new study") {
    this.naming = naming;
    this.#el("studies-name-label").textContent = label;
    this.#el("studies-name-ok").textContent = naming.action === "rename" ? "Rename" : "Save";
    this.#el("studies-name-form").hidden = false;
    const input = this.#el("studies-name");
    input.value = value;
    input.focus();
    input.select();
  }

  #submitName() {
    const name = this.#el("studies-name").value;
    if (this.naming?.action === "rename") this.rename(this.naming.id, name);
    else this.saveAs(name);
  }

  #closeName() {
    this.naming = null;
    this.#el("studies-name-form").hidden = true;
  }

  #status(text) {
    this.#el("studies-status").textContent = text;
    this.#el("studies-error").hidden = true;
  }

  // An error in the panel: `context`, then the server's message (field, message and what is allowed).
  #fail(err, context, { reload = false, saveNew = false } = {}) {
    this.#el("studies-status").textContent = "";
    this.#el("studies-error").hidden = false;
    this.#el("studies-error-text").textContent = `${context}:\n${errorText(err)}`;
    this.#el("studies-conflict").hidden = !(reload || saveNew);
    this.#el("studies-reload").hidden = !reload;
    this.#el("studies-save-new").hidden = !saveNew;
  }

  #el(id) { return this.panel.querySelector(`#${id}`); }
}
