// CMP Friction Explorer: loads the specs the server serves, starts the explorer and mounts the
// lessons, the 3D view, the monitor and the studies panel on it.
//
// The page's measuring hooks (for benchmarks and tests): window.cmpExplorer.last (the record of
// the last update cycle, also sent as the `cmp:updated` event), .stateKey() (equal to a record's
// `params` when it is current), .requestsFor(plotIds), and the views (.state, .lessons, .scene,
// .monitor, .studies, .whatif, .presenter, .summary) to read from.

import { getJSON } from "./api.js";
import { Explorer } from "./explorer.js";
import { Lessons } from "./lessons.js";
import { Navigation } from "./nav.js";
import { PLOTS } from "./plots.js";
import { Presenter } from "./presenter.js";
import { LessonSummary } from "./summary.js";
import { requestsFor } from "./sources.js";
import { watchWarmup } from "./warmup.js";

const el = (id) => document.getElementById(id);

function showError(text) {
  const box = el("global-error");
  box.hidden = false;
  box.textContent = text;
}

// An optional view: its module loads on its own, so a view that fails leaves the plots working;
// `mount(View, module)` builds it.
async function mountView(module, name, mount) {
  try {
    const m = await import(module);
    if (m[name]) return mount(m[name], m);
  } catch (err) {
    console.warn(`${module} unavailable:`, err);
  }
  return null;
}

async function main() {
  const hooks = { app: null };
  Object.defineProperty(hooks, "last", { get: () => hooks.app?.last ?? null, enumerable: true });
  window.cmpExplorer = hooks;
  watchWarmup(); // first start after an install: say what the wait is for
  try {
    const [registry, units, presets, simSchema, monitorSchema] = await Promise.all([
      getJSON("/api/parameters"), getJSON("/api/units"), getJSON("/api/presets"),
      getJSON("/api/simulate/options"), getJSON("/api/monitor/options")]);
    const app = new Explorer({ registry, units, presets, simSchema });
    hooks.app = app;
    hooks.state = app.state;
    hooks.stateKey = () => app.state.key();
    hooks.requestsFor = (ids) => requestsFor(PLOTS.filter((p) => ids.includes(p.id)), app.state);
    // compare, sweep and sensitivity: built before the first update (the URL's snapshots join it)
    hooks.whatif = await mountView("./whatif.js", "WhatIf", (WhatIf) => new WhatIf(app));
    const lessons = new Lessons(app);
    hooks.lessons = lessons;
    await lessons.init(); // a lesson in the URL sets the parameters before the first update
    const summary = new LessonSummary(lessons);
    const presenter = new Presenter(app, lessons, summary);
    hooks.summary = summary;
    hooks.presenter = presenter;
    presenter.init(); // present=... in the URL: the plots it shows, before the first update
    const first = app.start();
    lessons.mount();
    summary.mount();
    presenter.mount();
    hooks.whatif?.mount();
    hooks.nav = new Navigation();
    hooks.nav.mount();
    await first; // the 3D view and the monitor join once the plots are up
    const sceneHost = el("scene-host"), monitorHost = el("monitor-host");
    if (sceneHost) {
      hooks.scene = await mountView("./scene.js", "SceneView", (SceneView) => {
        const view = new SceneView(app, sceneHost);
        view.mount();
        return view;
      });
    }
    if (monitorHost) {
      hooks.monitor = await mountView("./monitor.js", "MonitorView", (MonitorView) => {
        const view = new MonitorView(app, monitorHost, monitorSchema);
        view.mount();
        return view;
      });
    }
    const studiesButton = el("studies-button"), studiesPanel = el("studies-panel");
    if (studiesButton && studiesPanel) {
      hooks.studies = await mountView("./studies.js", "StudiesPanel", (StudiesPanel, { registerStatePart }) => {
        const panel = new StudiesPanel(app, { button: studiesButton, panel: studiesPanel,
                                              beforeOpen: () => lessons.leave() });
        const monitor = hooks.monitor;
        if (monitor) {
          registerStatePart({ name: "monitor", save: () => monitor.saveState(), load: (saved) => monitor.loadState(saved) });
        }
        const compare = hooks.whatif?.compare;
        if (compare) {  // pinned snapshots are part of a saved study
          registerStatePart({ name: "compare", save: () => compare.save(), load: (saved) => compare.load(saved ?? { snapshots: [] }) });
        }
        panel.mount();
        return panel;
      });
    }
  } catch (err) {
    showError(`The explorer could not start: ${err.message}`);
    throw err;
  }
}

main();
