"""An axis given a new range in place (static/inplace_axis.js), in real headless Chromium.

A slider step that moves an axis range (the torque plot's y axes following the torques, the
conditioner path's held x axis following the pad speed) writes the tick labels, grid lines and zero
line where plotly puts them and draws every line on the axis again, without calling plotly; plotly's
own drawing of the same figure is then the same, label for label and line for line. The ticks are
plotly's auto ticks (checked against plotly over random ranges and plot sizes), and the axes
plotly would lay out otherwise are left to it.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.browser.test_speed import COUNT_PLOTLY, _check_runs, _open_plot, _step

# An axis drawing as plotly left it: per axis its range, tick labels, grid lines and zero line (with
# their positions), the plot area, the axis titles; per trace its line paths and its points in pixels.
# With `own`, the same read from plotly's own drawing of the figure as shown, in a scratch element.
AXES = """async ([id, own]) => {
  let gd = document.getElementById(id);
  if (own) {
    const { shownFigure } = await import('/static/exports.js');
    const fig = JSON.parse(JSON.stringify(shownFigure(gd)));
    const div = document.createElement('div');
    div.style.cssText = `position:absolute;left:0;top:0;width:${gd.clientWidth}px;`
      + `height:${gd.clientHeight}px`;
    document.body.appendChild(div);
    await Plotly.newPlot(div, fig.data, fig.layout, { responsive: false });
    gd = div;
  }
  const fl = gd._fullLayout, num = (t) => t && t.match(/-?[\\d.]+(e-?\\d+)?/g).map(Number);
  const out = { size: fl._size, axes: {}, traces: [] };
  for (const [name, ax] of Object.entries(fl)) {
    if (!/^[xy]axis\\d*$/.test(name)) continue;
    const id = ax._id;
    out.axes[name] = {
      range: ax.range.slice(),
      labels: [...gd.querySelectorAll(`g.${id}tick text`)]
        .map((t) => [t.textContent, num(t.getAttribute('transform'))])
        .sort((a, b) => a[1][0] - b[1][0] || a[1][1] - b[1][1]),
      grid: [...gd.querySelectorAll(`path.${id}grid`)].map((p) => num(p.getAttribute('transform')))
        .sort((a, b) => a[0] - b[0] || a[1] - b[1]),
      zero: [...gd.querySelectorAll(`path.${id}zl`)].map((p) => num(p.getAttribute('transform'))),
    };
  }
  out.titles = [...gd.querySelectorAll('.infolayer [class$="title"] text')]
    .map((t) => [t.textContent, t.getAttribute('x'), t.getAttribute('y'), t.getAttribute('transform')]);
  gd._fullData.forEach((fd, i) => {
    const xa = fl['xaxis' + fd.xaxis.slice(1)], ya = fl['yaxis' + fd.yaxis.slice(1)];
    const node = gd.calcdata[i][0].node3 && gd.calcdata[i][0].node3.node();
    const x = Array.from(fd.x || []), y = Array.from(fd.y || []);
    const paths = node ? [...node.querySelectorAll('.js-line')].map((p) => p.getAttribute('d')) : [];
    const gap = (v, u) => v === null || v === undefined || u === null || u === undefined;
    out.traces.push({ name: fd.name, axes: [fd.xaxis, fd.yaxis], paths,
      points: y.map((v, j) => (gap(v, x[j]) ? null : [xa.c2p(x[j]), ya.c2p(v)])) });
  });
  if (own) { Plotly.purge(gd); gd.remove(); }
  return out;
}"""


def _same_drawing(shown, own):
    assert own["size"] == shown["size"]  # the same plot area and margins
    assert own["titles"] == shown["titles"]
    for name, ax in shown["axes"].items():
        mine = own["axes"][name]
        assert mine["range"] == ax["range"]
        assert [t for t, _ in mine["labels"]] == [t for t, _ in ax["labels"]], name
        for (_, a), (_, b) in zip(mine["labels"], ax["labels"]):
            assert a == pytest.approx(b, abs=0.011), name
        assert np.array(mine["grid"]).shape == np.array(ax["grid"]).shape, name
        assert np.array(mine["grid"]) == pytest.approx(np.array(ax["grid"]), abs=0.011)
        assert np.array(mine["zero"]) == pytest.approx(np.array(ax["zero"]), abs=0.011)


def _ranges(page, plot):
    return page.evaluate("(id) => { const fl = document.getElementById(id)._fullLayout;"
                         " return Object.fromEntries(Object.entries(fl)"
                         ".filter(([k]) => /^[xy]axis\\d*$/.test(k))"
                         ".map(([k, a]) => [k, a.range.slice()])); }", plot)


@pytest.mark.parametrize("plot,axis", [("torque-time", "yaxis"), ("trajectory", "xaxis")])
def test_a_step_that_moves_an_axis_writes_it_where_plotly_draws_it(explorer, page, plot, axis):
    _open_plot(explorer, "lesson=conditioning", plot)
    gd = f"plot-{plot}"
    _step(explorer, "slider-process-pad_speed", 1)
    page.evaluate(COUNT_PLOTLY)
    first = _ranges(page, gd)
    seen = [first[axis]]
    for _ in range(40):  # faster pad steps until the axis range has moved twice
        _step(explorer, "slider-process-pad_speed", 3)
        now = _ranges(page, gd)[axis]
        if now != seen[-1]:
            seen.append(now)
        if len(seen) == 3:
            break
    assert len(seen) == 3, seen
    calls = {k: v for k, v in page.evaluate("window.__calls").items() if k.startswith(gd)}
    assert calls == {}, calls  # written in place: plotly was not called
    shown = page.evaluate(AXES, [gd, False])
    # the lines run through their values at the new scale, to the 0.01 px they are written with
    on = axis[0] + axis[5:]  # "yaxis2" -> "y2"
    drawn = [t for t in shown["traces"] if on in t["axes"] and any(t["paths"])]
    assert drawn
    for t in drawn:
        _check_runs(t["paths"], t["points"])
    labels = shown["axes"][axis]["labels"]
    assert len(labels) >= 3
    # plotly's own drawing of the figure as shown: the same labels at the same places, the same grid
    # lines and zero lines, plot area and titles
    _same_drawing(shown, page.evaluate(AXES, [gd, True]))
    page.problems.assert_none()


# autoTicks against plotly's own ticks: a linear axis drawn over random ranges (reversed ones too),
# magnitudes and plot sizes; per range whether the labels and values agree, and whether plotly
# used an exponent where autoTicks gives none.
RANDOM_TICKS = """async (n) => {
  const { autoTicks } = await import('/static/inplace_axis.js');
  const div = document.createElement('div');
  div.style.cssText = 'position:absolute;left:0;top:0;width:700px;height:500px';
  document.body.appendChild(div);
  let seed = 7;
  const rand = () => { seed = (seed * 16807) % 2147483647; return seed / 2147483647; };
  const out = { agree: 0, exponent: 0, bad: [] };
  for (let i = 0; i < n; i++) {
    const mag = 10 ** Math.floor(rand() * 9 - 4), lo = (rand() * 2 - 1) * mag * 20;
    const span = mag * (0.01 + rand() * 30), range = rand() < 0.15 ? [lo + span, lo] : [lo, lo + span];
    const w = 150 + Math.floor(rand() * 900), h = 100 + Math.floor(rand() * 700);
    await Plotly.react(div, [{ x: [0, 1], y: [0, 1] }], { width: w, height: h,
      margin: { l: 90, r: 30, t: 20, b: 40 },
      xaxis: { range, autorange: false }, yaxis: { range, autorange: false } });
    for (const name of ['xaxis', 'yaxis']) {
      const ax = div._fullLayout[name], mine = autoTicks(ax, ax.range);
      const theirs = ax._vals.map((t) => [t.x, t.text]);
      if (mine === null) {
        if (ax._tickexponent !== 0) out.exponent += 1; else out.bad.push([name, range, w, h, 'null', theirs]);
        continue;
      }
      const tol = span * 1e-9;
      const ok = mine.vals.length === theirs.length
        && mine.vals.every((t, k) => Math.abs(t.x - theirs[k][0]) <= tol && t.text === theirs[k][1]);
      if (ok) out.agree += 1;
      else out.bad.push([name, range, w, h, mine.vals.map((t) => [t.x, t.text]), theirs]);
    }
  }
  Plotly.purge(div); div.remove();
  return out;
}"""


def test_auto_ticks_are_plotlys_own_over_random_ranges_and_sizes(explorer, page):
    explorer.open()
    out = page.evaluate(RANDOM_TICKS, 300)
    assert out["bad"] == []
    assert out["agree"] >= 300 and out["exponent"] >= 50  # both kinds were met
    page.problems.assert_none()


# Small figures whose axis is given a new range, each a case the in-place path draws (true) or must
# leave to plotly (false, nothing written); for a drawn one, plotly's drawing of the new range.
REFUSALS = """async () => {
  const { moveAxesInPlace } = await import('/static/inplace_axis.js');
  const { drawInPlace } = await import('/static/inplace.js');
  const plot = async (data, layout) => {
    const gd = document.createElement('div');
    gd.style.cssText = 'position: fixed; left: 0; top: 0; width: 500px; height: 360px';
    document.body.appendChild(gd);
    await Plotly.newPlot(gd, data, { width: 500, height: 360, ...layout });
    return gd;
  };
  const read = (gd) => ({ size: JSON.stringify(gd._fullLayout._size),
    labels: [...gd.querySelectorAll('.ytick text, .xtick text')]
      .map((t) => [t.textContent, t.getAttribute('transform')]),
    grid: [...gd.querySelectorAll('.ygrid, .xgrid')].map((p) => p.getAttribute('transform')),
    zero: [...gd.querySelectorAll('.yzl, .xzl')].map((p) => p.getAttribute('transform')),
    line: gd.querySelector('.js-line').getAttribute('d') });
  const out = {};
  const line = { x: [0, 1, 2, 3], y: [1, 3, 2, 4], mode: 'lines' };
  const cases = [
    ['plain', {}, { yaxis: [0.5, 4.5] }],
    ['automargin', { yaxis: { automargin: true } }, { yaxis: [0.5, 4.5] }],
    ['zeroGone', { yaxis: { zeroline: true, range: [-1, 5] } }, { yaxis: [0.5, 4.5] }],
    ['manyTicks', {}, { yaxis: [1, 40] }],
    ['xHeld', {}, { xaxis: [-1, 4] }],
    ['fixedMarginWider', {}, { yaxis: [1, 1000] }],
    ['wider', { yaxis: { automargin: true } }, { yaxis: [1, 1000] }],
    ['zeroNeeded', { yaxis: { zeroline: true, range: [1, 5] } }, { yaxis: [-1, 5] }],
    ['tickformat', { yaxis: { tickformat: '.2f' } }, { yaxis: [0.5, 4.5] }],
    ['exponent', {}, { yaxis: [1, 50000] }],
    ['log', { yaxis: { type: 'log' } }, { yaxis: [-1, 1] }],
    ['ticks', { yaxis: { ticks: 'outside' } }, { yaxis: [0.5, 4.5] }],
    ['shape', { shapes: [{ type: 'line', xref: 'paper', x0: 0, x1: 1, yref: 'y', y0: 2, y1: 2 }] },
     { yaxis: [0.5, 4.5] }],
    ['xCrowded', { margin: { l: 300 }, xaxis: { range: [0, 3] } }, { xaxis: [1000.001, 1000.006] }],
  ];
  for (const [name, layout, ranges] of cases) {
    const gd = await plot([line], layout);
    const before = read(gd);
    const rs = Object.fromEntries(Object.entries(ranges).map(([k, v]) => [k, v]));
    out[name] = moveAxesInPlace(gd, rs, [], (idx) => drawInPlace(gd, idx, [line]));
    const after = read(gd);
    if (!out[name]) { out[name + 'Untouched'] = JSON.stringify(after) === JSON.stringify(before); continue; }
    const own = await plot([line], { ...layout, ...Object.fromEntries(Object.entries(ranges).map(([k, v]) =>
      [k, { ...(layout[k] || {}), range: v, autorange: false }])) });
    out[name + 'Own'] = [after, read(own)];
  }
  return out;
}"""


def test_axes_plotly_would_lay_out_otherwise_are_left_to_it(explorer, page):
    explorer.open()
    out = page.evaluate(REFUSALS)
    drawn = ["plain", "automargin", "zeroGone", "manyTicks", "xHeld", "fixedMarginWider"]
    assert {k: out[k] for k in drawn} == dict.fromkeys(drawn, True)
    for k in drawn:  # the same labels, grid and zero line as plotly's drawing of the new range
        mine, own = out[k + "Own"]
        assert mine["size"] == own["size"] and mine["labels"] == own["labels"], k
        assert mine["grid"] == own["grid"] and mine["zero"] == own["zero"], k
    # refused: a label widening into a margin that grows with it, a zero line to add, a tick format,
    # an exponent, a log axis, tick marks, a shape on the axis, x labels that would touch (plotly turns
    # them); each leaves the drawing as it was
    refused = ["wider", "zeroNeeded", "tickformat", "exponent", "log", "ticks", "shape", "xCrowded"]
    assert {k: out[k] for k in refused} == dict.fromkeys(refused, False)
    assert all(out[k + "Untouched"] for k in refused)
    page.problems.assert_none()
