"""The explorer's fast drawing path, in real headless Chromium: what a slider step hands to plotly.

Structure, not wall time: a step after the first draw moves the torque plot's traces in place
(no Plotly.react, no Plotly.newPlot) and the plot then shows the server's answer for the new
setting; a continuous drag ends with the last slider value drawn; line series are cut to the
pixel columns of their plot while the CSV export keeps every row; and the decimation module
itself (static/decimate.js) keeps each column's extremes, the ends and the gaps of a series.
"""

from __future__ import annotations

import csv
import io
import re

import numpy as np
import pytest

from tests.browser.conftest import run

# Count the calls of the plotly functions that build a plot, per plot element.
COUNT_BUILDS = """() => {
  window.__builds = {};
  for (const name of ['react', 'newPlot']) {
    const orig = Plotly[name];
    Plotly[name] = function (gd, ...rest) {
      const id = typeof gd === 'string' ? gd : gd.id;
      window.__builds[id] = (window.__builds[id] || 0) + 1;
      return orig.call(this, gd, ...rest);
    };
  }
}"""

# What the torque plot shows against the answer the page holds for the current setting.
TORQUE_SHOWN = """() => {
  const app = window.cmpExplorer.app, gd = document.getElementById('plot-torque-time');
  const sim = app.cache.data('simulate'), tq = app.cache.data('torques');
  const total = gd.data.find((t) => t.name === 'M_s(t)');
  const exact = gd.data.find((t) => t.name === 'exact' && (t.yaxis || 'y') === 'y');
  const [lo, hi] = gd._fullLayout.yaxis.range;
  const ys = gd.data.filter((t) => (t.yaxis || 'y') === 'y' && Array.isArray(t.y))
    .flatMap((t) => t.y).filter((v) => v !== null);
  return { current: app.cache.isCurrent('simulate', app.state) && app.cache.isCurrent('torques', app.state),
           total: Array.from(total.y), answer: sim.series.spindle_torque, exact: exact.y[0],
           exactAnswer: tq.methods.exact.spindle_torque, inRange: ys.every((v) => v >= lo && v <= hi),
           pad: app.state.get('process.pad_speed') };
}"""

DRAG = """async (ms) => {
  const slider = document.getElementById('slider-process-pad_speed');
  const seen = new Set();
  const on = (e) => seen.add(e.detail.params);
  document.addEventListener('cmp:updated', on);
  const t0 = performance.now();
  await new Promise((resolve) => {
    const timer = setInterval(() => {
      if (performance.now() - t0 >= ms) { clearInterval(timer); resolve(); return; }
      slider.value = String(Number(slider.value) + 1);
      slider.dispatchEvent(new Event('input', { bubbles: true }));
    }, 16);
  });
  window.__dragSeen = seen;
  return Number(slider.value);
}"""


def test_a_slider_step_moves_the_torque_traces_without_rebuilding_the_plot(explorer, page):
    explorer.open()
    page.evaluate(COUNT_BUILDS)
    before = page.evaluate(TORQUE_SHOWN)
    page.locator("#slider-process-pad_speed").focus()
    for _ in range(3):
        page.keyboard.press("ArrowLeft")
        explorer.settle()
    shown = page.evaluate(TORQUE_SHOWN)
    builds = page.evaluate("window.__builds")
    assert builds.get("plot-torque-time", 0) == 0 and builds.get("plot-e-maps", 0) == 0
    assert shown["pad"] < before["pad"]
    assert shown["current"] and shown["total"] == shown["answer"]  # the plot shows the new answer
    assert shown["exact"] == shown["exactAnswer"]
    # a slower pad raises the spindle torque (M_s ∝ ω/v_p); the axis still holds every value
    assert shown["exactAnswer"] > before["exactAnswer"]
    assert shown["inRange"]
    page.problems.assert_none()


def test_a_large_jump_sets_the_axis_range_to_hold_the_data(explorer, page):
    explorer.open()
    page.evaluate(COUNT_BUILDS)
    for position in ("60", "20"):  # the torque triples or more: far outside the range drawn
        page.evaluate("(v) => { const s = document.getElementById('slider-process-pad_speed'); s.value = v;"
                      " s.dispatchEvent(new Event('input', { bubbles: true })); }", position)
        explorer.settle()
        shown = page.evaluate(TORQUE_SHOWN)
        assert shown["current"] and shown["total"] == shown["answer"] and shown["inRange"]
    assert page.evaluate("window.__builds").get("plot-torque-time", 0) == 0
    page.problems.assert_none()


def test_a_two_second_drag_ends_with_the_last_value_drawn(explorer, page):
    explorer.open()
    page.evaluate("() => { document.getElementById('slider-process-pad_speed').value = '100'; }")
    last = page.evaluate(DRAG, 2000)
    record = explorer.settle()
    assert record["ok"] and record["params"] == page.evaluate("window.cmpExplorer.stateKey()")
    assert last > 110  # the drag moved on one position per input event
    # the store holds the slider's last position, and the plots show the answer for it
    assert page.evaluate("document.getElementById('slider-process-pad_speed').value") == str(last)
    shown = page.evaluate(TORQUE_SHOWN)
    assert shown["current"] and shown["total"] == shown["answer"]
    # on the way, settings were drawn while the slider moved, not only the last one
    assert page.evaluate("window.__dragSeen.size") >= 2
    page.problems.assert_none()


# Each request of a source (its URL and the pad speed asked for) and each cycle drawn (its pad speed),
# with their times, during a drag.
RECORD_AHEAD = """() => {
  window.__asked = []; window.__drawn = [];
  const own = window.fetch;
  window.fetch = function (url, opts) {
    const body = opts && typeof opts.body === 'string' ? JSON.parse(opts.body) : null;
    // a step's model requests travel together (POST /api/batch): each of them counts
    const asked = body && Array.isArray(body.requests) ? body.requests.map((r) => [r.path, r.body])
      : [[String(url), body]];
    for (const [path, b] of asked) {
      if (b && b.process) window.__asked.push([performance.now(), path, b.process.pad_speed]);
    }
    return own.apply(this, arguments);
  };
  document.addEventListener('cmp:updated', (e) => {
    const key = e.detail.params, params = JSON.parse(key.slice(0, key.indexOf('}}') + 2));
    window.__drawn.push([performance.now(), params.process.pad_speed]);
  });
}"""


@pytest.mark.parametrize("query, sources", [("", ("/api/torques", "/api/simulate")),
                                            ("lesson=which-knob", ("/api/torques", "/api/sensitivity"))])
def test_a_drag_asks_for_the_next_setting_while_the_last_one_is_drawn(explorer, page, query, sources):
    # the server computes the next setting while the page draws the one before: in a drag, the requests
    # of a cycle's setting were made before the cycle before it had ended
    page.set_viewport_size({"width": 1920, "height": 1080})
    explorer.open(query)
    page.evaluate("() => { document.getElementById('slider-process-pad_speed').value = '100'; }")
    page.evaluate(RECORD_AHEAD)
    last = page.evaluate(DRAG, 2000)
    record = explorer.settle()
    assert record["ok"] and record["params"] == page.evaluate("window.cmpExplorer.stateKey()")
    asked, drawn = page.evaluate("[window.__asked, window.__drawn]")
    # every setting drawn is one the slider passed through, and the last one drawn is its last
    passed = {round(v, 12) for _, _, v in asked}
    assert all(round(v, 12) in passed for _, v in drawn)
    now = page.evaluate("window.cmpExplorer.app.state.get('process.pad_speed')")
    assert drawn[-1][1] == pytest.approx(now)
    assert last > 110
    ahead = 0
    for (ended, _), (_, pad) in zip(drawn, drawn[1:]):
        first = {url: min((t for t, u, v in asked if url in u and v == pad), default=None) for url in sources}
        assert all(t is not None for t in first.values()), (pad, first)
        ahead += all(t < ended for t in first.values())
    assert ahead >= 2, (ahead, len(drawn))
    page.problems.assert_none()


@pytest.fixture
def narrow(browser, server_url):
    ctx = browser.new_context(viewport={"width": 390, "height": 844}, accept_downloads=True)
    pg = ctx.new_page()
    yield pg
    ctx.close()


def test_lines_are_cut_to_the_plot_width_and_the_csv_keeps_every_row(narrow, server_url):
    from tests.browser.conftest import ExplorerPage

    explorer = ExplorerPage(narrow, server_url)
    explorer.open()
    out = narrow.evaluate("""() => {
      const gd = document.getElementById('plot-factors');
      const c = window.cmpExplorer.app.cache.data('conditioning');
      const lam = gd.data.find((t) => t.name.startsWith('λ_s'));
      return { width: gd._fullLayout._size.w, lengths: gd.data.map((t) => t.x.length), n: c.t.length,
               plottedMax: Math.max(...lam.y), plottedMin: Math.min(...lam.y),
               max: Math.max(...c.lambda_s), min: Math.min(...c.lambda_s),
               sub: lam.x.every((x, i) => c.t.indexOf(x) >= 0
                 && c.lambda_s[c.t.indexOf(x)] === lam.y[i]) };
    }""")
    assert out["n"] > 2 * out["width"] + 2  # more samples than the plot has pixel columns
    assert all(n <= 2 * out["width"] + 2 for n in out["lengths"])
    assert all(n < out["n"] for n in out["lengths"])
    # the points kept are samples of the answer, the extremes among them
    assert out["sub"] and out["plottedMax"] == out["max"] and out["plottedMin"] == out["min"]
    with narrow.expect_download() as info:
        narrow.click("#card-factors [data-export=csv]")
    rows = list(csv.reader(io.StringIO(open(info.value.path()).read())))
    assert len(rows) == out["n"] + 1  # a header and every sample


def test_decimation_keeps_each_columns_extremes_the_ends_and_the_gaps(page, server_url):
    page.goto(server_url + "/api/health")
    out = run(page, """
      const { minMaxIndices, decimateTraces } = await import('/static/decimate.js');
      const n = 10000, x = [], y = [];
      for (let i = 0; i < n; i++) {
        x.push(i / n);
        y.push(Math.sin(40 * i / n) + (i === 4321 ? 5 : 0) - (i === 777 ? 3 : 0));
      }
      y[5000] = null;
      const idx = minMaxIndices(x, y, 100);
      // 100 columns over the x range
      const column = (v) => Math.min(99, Math.floor((v - x[0]) * 100 / (x[n - 1] - x[0])));
      const columns = new Map();
      for (let i = 0; i < n; i++) if (y[i] !== null) {
        const c = column(x[i]);
        const m = columns.get(c) || { lo: Infinity, hi: -Infinity };
        m.lo = Math.min(m.lo, y[i]); m.hi = Math.max(m.hi, y[i]); columns.set(c, m);
      }
      const kept = new Map();
      for (const i of idx) if (y[i] !== null) {
        const c = column(x[i]);
        const m = kept.get(c) || { lo: Infinity, hi: -Infinity };
        m.lo = Math.min(m.lo, y[i]); m.hi = Math.max(m.hi, y[i]); kept.set(c, m);
      }
      const sameExtremes = [...columns].every(([c, m]) => kept.get(c) && kept.get(c).lo === m.lo
        && kept.get(c).hi === m.hi);
      const short = minMaxIndices([0, 1, 2], [3, 1, 2], 100);
      const traces = decimateTraces([
        { type: 'scatter', mode: 'lines', x, y, customdata: y.map((v, i) => i) },
        { type: 'scatter', mode: 'markers', x, y },
        { type: 'heatmap', x, y, z: [[1]] },
      ], 100);
      const t = traces[0];
      return { count: idx.length, ascending: idx.every((v, i) => i === 0 || v > idx[i - 1]),
               ends: [idx[0], idx[idx.length - 1]], gap: idx.includes(5000),
               spikes: [idx.includes(4321), idx.includes(777)], sameExtremes, short, picked: t.x.length,
               custom: t.customdata.every((c, i) => t.x[i] === x[c] && t.y[i] === y[c]),
               untouched: traces[1].x.length };
    """)
    assert out["count"] <= 2 * 100 + 3  # two a column, the ends and the gap
    assert out["ascending"] and out["ends"] == [0, 9999] and out["gap"]
    assert out["spikes"] == [True, True] and out["sameExtremes"]
    assert out["short"] == [0, 1, 2]  # a series short enough already is kept whole
    assert out["picked"] == out["count"] and out["custom"]  # customdata picked with the points
    assert out["untouched"] == 10000  # markers are not cut


# The torque plot's total-spindle-torque line and the band filled under it, as drawn in the SVG:
# every point of the line's path and the area of the fill's polygon, both in data units (the
# pixels converted back through the plot's axes); with plotly's records of the trace.
DRAWN = """() => {
  const gd = document.getElementById('plot-torque-time');
  const k = gd._fullData.findIndex((t) => t.name === 'M_s(t)');
  const fd = gd._fullData[k], xa = gd._fullLayout.xaxis, ya = gd._fullLayout.yaxis;
  const points = (d) => d.replace(/Z/g, '').split(/(?=[ML])/).filter((s) => s.length > 1)
    .map((s) => s.slice(1).split(',').map(Number)).map(([px, py]) => [xa.p2c(px), ya.p2c(py)]);
  const area = (p) => { let a = 0; for (let i = 0; i < p.length; i++) { const [x1, y1] = p[i];
    const [x2, y2] = p[(i + 1) % p.length]; a += x1 * y2 - x2 * y1; } return Math.abs(a) / 2; };
  const line = gd.calcdata[k][0].node3.node().querySelector('.js-line').getAttribute('d');
  const fill = fd._prevtrace._nextFill.node().getAttribute('d');
  return { line: points(line), fillArea: area(points(fill)), yPerPx: 1 / Math.abs(ya._m),
           xPerPx: 1 / Math.abs(xa._m), x: Array.from(gd.data[k].x), y: Array.from(gd.data[k].y),
           below: Array.from(gd.data[fd._prevtrace.index].y), hover: gd.calcdata[k].map((p) => p.y),
           range: ya.range.slice(),
           answer: window.cmpExplorer.app.cache.data('simulate').series.spindle_torque };
}"""

COUNT_PLOTLY = """() => {
  window.__calls = {};
  for (const name of ['react', 'newPlot', 'animate', 'update', 'restyle', 'relayout']) {
    const orig = Plotly[name];
    Plotly[name] = function (gd, ...rest) {
      const id = (typeof gd === 'string' ? gd : gd.id) + ':' + name;
      window.__calls[id] = (window.__calls[id] || 0) + 1;
      return orig.call(this, gd, ...rest);
    };
  }
}"""


def _interp(line, x):
    return np.interp(x, [p[0] for p in line], [p[1] for p in line])


def test_a_small_step_is_drawn_into_plotlys_paths_and_matches_plotlys_own_drawing(explorer, page):
    explorer.open()
    slider = page.locator("#slider-process-pad_speed")
    slider.focus()
    page.keyboard.press("ArrowRight")  # a first step may set the axis ranges (an animated move)
    explorer.settle()
    page.evaluate(COUNT_PLOTLY)
    page.keyboard.press("ArrowLeft")  # back: the values stay inside the ranges shown
    explorer.settle()
    calls = {k: v for k, v in page.evaluate("window.__calls").items() if k.startswith("plot-torque-time")}
    assert calls == {}, calls  # plotly was not called: the step was written into its paths
    drawn = page.evaluate(DRAWN)
    # plotly's records follow: the trace's values are the server's answer, and hover reads them
    assert drawn["y"] == drawn["answer"] and drawn["hover"] == drawn["answer"]
    # the path passes through every value, to the 0.01 px the path is written with
    xtol, tol = 0.02 * drawn["xPerPx"], 0.02 * drawn["yPerPx"]
    assert len(drawn["line"]) == len(drawn["x"])
    for (px, py), x, y in zip(drawn["line"], drawn["x"], drawn["y"]):
        assert px == pytest.approx(x, abs=xtol) and py == pytest.approx(y, abs=tol)
    # the band between the line and the one below it: its polygon's area is the integral of their
    # difference (trapezoids over the same times), to the path's rounding
    band = abs(float(np.trapezoid(np.subtract(drawn["y"], drawn["below"]), drawn["x"])))
    assert band > 0 and drawn["fillArea"] == pytest.approx(band, rel=1e-3)
    # plotly's own drawing of the same answer (a full redraw) is the same line and the same band:
    # within the 0.75 px its line simplification may leave out (which also moves the band's area)
    page.evaluate("() => { const c = window.cmpExplorer.app.cards;"
                  " c.draw(c.plots.find((p) => p.id === 'torque-time'), true); }")
    own = page.evaluate(DRAWN)
    assert own["y"] == drawn["y"]
    ys = _interp(own["line"], [p[0] for p in drawn["line"]])
    assert max(abs(a - p[1]) for a, p in zip(ys, drawn["line"])) <= own["yPerPx"]
    assert own["fillArea"] == pytest.approx(band, rel=3e-2)
    page.problems.assert_none()


def test_autoscale_after_steps_drawn_in_place_fits_the_new_values(explorer, page):
    explorer.open()
    slider = page.locator("#slider-process-pad_speed")
    slider.focus()
    for key in ("ArrowRight", "ArrowLeft", "ArrowLeft"):
        page.keyboard.press(key)
        explorer.settle()
    assert page.evaluate("document.getElementById('plot-torque-time')._inPlace")
    page.evaluate(COUNT_BUILDS)
    # plotly's autoscale, as its modebar button does it: its extremes are from an older drawing, so
    # the plot is drawn anew from the answer held, and the axis holds every value of it
    page.evaluate("() => Plotly.relayout('plot-torque-time',"
                  " { 'yaxis.autorange': true, 'yaxis2.autorange': true })")
    explorer.wait_until("() => window.__builds['plot-torque-time'] >= 1")
    explorer.wait_until("() => !document.getElementById('plot-torque-time')._inPlace")
    shown = page.evaluate(TORQUE_SHOWN)
    assert shown["current"] and shown["total"] == shown["answer"] and shown["inRange"]
    drawn = page.evaluate(DRAWN)
    lo, hi = drawn["range"]
    assert lo <= min(drawn["answer"]) and max(drawn["answer"]) <= hi
    page.problems.assert_none()


# A page function's helper: the pixels of an image ({w, h, rgba}) from its address.
READ_IMAGE = """const readImage = (href) => new Promise((resolve, reject) => {
    const im = new Image();
    im.onload = () => {
      const c = document.createElement('canvas');
      c.width = im.width; c.height = im.height;
      const g = c.getContext('2d');
      g.drawImage(im, 0, 0);
      const rgba = Array.from(g.getImageData(0, 0, im.width, im.height).data);
      resolve({ w: im.width, h: im.height, rgba });
    };
    im.onerror = reject;
    im.src = href;
  });"""


# What the velocity-field plot shows: the heatmap image's pixels, the arrows' paths and the stick
# point's position in the plot's pixels, against the values plotly holds and the page's answer.
FIELD = """async () => {
  """ + READ_IMAGE + """
  const gd = document.getElementById('plot-velocity-field');
  const fl = gd._fullLayout, xa = fl.xaxis, ya = fl.yaxis, heat = gd._fullData[0];
  const image = gd.querySelector('.hm image');
  const pixels = await readImage(image.getAttribute('href'));
  const group = (i) => gd.calcdata[i][0].node3.node();
  const arrows = gd.data.findIndex((t) => t.name === 'friction force on the wafer');
  const stick = gd.data.findIndex((t) => t.name && t.name.includes('stick point'));
  const si = window.cmpExplorer.app.cache.data('kinematics').speed;
  const cd = gd.calcdata[0][0].z;
  return {
    pixels, box: ['x', 'y', 'width', 'height'].map((k) => Number(image.getAttribute(k))),
    range: [heat.zmin, heat.zmax], zauto: heat.zauto, z: gd.data[0].z, si,
    hoverZ: cd.map((row) => row.map((v) => (v === undefined ? null : v))),
    paths: [...group(arrows).querySelectorAll('.js-line')].map((p) => p.getAttribute('d')),
    arrows: gd.data[arrows].x.map((x, j) => (x === null ? null : [xa.c2p(x), ya.c2p(gd.data[arrows].y[j])])),
    stick: stick < 0 ? null : {
      at: [xa.c2p(gd.data[stick].x[0]), ya.c2p(gd.data[stick].y[0])],
      transform: group(stick).querySelector('path.point').getAttribute('transform') },
    rendered: Number(gd.dataset.rendered),
  };
}"""


def _open_plot(explorer, query: str, plot: str) -> None:
    """Open the explorer with `query` and wait until the plot `plot` (an id without `plot-`) is drawn."""
    explorer.open(query)
    explorer.page.locator(f"#card-{plot}").scroll_into_view_if_needed()
    explorer.wait_until(f"() => Number(document.getElementById('plot-{plot}').dataset.rendered) > 0")


def _step(explorer, slider: str, d: int) -> None:
    """Move a slider `d` positions, as arrow keys do (a lesson's view keeps the sliders out of the
    keyboard's reach), and wait for the update."""
    explorer.page.evaluate("([id, d]) => { const s = document.getElementById(id);"
                           " s.value = String(Number(s.value) + d);"
                           " s.dispatchEvent(new Event('input', { bubbles: true })); }", [slider, d])
    explorer.settle()


def _steps_in_place(explorer, slider: str, plot: str, deltas) -> None:
    """Steps of a slider that the plot `plot` draws without calling plotly (written into its drawing)."""
    explorer.page.evaluate(COUNT_PLOTLY)
    for d in deltas:
        _step(explorer, slider, d)
    calls = {k: v for k, v in explorer.page.evaluate("window.__calls").items() if k.startswith(plot)}
    assert calls == {}, calls


def _moved_in_place(explorer, slider: str, plot: str, read: str):
    """What `read` (a page function given the plot element's id) returns before and after three steps of
    a slider drawn in place in the plot `plot` (after a first step, which may set new ranges)."""
    _step(explorer, slider, 1)
    before = explorer.page.evaluate(read, f"plot-{plot}")
    _steps_in_place(explorer, slider, f"plot-{plot}", (1, 1, -1))
    return before, explorer.page.evaluate(read, f"plot-{plot}")


def _points(d):
    return [[float(v) for v in p.split(",")] for p in re.findall(r"-?[\d.]+,-?[\d.]+", d)]


def _runs(points):
    """The runs of `points` ([x, y] in pixels, None at a gap)."""
    runs, run = [], []
    for p in points + [None]:
        if p is None:
            if run:
                runs.append(run)
            run = []
        else:
            run.append(p)
    return runs


def _subpaths(paths):
    """The subpaths ("M ... L ...") of the `d` of each of a line's paths, in order."""
    return [m for d in paths for m in re.findall(r"M[^M]+", d or "")]


def _check_runs(paths, points, abs_px=0.006):
    """Each run of `points` is one subpath of the line's `paths` (one path each as plotly draws them,
    or several in one when drawn in place), through those points, in order."""
    runs, drawn = _runs(points), _subpaths(paths)
    assert len(runs) == len(drawn)
    for points_of_run, d in zip(runs, drawn):
        assert np.array(_points(d)) == pytest.approx(np.array(points_of_run), abs=abs_px)


def _check_field(shown):
    # the heatmap holds the answer in display units (one factor for every cell) and hover reads it
    z, si = np.array(shown["z"], dtype=float), np.array(shown["si"], dtype=float)
    ok = np.isfinite(si)
    assert (np.isfinite(z) == ok).all() and ok.sum() > 100
    factor = z[ok] / si[ok]
    assert factor == pytest.approx(np.full(factor.shape, factor[0]), rel=1e-9)
    assert np.array(shown["hoverZ"], dtype=float)[ok] == pytest.approx(z[ok], rel=1e-12)
    lo, hi = shown["range"]
    assert not shown["zauto"] and lo <= z[ok].min() and z[ok].max() <= hi
    # each run of arrow points between gaps is one path through those points' pixels (0.01 px)
    assert len(shown["paths"]) > 20
    _check_runs(shown["paths"], shown["arrows"])
    if shown["stick"]:
        tx, ty = map(float, re.findall(r"-?[\d.]+", shown["stick"]["transform"]))
        assert [tx, ty] == pytest.approx(shown["stick"]["at"], abs=0.006)


# the lesson's view, and a pad slower than the wafer edge (the preset's setting): a stick point
@pytest.mark.parametrize("query", ["lesson=relative-velocity",
                                   "process.pad_speed=0.254&process.carrier_speed=12.566370614359172"])
def test_the_velocity_field_is_repainted_in_place_and_matches_plotlys_own_drawing(explorer, page, query):
    _open_plot(explorer, query, "velocity-field")
    # plotly was not called: the steps were painted into its drawing
    before, shown = _moved_in_place(explorer, "slider-process-pad_speed", "velocity-field", FIELD)
    assert shown["range"] == before["range"]  # the colour range (and its bar) stayed
    assert shown["z"] != before["z"] and shown["paths"] != before["paths"]
    _check_field(shown)
    if "carrier" in query:
        assert shown["stick"] and shown["stick"]["at"] != before["stick"]["at"]
    # plotly's own drawing of the same answer: the same pixels (to the rounding of a channel), the
    # same image box, the same arrows and stick point
    page.evaluate("() => { const c = window.cmpExplorer.app.cards;"
                  " c.draw(c.plots.find((p) => p.id === 'velocity-field'), true); }")
    own = page.evaluate(FIELD)
    assert own["rendered"] > shown["rendered"] and own["range"] == shown["range"]
    assert own["box"] == shown["box"] and own["pixels"]["w"] == shown["pixels"]["w"] > 10
    diff = np.abs(np.subtract(own["pixels"]["rgba"], shown["pixels"]["rgba"]))
    assert diff.max() <= 1, diff.max()
    assert [len(_points(d)) for d in own["paths"]] == [len(_points(d)) for d in shown["paths"]]
    assert np.concatenate([_points(d) for d in own["paths"]]) == pytest.approx(
        np.concatenate([_points(d) for d in shown["paths"]]), abs=0.011)
    if shown["stick"]:
        assert own["stick"]["transform"] == shown["stick"]["transform"]
    page.problems.assert_none()


# The velocity field's colour bar as drawn: its range, each tick label's text and position, the
# plot area, the bar's box and the title's place.
COLOUR_BAR = """() => {
  const gd = document.getElementById('plot-velocity-field'), fd = gd._fullData[0];
  const cb = gd.querySelector('.colorbar');
  return { range: [fd.zmin, fd.zmax], size: gd._fullLayout._size,
           ticks: [...cb.querySelectorAll('.cbaxis text')].map((t) => [t.textContent,
             Number(/translate\\(0,([-\\d.]+)\\)/.exec(t.getAttribute('transform'))[1])]),
           bg: Number(cb.querySelector('.cbbg').getAttribute('width')),
           title: cb.querySelector('.cbtitle').getAttribute('transform'),
           rendered: Number(gd.dataset.rendered) };
}"""


def test_a_new_colour_range_is_written_into_the_colour_bar_where_plotly_puts_its_ticks(explorer, page):
    _open_plot(explorer, "lesson=relative-velocity", "velocity-field")
    page.evaluate(COUNT_PLOTLY)
    first = page.evaluate(COLOUR_BAR)
    shown, seen = first, [first["range"]]
    for _ in range(30):  # pad-speed steps until the colour range has moved twice
        _step(explorer, "slider-process-pad_speed", 2)
        shown = page.evaluate(COLOUR_BAR)
        if shown["range"] != seen[-1]:
            seen.append(shown["range"])
        if len(seen) == 3:
            break
    assert len(seen) == 3, seen
    calls = {k: v for k, v in page.evaluate("window.__calls").items() if k.startswith("plot-velocity-field")}
    assert calls == {}, calls  # painted and labelled in place: plotly was not called
    labels = [float(t.replace("\u2212", "-")) for t, _ in shown["ticks"]]
    lo, hi = shown["range"]
    assert len(labels) >= 3 and all(lo <= v <= hi for v in labels) and labels == sorted(labels)
    assert shown["ticks"] != first["ticks"]
    _check_field(page.evaluate(FIELD))
    # plotly's own drawing of the same figure: the same labels at the same heights, the same plot
    # area, bar and title
    page.evaluate("() => { const c = window.cmpExplorer.app.cards;"
                  " c.draw(c.plots.find((p) => p.id === 'velocity-field'), true); }")
    own = page.evaluate(COLOUR_BAR)
    assert own["rendered"] > shown["rendered"] and own["range"] == shown["range"]
    assert [t for t, _ in own["ticks"]] == [t for t, _ in shown["ticks"]]
    assert [y for _, y in own["ticks"]] == pytest.approx([y for _, y in shown["ticks"]], abs=0.011)
    assert own["size"] == shown["size"] and own["bg"] == pytest.approx(shown["bg"], abs=0.01)
    assert own["title"] == shown["title"]
    page.problems.assert_none()


# The conditioner's path on the belt plot: per trace its line paths and its points in pixels, the
# axis ranges, and the answer's path along the pad.
TRAJECTORY = """() => {
  const gd = document.getElementById('plot-trajectory'), fl = gd._fullLayout;
  return gd.data.map((t, i) => {
    const xa = fl['xaxis' + (t.xaxis || 'x').slice(1)], ya = fl['yaxis' + (t.yaxis || 'y').slice(1)];
    const lines = gd.calcdata[i][0].node3.node().querySelectorAll('.js-line');
    return { name: t.name, range: xa.range, x: t.x, paths: [...lines].map((p) => p.getAttribute('d')),
             points: t.x.map((x, j) => (x === null ? null : [xa.c2p(x), ya.c2p(t.y[j])])) };
  });
}"""


def test_the_conditioner_path_moves_in_place_on_a_held_axis_range(explorer, page):
    _open_plot(explorer, "lesson=conditioning", "trajectory")
    before, shown = _moved_in_place(explorer, "slider-process-pad_speed", "trajectory", TRAJECTORY)
    for was, now in zip(before, shown):
        assert now["range"] == was["range"]  # held: the lines moved inside the axes drawn
        assert now["x"] != was["x"]  # the path along the pad scales with the pad speed
        xs = [v for v in now["x"] if v is not None]
        assert now["range"][0] <= min(xs) and max(xs) <= now["range"][1]
        _check_runs(now["paths"], now["points"])  # the belt's wraps may fall on other points
    page.problems.assert_none()


def test_a_line_broken_into_more_or_fewer_runs_is_drawn_in_place_through_plotlys_points(explorer, page):
    # the belt's path wraps a number of times that follows the pad speed: drawn in place with another
    # number of runs than plotly drew (a gap opened, one closed), the line passes through the points
    # plotly's own drawing of the same values passes through
    _open_plot(explorer, "lesson=conditioning", "trajectory")
    out = page.evaluate("""async () => {
      const { drawInPlace } = await import('/static/inplace.js');
      const gd = document.getElementById('plot-trajectory');
      const i = gd.data.findIndex((t) => t.xaxis === 'x2');
      const t = gd.data[i], x = [...t.x], y = [...t.y], n = x.length;
      const ok = (j) => x[j] !== null;
      const wasRuns = gd.calcdata[i][0].node3.node().querySelectorAll('.js-line').length;
      const open = [...x.keys()].find((j) => j > 4 && j < n - 4 && [-2, -1, 0, 1, 2].every((d) => ok(j + d)));
      x[open] = y[open] = null;
      const shut = [...x.keys()].filter((j) => j > 2 && j < n - 3 && !ok(j));
      for (const j of shut.slice(0, 2)) { x[j] = x[j + 1]; y[j] = y[j + 1]; }
      const traces = gd.data.map((tr, k) => (k === i ? { ...tr, x, y } : tr));
      const lines = () => [...gd.calcdata[i][0].node3.node().querySelectorAll('.js-line')]
        .map((p) => p.getAttribute('d'));
      const xa = gd._fullLayout.xaxis2, ya = gd._fullLayout.yaxis2;
      const points = x.map((v, j) => (v === null ? null : [xa.c2p(v), ya.c2p(y[j])]));
      const moved = drawInPlace(gd, [i], traces);
      const own = lines();
      Plotly.newPlot(gd, traces.map((tr) => ({ ...tr, x: [...tr.x], y: [...tr.y] })), gd.layout);
      return { moved, wasRuns, shut: shut.length, own, plotly: lines(), points };
    }""")
    assert out["moved"] and out["shut"] >= 2
    assert len(out["own"]) == out["wasRuns"]  # the paths plotly made, one more run and two fewer in them
    assert len(_runs(out["points"])) == out["wasRuns"] - 1 == len(out["plotly"])
    _check_runs(out["own"], out["points"])
    # plotly leaves out the points a straight segment passes through: its points are among those drawn
    # here, each run starting and ending at the same points
    own, theirs = _subpaths(out["own"]), _subpaths(out["plotly"])
    assert len(own) == len(theirs)
    for mine, plotly in zip(own, theirs):
        a, b = np.array(_points(mine)), np.array(_points(plotly))
        assert a[[0, -1]] == pytest.approx(b[[0, -1]], abs=0.011)
        assert all(np.abs(a - p).max(axis=1).min() <= 0.011 for p in b)
    page.problems.assert_none()


# The pattern plot's contact-height line and label: the line's path and the label's box in the page,
# and where the line belongs (the contact height in the plot's pixels).
CONTACT_MARK = """() => {
  const gd = document.getElementById('plot-pattern'), fl = gd._fullLayout;
  const line = gd.querySelector('.shapelayer path[data-index="0"]');
  const label = gd.querySelector('.annotation[data-index="0"]').getBoundingClientRect();
  const hc = gd.layout.shapes[0].y0;
  return { d: line.getAttribute('d'), y: fl.yaxis._offset + fl.yaxis.l2p(hc), hc,
           left: fl._size.l, right: fl._size.l + fl._size.w,
           label: [label.left, label.top, label.right, label.bottom], rendered: Number(gd.dataset.rendered) };
}"""


def test_a_line_and_its_label_moved_by_a_step_are_moved_in_place_and_where_plotly_puts_them(explorer, page):
    _open_plot(explorer, "lesson=patterned-wafer", "pattern")
    before, shown = _moved_in_place(explorer, "slider-pattern-contact_height", "pattern", CONTACT_MARK)
    assert shown["hc"] != before["hc"]
    (x0, y0), (x1, y1) = _points(shown["d"])
    assert [x0, x1] == pytest.approx([shown["left"], shown["right"]], abs=0.01)
    assert y0 == pytest.approx(shown["y"], abs=0.01) and y1 == pytest.approx(shown["y"], abs=0.01)
    dy = shown["y"] - before["y"]
    assert abs(dy) > 0.5 and shown["label"][1] - before["label"][1] == pytest.approx(dy, abs=0.5)
    # plotly's own drawing of the same setting: the same line, the label in the same place (to a pixel)
    page.evaluate("() => { const c = window.cmpExplorer.app.cards;"
                  " c.draw(c.plots.find((p) => p.id === 'pattern'), true); }")
    own = page.evaluate(CONTACT_MARK)
    assert own["rendered"] > shown["rendered"]
    assert np.array(_points(own["d"])) == pytest.approx(np.array(_points(shown["d"])), abs=0.01)
    assert own["label"] == pytest.approx(shown["label"], abs=1)  # plotly places text on whole pixels
    page.problems.assert_none()


# The Stribeck curves on their log speed axis: per trace the line paths and the points in pixels.
STRIBECK = """() => {
  const gd = document.getElementById('plot-stribeck'), xa = gd._fullLayout.xaxis, ya = gd._fullLayout.yaxis;
  return { range: xa.range, type: xa.type, x: gd.data[0].x, traces: gd.data.map((t, i) => ({
    paths: [...gd.calcdata[i][0].node3.node().querySelectorAll('.js-line')].map((p) => p.getAttribute('d')),
    points: t.x.map((x, j) => [xa.c2p(x), ya.c2p(t.y[j])]) })) };
}"""


def test_the_stribeck_curves_move_in_place_along_a_held_log_axis(explorer, page):
    _open_plot(explorer, "lesson=lugre-friction", "stribeck")
    # the speeds drawn follow the Stribeck velocity; the axis keeps its range in decades
    before, shown = _moved_in_place(explorer, "slider-friction-stribeck_velocity", "stribeck", STRIBECK)
    assert shown["type"] == "log" and shown["range"] == before["range"] and shown["x"] != before["x"]
    lo, hi = np.log10(min(shown["x"])), np.log10(max(shown["x"]))
    assert shown["range"][0] <= lo and hi <= shown["range"][1]
    for t in shown["traces"]:
        _check_runs(t["paths"], t["points"])
    page.problems.assert_none()


# Every heatmap of a plot: its image's pixels and box, its colour range.
HEATMAPS = """async (id) => {
  """ + READ_IMAGE + """
  const gd = document.getElementById(id);
  const out = [];
  for (let i = 0; i < gd.data.length; i++) {
    if (gd._fullData[i].type !== 'heatmap') continue;
    const image = gd.calcdata[i][0].node3.node().querySelector('image');
    out.push({ range: [gd._fullData[i].zmin, gd._fullData[i].zmax], z: gd.data[i].z,
               box: ['x', 'y', 'width', 'height'].map((k) => Number(image.getAttribute(k))),
               rgba: (await readImage(image.getAttribute('href'))).rgba });
  }
  return { maps: out, rendered: Number(gd.dataset.rendered) };
}"""


def test_the_e_maps_are_repainted_in_place_on_a_viridis_scale_as_plotly_paints_them(explorer, page):
    # the wafer radius changes both maps (E_s ~ R^3, E_r ~ R^2); their colour scale is given in hex
    explorer.open()
    explorer.wait_until("() => Number(document.getElementById('plot-e-maps').dataset.rendered) > 0")
    before, shown = _moved_in_place(explorer, "slider-wafer-radius", "e-maps", HEATMAPS)
    assert len(shown["maps"]) == 2
    for was, now in zip(before["maps"], shown["maps"]):
        assert now["range"] == was["range"] and now["z"] != was["z"]
        z = np.array(now["z"], dtype=float)
        assert now["range"][0] <= np.nanmin(z) and np.nanmax(z) <= now["range"][1]
    page.evaluate("() => { const c = window.cmpExplorer.app.cards;"
                  " c.draw(c.plots.find((p) => p.id === 'e-maps'), true); }")
    own = page.evaluate(HEATMAPS, "plot-e-maps")
    assert own["rendered"] > shown["rendered"]
    for mine, theirs in zip(shown["maps"], own["maps"]):
        assert theirs["range"] == mine["range"] and theirs["box"] == mine["box"]
        assert len(theirs["rgba"]) == len(mine["rgba"]) > 400
        assert np.abs(np.subtract(theirs["rgba"], mine["rgba"])).max() <= 1
    page.problems.assert_none()


# The y tick labels of the torque plot and where they stand, on screen and in the SVG the exports draw.
EXPORTED_TICKS = """async () => {
  const { shownFigure } = await import('/static/exports.js');
  const gd = document.getElementById('plot-torque-time');
  const ticks = (root) => [...root.querySelectorAll('.ytick text')]
    .map((t) => [t.textContent, t.getAttribute('transform')]);
  const size = { width: gd.clientWidth, height: gd.clientHeight };
  const url = await Plotly.toImage(shownFigure(gd), { format: 'svg', ...size });
  const svg = decodeURIComponent(url.slice(url.indexOf(',') + 1));
  const doc = new DOMParser().parseFromString(svg, 'image/svg+xml');
  return { screen: ticks(gd), exported: ticks(doc) };
}"""


def test_an_export_after_steps_drawn_in_place_shows_the_axes_as_on_screen(explorer, page):
    explorer.open()
    for d in (1, -1, -1, -1, -1):  # the axis keeps its range over steps drawn in place
        _step(explorer, "slider-process-pad_speed", d)
    assert page.evaluate("document.getElementById('plot-torque-time')._inPlace")
    shown = page.evaluate(EXPORTED_TICKS)
    assert shown["screen"] and shown["exported"] == shown["screen"]
    page.problems.assert_none()


# Small plotly figures drawn in the explorer's page, each then changed in a way only plotly can draw
# right (drawInPlace / moveMarksInPlace must refuse: false, nothing written) or in a way the in-place
# path draws (true): the checks that send a step back to plotly.
REFUSALS = """async () => {
  const { drawInPlace, moveMarksInPlace } = await import('/static/inplace.js');
  const plot = async (data, layout) => {
    const gd = document.createElement('div');
    gd.style.cssText = 'position: fixed; left: 0; top: 0; width: 400px; height: 300px';
    document.body.appendChild(gd);
    await Plotly.newPlot(gd, data, { width: 400, height: 300, ...layout });
    return gd;
  };
  const fixed = { xaxis: { range: [-1, 6], autorange: false }, yaxis: { range: [-1, 10], autorange: false } };
  const out = {};
  const markers = (extra, y) => ({ type: 'scatter', mode: 'markers', x: [0, 1, 2], y: [1, 2, y], ...extra });
  for (const [name, extra] of [['markers', {}], ['clipOff', { cliponaxis: false }],
                               ['angleref', { marker: { symbol: 'arrow', angleref: 'previous' } }]]) {
    // the third point moves into the axes (inside them for the plain markers)
    const gd = await plot([markers(extra, name === 'markers' ? 4 : 12)], fixed);
    out[name] = drawInPlace(gd, [0], [markers(extra, 5)]);
  }
  const bar = (vals) => ({ tickmode: 'array', tickvals: vals, ticktext: vals.map(String) });
  const heat = (extra) => ({ type: 'heatmap', x: [0, 1, 2, 3], y: [0, 1], z: [[1, 2, 3, 4], [2, null, 4, 5]],
                             zmin: 0, zmax: 10, zsmooth: 'fast', ...extra });
  const z2 = [[2, 3, 4, 5], [3, null, 5, 6]];
  for (const [name, extra, change] of [
    ['heatZ', {}, { z: z2 }], ['heatX', {}, { x: [2, 3, 4, 5], z: z2 }],
    ['heatCustom', { customdata: [['a', 'b', 'c', 'd'], ['e', 'f', 'g', 'h']] },
     { z: z2, customdata: [['A', 'b', 'c', 'd'], ['e', 'f', 'g', 'h']] }],
    ['heatGaps', { connectgaps: true }, { z: z2 }], ['heatText', { texttemplate: '%{z}' }, { z: z2 }],
    ['heatAuto', { zmin: undefined, zmax: undefined }, { z: z2 }],
    // a new colour range: its ticks written into a bar whose ticks are given and whose widest label
    // keeps its width; a bar whose ticks plotly chooses, or whose labels widen, is plotly's to draw
    ['heatBar', { colorbar: bar([0, 5, 10]) }, { z: z2, zmax: 12, colorbar: bar([0, 5, 10]) }],
    ['heatBarCount', { colorbar: bar([0, 5, 10]) },
     { z: z2, zmax: 14, colorbar: bar([0, 2, 4, 6, 8, 10, 12, 14]) }],
    ['heatBarAuto', {}, { z: z2, zmax: 12 }],
    ['heatBarWider', { colorbar: bar([0, 5, 10]) }, { z: z2, zmax: 100, colorbar: bar([0, 50, 100]) }]]) {
    const gd = await plot([heat(extra)], fixed);
    out[name] = drawInPlace(gd, [0], [{ ...heat(extra), ...change }]);
    if (name === 'heatBarCount') { // the bar written, then as plotly draws the new figure
      const ticks = () => [...gd.querySelectorAll('.cbaxis text')]
        .map((t) => [t.textContent, t.getAttribute('transform')]);
      out.barTicks = ticks();
      await Plotly.react(gd, [{ ...heat(extra), ...change }], { width: 400, height: 300, ...fixed });
      out.barOwnTicks = ticks();
    }
  }
  const note = (x) => ({ x, y: 0.5, xref: 'x', yref: 'paper', text: 'NOTE', showarrow: false });
  const line = (y) => ({ type: 'line', xref: 'paper', x0: 0, x1: 1, yref: 'y', y0: y, y1: y });
  for (const [name, from, to] of [['noteIn', 1, 2.5], ['noteOff', 8, 2.5], ['noteOut', 1, 8]]) {
    const gd = await plot([{ x: [0, 5], y: [0, 1] }], { ...fixed, annotations: [note(from)] });
    out[name] = moveMarksInPlace(gd, { annotations: [note(to)] });
    if (name === 'noteIn') out.noteText = gd.querySelector('.annotation').textContent;
  }
  for (const [name, from, to] of [['lineIn', 2, 5], ['lineOut', 2, 12]]) {
    const gd = await plot([{ x: [0, 5], y: [0, 1] }], { ...fixed, shapes: [line(from)] });
    out[name] = moveMarksInPlace(gd, { shapes: [line(to)] });
  }
  // horizontal bars with outside labels on plotly's own range: lengths that fit, a bar changing sign,
  // one past the range, bars shrunk to a small part of it, a new category
  const { moveBarsInPlace } = await import('/static/inplace_bar.js');
  const bars = (x, y = ['a', 'b', 'c']) => [{ type: 'bar', orientation: 'h', x, y, textposition: 'outside',
                                               cliponaxis: false, text: x.map((v) => v.toFixed(2)) }];
  const barLayout = () => ({ yaxis: { type: 'category' }, showlegend: false });
  const drawing = (gd) => [...gd.querySelectorAll('.point')].map((p) => p.innerHTML).join();
  for (const [name, x, y] of [['barsIn', [1.9, -0.9, 0.5]], ['barsSign', [2, 1, 0.5]],
                              ['barsOut', [3, -1, 0.5]], ['barsShrunk', [0.2, -0.1, 0.05]],
                              ['barsLabel', [2, -1, 0.5]], ['barsMargin', [2, -1, 0.5]],
                              ['barsNewCategory', [2, -1, 0.5], ['a', 'b', 'd']]]) {
    const gd = await plot(bars([2, -1, 0.5]), barLayout());
    const before = { traces: bars([2, -1, 0.5]), layout: barLayout() }, drawn = drawing(gd);
    const next = bars(x, y);
    // a label wider than plotly drew: into the right margin (80 px), or past the figure's edge
    if (name === 'barsMargin') next[0].text[0] = '+2.00000';
    if (name === 'barsLabel') next[0].text[0] = '+2.000000000000000000000000000';
    out[name] = moveBarsInPlace(gd, before, next, barLayout());
    if (name === 'barsMargin') {
      const r = gd.querySelector('.point text').getBoundingClientRect(), g = gd.getBoundingClientRect();
      const fl = gd._fullLayout;
      out.marginLabel = [r.right - g.left, fl.width, fl._size.l + fl._size.w];
    }
    if (!out[name]) out[name + 'Untouched'] = drawing(gd) === drawn;
  }
  return out;
}"""


def test_steps_only_plotly_can_draw_right_are_left_to_it(explorer, page):
    explorer.open()
    out = page.evaluate(REFUSALS)
    assert out["markers"] and out["heatZ"] and out["noteIn"] and out["lineIn"]  # drawn in place
    assert out["heatBar"] and out["heatBarCount"]
    assert len(out["barTicks"]) == 8 and out["barTicks"] == out["barOwnTicks"]  # 3 ticks became 8
    assert out["noteText"] == "NOTE"
    # refused: a marker plotly hid outside the axes (cliponaxis false) or turned toward its neighbour;
    # a heatmap whose bricks move, whose hover data or cell labels change, whose gaps plotly fills in,
    # whose colour range follows the data, or whose new colour range needs ticks plotly chooses or
    # wider labels; an annotation drawn outside the axes (plotly left it
    # blank) or moved out of them; a line moved out of the axes
    refused = ["clipOff", "angleref", "heatX", "heatCustom", "heatGaps", "heatText", "heatAuto",
               "heatBarAuto", "heatBarWider", "noteOff", "noteOut", "lineOut", "barsSign", "barsOut",
               "barsShrunk", "barsLabel", "barsNewCategory"]
    assert {k: out[k] for k in refused} == dict.fromkeys(refused, False)
    # bars moved in place when they fit; a refused move leaves plotly's drawing as it was
    assert out["barsIn"] and all(out[k + "Untouched"] for k in refused if k.startswith("bars"))
    right, width, plot_right = out["marginLabel"]  # a label may stand in the right margin, inside the figure
    assert out["barsMargin"] and plot_right < right <= width - 4
    page.problems.assert_none()


def _numbers(d):
    return [float(v) for v in re.findall(r"-?[\d.]+", d)]


# The tornado as drawn: per bar its path, its label's text and box (in the plot area's pixels), and the
# range; with `own`, plotly's own drawing of the same bars at the same range in a scratch element.
# Plotly's own drawing of the plot `gd`'s figure in a scratch element of its size, its x axis `xaxis`.
SCRATCH = """async (gd, xaxis) => {
  const div = document.createElement('div');
  div.style.cssText = `position:absolute;left:0;top:0;width:${gd.clientWidth}px;height:${gd.clientHeight}px`;
  document.body.appendChild(div);
  const layout = JSON.parse(JSON.stringify(gd.layout));
  layout.xaxis = { ...layout.xaxis, ...xaxis };
  if (xaxis.autorange) delete layout.xaxis.range;
  await Plotly.newPlot(div, JSON.parse(JSON.stringify(gd.data)), layout, { responsive: false });
  return div;
}"""

TORNADO = """async (own) => {
  let gd = document.getElementById('plot-sensitivity');
  const range = gd._fullLayout.xaxis.range.slice();
  if (own) gd = await window.__scratch(gd, { range, autorange: false });
  const s = gd._fullLayout._size, at = gd.getBoundingClientRect();
  const box = { left: at.left + s.l, top: at.top + s.t };
  const out = { range, x: Array.from(gd.data[0].x), hover: gd.calcdata[0].map((d) => [d.s, d.tx]), bars: [] };
  for (const p of gd.querySelectorAll('.barlayer .point')) {
    const r = p.querySelector('text').getBoundingClientRect();
    out.bars.push({ d: p.querySelector('path').getAttribute('d'), text: p.querySelector('text').textContent,
                    box: [r.left - box.left, r.top - box.top, r.right - box.left, r.bottom - box.top] });
  }
  out.width = s.w;
  // the category labels from top to bottom, with the middle of each in the page, and plotly's order
  out.ticks = [...gd.querySelectorAll('.yaxislayer-above .ytick text')].map((t) => {
    const r = t.getBoundingClientRect();
    return [t.textContent, (r.top + r.bottom) / 2 - box.top, r.right - box.left];
  }).sort((a, b) => a[1] - b[1]);
  out.categories = gd._fullLayout.yaxis._categories.slice();
  out.colors = [...gd.querySelectorAll('.barlayer .point path')].map((p) => getComputedStyle(p).fill);
  if (own) { Plotly.purge(gd); gd.remove(); }
  return out;
}"""


def test_the_tornado_moves_its_bars_in_place_where_plotly_draws_them(explorer, page):
    page.set_viewport_size({"width": 1920, "height": 1080})
    _open_plot(explorer, "lesson=which-knob", "sensitivity")
    read = "() => window.__tornado(false)"
    page.evaluate(f"() => {{ window.__scratch = {SCRATCH}; window.__tornado = {TORNADO}; }}")
    # (past v_p = 1.03 m/s, where β overtakes L, v_p and T_c and the bars change places: the next test)
    _step(explorer, "slider-process-pad_speed", 3)
    before, shown = _moved_in_place(explorer, "slider-process-pad_speed", "sensitivity", read)
    assert shown["x"] != before["x"] and shown["range"] == before["range"]
    # the hover records hold the values and labels drawn
    assert [h[0] for h in shown["hover"]] == shown["x"]
    assert [h[1] for h in shown["hover"]] == [b["text"] for b in shown["bars"]]
    own = page.evaluate("() => window.__tornado(true)")
    assert own["x"] == shown["x"] and len(own["bars"]) == len(shown["bars"]) > 3
    for mine, theirs in zip(shown["bars"], own["bars"]):
        assert mine["text"] == theirs["text"]
        assert _numbers(mine["d"]) == pytest.approx(_numbers(theirs["d"]), abs=0.02)
        assert mine["box"] == pytest.approx(theirs["box"], abs=1)  # plotly places text on whole pixels
    # at least one bar moved by more than a pixel, or the comparison shows nothing
    ends = [(_numbers(a["d"])[3], _numbers(b["d"])[3]) for a, b in zip(shown["bars"], before["bars"])]
    assert any(abs(a - b) > 1 for a, b in ends)
    # an autoscale afterwards fits the bars shown (plotly's extremes were from the older drawing)
    ranges = page.evaluate("""async () => {
      const gd = document.getElementById('plot-sensitivity');
      await Plotly.relayout(gd, { 'xaxis.autorange': true });
      await new Promise((r) => setTimeout(r, 300));
      const div = await window.__scratch(gd, { autorange: true });
      const out = [gd._fullLayout.xaxis.range.slice(), div._fullLayout.xaxis.range.slice()];
      Plotly.purge(div); div.remove();
      return out;
    }""")
    assert ranges[0] == pytest.approx(ranges[1], rel=1e-9)
    page.problems.assert_none()


def test_bars_that_change_places_are_moved_in_place_where_plotly_draws_them(explorer, page):
    # past v_p = 1.03 m/s the ripple's elasticity to β overtakes those to L, v_p and T_c: the bars
    # change places; they are moved in place, and plotly's own drawing of that chart (on the same range)
    # has the same bars, colours, value labels and category labels in the same places
    page.set_viewport_size({"width": 1920, "height": 1080})
    _open_plot(explorer, "lesson=which-knob", "sensitivity")
    page.evaluate(f"() => {{ window.__scratch = {SCRATCH}; window.__tornado = {TORNADO}; }}")
    page.evaluate("""() => { const gd = document.getElementById('plot-sensitivity'); window.__reacts = 0;
      gd.on('plotly_afterplot', () => { window.__reacts += 1; }); }""")
    before = page.evaluate("() => window.__tornado(false)")
    orders = {tuple(before["categories"])}
    for _ in range(4):
        _step(explorer, "slider-process-pad_speed", 1)
        orders.add(tuple(page.evaluate("() => window.__tornado(false)")["categories"]))
    shown = page.evaluate("() => window.__tornado(false)")
    assert len(orders) > 1 and page.evaluate("window.__reacts") == 0  # a new order, and plotly not called
    assert sorted(shown["categories"]) == sorted(before["categories"])
    assert [t[0] for t in shown["ticks"]] == shown["categories"]  # top to bottom, as the axis holds them
    assert [h[0] for h in shown["hover"]] == shown["x"]
    own = page.evaluate("() => window.__tornado(true)")
    assert own["categories"] == shown["categories"] and own["x"] == shown["x"]
    assert own["colors"] == shown["colors"]
    assert [t[0] for t in own["ticks"]] == [t[0] for t in shown["ticks"]]
    places = [np.array([t[1:] for t in chart["ticks"]]) for chart in (own, shown)]
    assert places[0] == pytest.approx(places[1], abs=1)
    for mine, theirs in zip(shown["bars"], own["bars"]):
        assert mine["text"] == theirs["text"]
        assert _numbers(mine["d"]) == pytest.approx(_numbers(theirs["d"]), abs=0.02)
        assert mine["box"] == pytest.approx(theirs["box"], abs=1)
    page.problems.assert_none()


# Mutations of the headline over slider steps: the methods table's rows (the same elements, their
# numbers) and every change of the start-torque note's `hidden` attribute.
WATCH_HEADLINE = """() => {
  window.__noteFlips = 0;
  window.__rows = [...document.querySelectorAll('#methods-table tbody tr')];
  new MutationObserver((records) => { window.__noteFlips += records.length; })
    .observe(document.getElementById('headline-start'), { attributes: true, attributeFilter: ['hidden'] });
}"""


def test_a_step_rewrites_the_headline_numbers_in_the_same_rows_and_leaves_the_note_shown(explorer, page):
    _open_plot(explorer, "lesson=patterned-wafer", "torque-time")
    assert page.locator("#headline-start").is_visible()  # the pattern's starting torques are quoted
    page.evaluate(WATCH_HEADLINE)
    before = page.locator("#methods-table tbody").inner_text()
    for d in (1, 1, -1):
        _step(explorer, "slider-process-pad_speed", d)
    out = page.evaluate("""() => {
      const rows = [...document.querySelectorAll('#methods-table tbody tr')];
      const tq = window.cmpExplorer.app.cache.data('torques');
      return { same: rows.length === 3 && rows.every((r, i) => r === window.__rows[i]),
               methods: rows.map((r) => r.dataset.method), exact: rows[0].cells[1].textContent,
               answer: tq.methods.exact.spindle_torque, flips: window.__noteFlips,
               note: document.getElementById('headline-start').textContent }; }""")
    assert out["same"] and out["methods"] == ["exact", "linear", "fast_pad"]
    assert page.locator("#methods-table tbody").inner_text() != before
    assert float(out["exact"]) == pytest.approx(out["answer"], rel=1e-4)  # 5 significant digits
    assert out["flips"] == 0 and "M_s =" in out["note"]  # shown throughout, with the new numbers
    page.evaluate("window.cmpExplorer.state.set('pattern.enabled', false)")  # no pattern: no note
    explorer.settle()
    assert page.locator("#headline-start").is_hidden()
    page.problems.assert_none()
