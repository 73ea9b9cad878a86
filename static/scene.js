// The embedded 3D view: viser's viewer (served through the explorer's port) kept in step with the page.
//
// Each page load gets a tab id; the viewer iframe opens /scene/viewer/<tab>, and the page pushes its
// parameters, the view options and the clock to PUT /api/scene/<tab>, so every tab shows its own
// settings. The page runs the same clock as the server (t = t0 + slow-motion x wall time, looping over
// the torque plot's time range) for the scrub bar and for a time cursor on the torque plot; moving
// either one moves the other, and both are announced as `cmp:time` events ({t, source}) so other
// views can follow (and lead) too.
//
// main() (app.js) mounts it on the explorer: it follows the explorer's store (state.subscribe) and
// its update cycles (explorer.onUpdated), and reads the torque plot's time axis. Where the browser
// draws WebGL in software, the viewer waits out a drag (see RUN_MS below).

import { moveMarksInPlace } from "./inplace.js";
import { PALETTE } from "./palette.js";
import { afterMove, moving } from "./redraw.js";

const CURSOR_MS = 100; // the torque-plot cursor follows the playing clock this often
const STATUS_MS = 3000; // how often the view asks whether its viewer is connected
const RELOAD_AFTER_MS = 12000; // a viewer away this long is reloaded
const SLOW_MOTION = [1, 0.5, 0.2, 0.1, 0.05, 0.02, 0.01];
// A page whose frames come slower than LOW_FPS (software WebGL, a busy machine) asks the server for
// REDUCED_RATE scene updates per second, so the viewer does not starve the page; above HIGH_FPS it asks
// for all of them again.
const LOW_FPS = 15;
const HIGH_FPS = 40;
const REDUCED_RATE = 4;
const FPS_WINDOW_MS = 2000;
// While a setting keeps changing (a slider drag), the scene is re-shaped at most this often: the first
// change goes out at once, the newest one at the end of each such interval. Each re-shape is new
// geometry and a new wafer image for the viewer's GPU, which a drag of twenty settings a second keeps
// busy (rendered in software, for seconds: the page's own frames then wait for it).
const PARAMS_MS = 400;
const RETRY_MS = 30000;
// Where WebGL runs in software (no GPU, or a blocked one), the page composites the viewer's frames by
// reading them back from the GPU process, which a run of slider steps (each drawing the plots anew)
// can hold up for seconds, and the viewer re-shapes its scene on the page's own thread (a third of a
// second in software). There a setting goes to the scene RUN_MS after it changed; when a second one
// comes sooner (a drag), the viewer is paused (hidden, asking for PAUSED_RATE updates a second) until
// RESUME_MS after the last change, and then shown re-shaped to the newest setting. The viewer's start
// (the client's script, the scene, the shaders) holds the page's thread for about a second: it is first
// loaded once the page has rested LOAD_REST_MS after it opened and after the last change, and a drag
// while it starts (until it has connected, asked every START_POLL_MS, and FIRST_DRAW_MS more for its
// first frames) stops it, to be loaded again after the next rest.
const RUN_MS = 300;
const RESUME_MS = 600;
const LOAD_REST_MS = 1500;
const START_POLL_MS = 300;
const FIRST_DRAW_MS = 1000;
const PAUSED_RATE = 0.5;
// There, too, every frame the viewer draws holds the page's thread until the GPU process has drawn it
// (35 to 140 ms a frame at 1072 x 522 with SwiftShader): the viewer draws at most SOFTWARE_FPS frames a
// second (the scene sends as many updates), without multisampling, and lit by lamps without the
// environment map (two thirds of a frame's work).
const SOFTWARE_FPS = 10;
const SOFTWARE_RENDERERS = /swiftshader|llvmpipe|softpipe|software|basic render/i;

// Whether a WebGL renderer string names a renderer that draws on the CPU.
export const softwareRenderer = (name) => SOFTWARE_RENDERERS.test(String(name || ""));

// The WebGL renderer of this browser (the viewer's too: one GPU process draws for both), from a context
// of its own made and let go at once (the viewer's canvases are left alone: asking one of them for a
// context would make it one); null without WebGL.
export function webglRenderer() {
  try {
    const gl = document.createElement("canvas").getContext("webgl");
    if (!gl) return null;
    const info = gl.getExtension("WEBGL_debug_renderer_info");
    const name = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
    gl.getExtension("WEBGL_lose_context")?.loseContext();
    return name;
  } catch (_) {
    return null;
  }
}
const TORQUE_PLOT = "torque-time";
const CURSOR_NAME = "scene-time";

const el = (id) => document.getElementById(id);

function newTabId() {
  if (window.crypto && typeof window.crypto.randomUUID === "function") return window.crypto.randomUUID();
  return `tab-${Date.now().toString(36)}-${Math.random().toString(36).slice(2, 10)}`;
}

// The scene clock, as on the server (SceneClock in app/scene/session.py).
class Clock {
  constructor() { this.playing = true; this.slow = 0.2; this.t0 = 0; this.wall0 = performance.now(); this.tEnd = null; }
  now(wall = performance.now()) {
    let t = this.t0 + (this.playing ? this.slow * (wall - this.wall0) / 1000 : 0);
    if (this.tEnd) { t %= this.tEnd; if (t < 0) t += this.tEnd; }
    return Math.max(t, 0);
  }
  anchor(t) { this.t0 = t; this.wall0 = performance.now(); }
  fromServer(s) {
    this.playing = s.playing; this.slow = s.slow_motion; this.tEnd = s.t_end; this.anchor(s.t);
  }
}

export class SceneView {
  constructor(explorer, host) {
    this.explorer = explorer;
    this.host = host;
    this.tab = newTabId();
    this.clock = new Clock();
    this.userPlaying = true;
    this.inView = false;
    this.paramsLater = false; // a setting changed while out of sight, not yet sent
    this.renderer = webglRenderer(); // the browser's WebGL renderer ...
    this.software = softwareRenderer(this.renderer); // ... and whether it draws on the CPU
    // units: of the legend; environment: the room's reflections (left out in software WebGL)
    this.view = { color_by: "speed", arrows: true, units: explorer.state.units, environment: !this.software };
    this.pending = null; // body parts waiting to be pushed
    this.scheduled = false;
    this.inflight = null;
    this.server = null; // last state answered by the server
    this.pushes = 0;
    this.lastCursor = 0;
    this.awaySince = null;
    this.frame = null;
    this.reduced = false; // asked the server for fewer updates
    this.paramsAt = -Infinity; // when a setting was last sent
    this.reducedAt = 0;
    this.paused = false;
    this.changedAt = performance.now(); // when a setting last changed (or the page opened)
    this.loadTimer = null;
    this.connectedAt = null; // when the page learnt that the viewer it loaded has connected
    this.stops = 0; // starts of the viewer stopped by a drag
    this.resumeTimer = null;
    this.fps = null; // frames per second of this page, measured
    this.rafCount = 0;
    this.rafSince = performance.now();
  }

  mount() {
    this.host.classList.add("scene-live");
    const card = el("scene-3d");
    const explain = card ? card.querySelector(".explain") : null;
    if (explain) {
      explain.textContent = "The belt pad running over its rollers with the wafer carrier and the conditioner, "
        + "driven by the same settings. The wafer is coloured by the sliding speed |v_r| or by the friction-force "
        + "density, with arrows along the friction force; the orange bands are conditioned pad, fading with "
        + "their forgetting weight. Drag to turn the view; the scrub bar and the torque plot's cursor move together.";
    }
    this.host.innerHTML = `
      <div class="scene-toolbar" role="toolbar" aria-label="3D view controls">
        <button type="button" id="scene-play" aria-pressed="true" title="Play or pause the animation">Pause</button>
        <label for="scene-slow">Slow motion</label>
        <select id="scene-slow" title="Scene seconds per second of your time">
          ${SLOW_MOTION.map((f) => `<option value="${f}">${f === 1 ? "real time" : `× ${f}`}</option>`).join("")}
        </select>
        <input type="range" id="scene-scrub" min="0" max="1000" step="1" value="0" aria-label="Scene time">
        <output id="scene-time" for="scene-scrub">t = 0.00 s</output>
        <label for="scene-color">Wafer colour</label>
        <select id="scene-color">
          <option value="speed">sliding speed |v_r|</option>
          <option value="force">friction-force density</option>
        </select>
        <label class="scene-check"><input type="checkbox" id="scene-arrows" checked> force arrows</label>
        <span id="scene-status" class="scene-status" role="status" aria-live="polite">not loaded</span>
      </div>
      <div class="scene-frame-box" id="scene-frame-box">
        <p class="scene-paused-note" id="scene-paused-note" hidden>The 3D view waits while the settings move
          (WebGL is drawn in software here) and shows the newest one when they stop.</p></div>`;
    el("scene-slow").value = String(this.clock.slow);
    el("scene-play").addEventListener("click", () => this.setPlaying(!this.userPlaying));
    el("scene-slow").addEventListener("change", (e) => {
      this.clock.anchor(this.clock.now());
      this.clock.slow = Number(e.target.value);
      this.queue({ time: { slow_motion: this.clock.slow, t: this.clock.now() } });
    });
    el("scene-scrub").addEventListener("input", (e) => {
      const end = this.timeRange();
      this.seek((Number(e.target.value) / 1000) * end, "scrub");
    });
    el("scene-color").addEventListener("change", (e) => { this.view.color_by = e.target.value; this.queue({ view: { ...this.view } }); });
    el("scene-arrows").addEventListener("change", (e) => { this.view.arrows = e.target.checked; this.queue({ view: { ...this.view } }); });

    this.explorer.state.subscribe((change) => {
      // out of sight, the scene is told the newest setting when it comes back into view: a drag
      // of a slider does not re-shape a scene nobody sees
      if (change.kind !== "units") {
        if (!this.#heldBack()) this.#sendParams();
        return;
      }
      this.view.units = this.explorer.state.units; // the legend follows the page's units
      this.queue({ view: { ...this.view } });
    });
    this.explorer.onUpdated(() => this.#afterPlotUpdate());
    document.addEventListener("cmp:time", (e) => {
      if (e.detail && e.detail.source !== "scene" && Number.isFinite(e.detail.t)) this.seek(e.detail.t, "event");
    });
    document.addEventListener("visibilitychange", () => this.#syncPlaying());
    this.#afterPlotUpdate();
    this.clock.playing = this.#effectivePlaying();
    this.queue({ params: true, view: { ...this.view }, time: this.#timeBody() });
    this.#observe(card || this.host);
    setInterval(() => this.#checkStatus(), STATUS_MS);
    this.#wake();
  }

  // ----------------------------------------------------------------- the viewer iframe
  #observe(target) {
    if (!("IntersectionObserver" in window)) { this.inView = true; this.#load(); return; }
    const obs = new IntersectionObserver((entries) => {
      for (const e of entries) this.inView = e.isIntersecting;
      if (this.inView) this.#load();
      if (this.inView && this.paramsLater) { this.paramsLater = false; this.queue({ params: true }); }
      this.#syncPlaying();
    }, { root: el("main"), rootMargin: "100px 0px" });
    obs.observe(target);
  }

  #load() {
    if (this.frame) return;
    const rest = this.software ? this.changedAt + LOAD_REST_MS - performance.now() : 0;
    if (rest > 0) { // software WebGL: not while the settings move (RUN_MS above)
      el("scene-paused-note").hidden = false;
      clearTimeout(this.loadTimer);
      this.loadTimer = setTimeout(() => { if (this.inView) this.#load(); }, rest); // (else when back in sight)
      return;
    }
    el("scene-paused-note").hidden = true;
    const frame = document.createElement("iframe");
    frame.id = "scene-frame";
    frame.title = "3D view of the polisher";
    frame.src = this.#viewerUrl();
    frame.setAttribute("loading", "eager");
    el("scene-frame-box").appendChild(frame);
    this.frame = frame;
    this.#watchStart(frame);
    el("scene-frame-box").dataset.renderer = this.software ? "software" : "gpu";
    this.setStatus("connecting…");
  }

  reload() {
    if (!this.frame) return;
    this.frame.src = this.#viewerUrl();
    this.awaySince = null;
  }

  // The viewer page; in software WebGL with its frame cap and without multisampling (app/viser_proxy.py).
  #viewerUrl() {
    const url = `/scene/viewer/${encodeURIComponent(this.tab)}`;
    return this.software ? `${url}?maxfps=${SOFTWARE_FPS}&antialias=0` : url;
  }

  #sendParams() { if (this.inView) this.queue({ params: true }); else this.paramsLater = true; }

  // A setting changed. In software WebGL it is held back (returns true) until the changes stop: the
  // second change of a run pauses the viewer until then.
  #heldBack() {
    if (!this.software) return false;
    const now = performance.now(), run = now - this.changedAt < RUN_MS;
    this.changedAt = now;
    if (this.frame && run && this.starting) this.#stopStart();
    if (!this.frame) { // not loaded (see #load): the viewer starts with the newest setting
      if (this.inView) this.#load();
      return false;
    }
    if (run && !this.paused) this.#pause(true);
    clearTimeout(this.resumeTimer);
    this.resumeTimer = setTimeout(() => {
      this.resumeTimer = null;
      if (this.paused) this.#pause(false);
      this.#sendParams();
    }, this.paused ? RESUME_MS : RUN_MS);
    return true;
  }

  // The viewer is starting from its load until it has connected (a new connect of the tab) and
  // FIRST_DRAW_MS more.
  get starting() {
    if (!this.frame) return false;
    return this.connectedAt === null || performance.now() - this.connectedAt < FIRST_DRAW_MS;
  }

  async #watchStart(frame) {
    this.connectedAt = null;
    const before = this.server ? this.server.connects : 0;
    while (this.frame === frame && this.connectedAt === null) {
      await new Promise((resolve) => setTimeout(resolve, START_POLL_MS));
      await this.#checkStatus();
      if (this.frame === frame && this.server && this.server.connected && this.server.connects > before) {
        this.connectedAt = performance.now();
      }
    }
  }

  // A drag began while the viewer was starting: it goes, and comes back after the next rest.
  #stopStart() {
    clearTimeout(this.resumeTimer);
    this.resumeTimer = null;
    if (this.paused) this.#pause(false); // (the scene's rate back to the viewer's)
    this.frame.remove();
    this.frame = null;
    this.stops += 1;
    this.setStatus("waiting for the settings to rest");
  }

  #pause(on) {
    this.paused = on;
    this.frame.style.visibility = on ? "hidden" : "";
    el("scene-paused-note").hidden = !on;
    this.queue({ time: { update_rate: this.#rate() } });
  }

  // The most scene updates a second to ask for (null: all of them).
  #rate() {
    if (this.paused) return PAUSED_RATE;
    if (this.reduced) return REDUCED_RATE;
    return this.software ? SOFTWARE_FPS : null;
  }

  async #checkStatus() {
    if (!this.frame || document.hidden) return;
    try {
      const resp = await fetch(`/api/scene/${encodeURIComponent(this.tab)}?status`, { headers: { Accept: "application/json" } });
      if (!resp.ok) return;
      const s = await resp.json();
      this.server = s;
      const why = this.reduced ? " (reduced: slow rendering)" : this.software ? " (WebGL in software)" : "";
      const live = `live · ${Math.round(s.frame_rate || 0)} updates/s${why}`;
      this.setStatus(s.connected ? live : "reconnecting…");
      if (s.connected) this.awaySince = null;
      else if (this.awaySince === null) this.awaySince = performance.now();
      else if (performance.now() - this.awaySince > RELOAD_AFTER_MS) this.reload();
    } catch (_) { this.setStatus("server unreachable"); }
  }

  setStatus(text) { const s = el("scene-status"); if (s) s.textContent = text; }

  // ----------------------------------------------------------------- pushing settings
  queue(part) {
    const before = this.pending || {};
    this.pending = { ...before, ...part };
    if (part.view) this.pending.view = { ...this.view };
    if (part.time) this.pending.time = { ...(before.time || {}), ...part.time };
    // sent at once (changes made in the same task travel together); while one is in flight, the
    // next carries everything queued meanwhile
    if (!this.scheduled) {
      this.scheduled = true;
      queueMicrotask(() => { this.scheduled = false; this.#push(); });
    }
  }

  // One request at a time: what is queued while one is in flight goes out, merged, right after it.
  async #push() {
    if (this.inflight) return;
    while (this.pending) {
      const wait = PARAMS_MS - (performance.now() - this.paramsAt);
      if (this.pending.params && wait > 0) { // what is queued meanwhile travels with it
        this.inflight = new Promise((resolve) => setTimeout(resolve, wait));
        await this.inflight;
        this.inflight = null;
        continue;
      }
      const part = this.pending;
      if (part.params) this.paramsAt = performance.now();
      this.pending = null;
      const body = {};
      if (part.params) Object.assign(body, this.explorer.state.params);
      if (part.view) body.view = part.view;
      if (part.time) body.time = part.time;
      const sent = performance.now();
      this.inflight = fetch(`/api/scene/${encodeURIComponent(this.tab)}`, {
        method: "PUT", headers: { "Content-Type": "application/json", Accept: "application/json" },
        body: JSON.stringify(body),
      }).then(async (resp) => {
        if (!resp.ok) return; // invalid settings: the controls show the error, the scene keeps the last good ones
        const s = await resp.json();
        this.server = s;
        this.pushes += 1;
        // keep the page clock on the server's (its answer is at most a round trip old)
        if (!this.pending || !this.pending.time) { this.clock.fromServer(s); this.#wake(); }
        this.lastPush = { ms: performance.now() - sent, state: s };
        document.dispatchEvent(new CustomEvent("cmp:scene", { detail: { tab: this.tab, state: s } }));
      }).catch(() => this.setStatus("server unreachable"));
      await this.inflight;
      this.inflight = null;
    }
  }

  #timeBody() {
    return { playing: this.#effectivePlaying(), slow_motion: this.clock.slow, t: this.clock.now(),
             t_end: this.clock.tEnd, update_rate: this.#rate() };
  }

  // ----------------------------------------------------------------- the clock
  #effectivePlaying() { return this.userPlaying && this.inView && !document.hidden; }

  #syncPlaying() {
    const want = this.#effectivePlaying();
    if (want === this.clock.playing) return;
    const t = this.clock.now();
    this.clock.playing = want;
    this.clock.anchor(t);
    this.queue({ time: { playing: want, t } });
    this.#wake();
  }

  setPlaying(on) {
    this.userPlaying = on;
    const b = el("scene-play");
    b.textContent = on ? "Pause" : "Play";
    b.setAttribute("aria-pressed", String(on));
    this.#syncPlaying();
  }

  seek(t, source = "api") {
    const end = this.timeRange();
    t = Math.min(Math.max(Number(t) || 0, 0), end);
    this.clock.anchor(t);
    this.queue({ time: { t } });
    this.#showTime(t);
    this.#drawCursor(t);
    if (source !== "event") document.dispatchEvent(new CustomEvent("cmp:time", { detail: { t, source: "scene" } }));
  }

  timeRange() {
    const x = this.#torqueTimes();
    if (x) return x[x.length - 1];
    return this.clock.tEnd || 2 * (this.explorer.state.params.conditioner.sweep_period || 7);
  }

  #torqueTimes() {
    const gd = this.explorer.plotElement(TORQUE_PLOT);
    const x = gd && gd.data && gd.data[0] && gd.data[0].x;
    return x && x.length > 1 && x[x.length - 1] > 0 ? x : null;
  }

  #afterPlotUpdate() {
    const x = this.#torqueTimes();
    const end = x ? x[x.length - 1] : null;
    if (end && end !== this.clock.tEnd) {
      const t = this.clock.now();
      this.clock.tEnd = end;
      this.clock.anchor(Math.min(t, end));
      this.queue({ time: { t_end: end, t: this.clock.now() } });
    }
    const gd = this.explorer.plotElement(TORQUE_PLOT);
    if (gd && typeof gd.on === "function" && !gd.__sceneClick) {
      gd.on("plotly_click", (ev) => { if (ev && ev.points && ev.points.length) this.seek(ev.points[0].x, "plot"); });
      gd.__sceneClick = true;
    }
    this.#drawCursor(this.clock.now()); // a redraw of the plot drops the cursor shape
  }

  // (written only when they change: each write would cost the page a style, layout and paint pass)
  #showTime(t) {
    const out = el("scene-time"), text = `t = ${t.toFixed(2)} s`;
    if (out && out.textContent !== text) out.textContent = text;
    const scrub = el("scene-scrub"), at = String(Math.round((1000 * t) / this.timeRange()));
    if (scrub && document.activeElement !== scrub && scrub.value !== at) scrub.value = at;
  }

  #drawCursor(t) {
    const gd = this.explorer.plotElement(TORQUE_PLOT);
    if (!gd || !gd._fullLayout || typeof Plotly === "undefined") return;
    if (moving(gd)) { // drawn after the move plotly is drawing, once
      if (!this.cursorQueued) {
        this.cursorQueued = true;
        afterMove(gd, () => { this.cursorQueued = false; this.#drawCursor(this.clock.now()); });
      }
      return;
    }
    const others = ((gd.layout && gd.layout.shapes) || []).filter((s) => s.name !== CURSOR_NAME);
    if (gd.layout?.xaxis?.visible === false) { // the plot shows a message (no time axis): no cursor
      if (others.length !== (gd.layout.shapes || []).length) Plotly.relayout(gd, { shapes: others });
      return;
    }
    // one shape edited in place (plotly redraws the shapes only, not the plot)
    const shapes = gd.layout.shapes || [];
    const at = shapes.findIndex((s) => s.name === CURSOR_NAME);
    if (at >= 0) {
      // moved in plotly's drawing (inplace.js): a relayout of a shape's x recomputes the whole plot
      const moved = { shapes: shapes.map((s, i) => (i === at ? { ...s, x0: t, x1: t } : s)), annotations: gd.layout.annotations };
      if ((shapes[at].x0 !== t || shapes[at].x1 !== t) && !moveMarksInPlace(gd, moved)) {
        Plotly.relayout(gd, { [`shapes[${at}].x0`]: t, [`shapes[${at}].x1`]: t });
      }
    } else {
      const cursor = { type: "line", name: CURSOR_NAME, xref: "x", yref: "paper", x0: t, x1: t, y0: 0, y1: 1,
                       line: { color: PALETTE.cursor, width: 1.5, dash: "dot" }, layer: "above" };
      Plotly.relayout(gd, { [`shapes[${shapes.length}]`]: cursor });
    }
    this.cursorT = t;
  }

  // frames of this page (shared with the same-origin viewer): too few means rendering cannot keep up
  #measureFrames(now) {
    this.rafCount += 1;
    const span = now - this.rafSince;
    if (span < FPS_WINDOW_MS) return;
    this.fps = (1000 * this.rafCount) / span;
    this.rafCount = 0;
    this.rafSince = now;
    if (!this.frame || !this.clock.playing || document.hidden || this.paused) return;
    // back to every update only when frames are plentiful and a while has passed (no flip-flopping)
    const want = this.reduced ? this.fps < HIGH_FPS || now - this.reducedAt < RETRY_MS : this.fps < LOW_FPS;
    if (want !== this.reduced) {
      this.reduced = want;
      this.reducedAt = now;
      this.queue({ time: { update_rate: this.#rate() } });
    }
  }

  // The animation loop runs while the clock plays (a paused or hidden view asks for no frames);
  // `#wake()` starts it again when the clock may have started.
  #wake() {
    if (this.ticking || !this.clock.playing || document.hidden) return;
    this.ticking = true;
    this.rafCount = 0;
    this.rafSince = performance.now();
    requestAnimationFrame(() => this.#tick());
  }

  #tick() {
    const now = performance.now();
    if (!this.clock.playing || document.hidden) { this.ticking = false; return; }
    this.#measureFrames(now);
    if (now - this.lastCursor > CURSOR_MS) { // the readout and the cursor follow the clock 10 times a second
      this.lastCursor = now;
      const t = this.clock.now();
      this.#showTime(t);
      this.#drawCursor(t);
    }
    requestAnimationFrame(() => this.#tick());
  }
}
