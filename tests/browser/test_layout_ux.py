"""The explorer at a phone's, a laptop's and a projector's size: the narrow drawer layout, plots that keep
their legends and colorbars readable, invalid entries, and the ways around the page by keyboard.

Screenshots go to ``test-artifacts/``.
"""

from __future__ import annotations

from urllib.parse import parse_qs, urlparse

import pytest
from conftest import SIZES, ExplorerPage, PageProblems, no_sideways_overflow

PLOT_IDS = ["torque-time", "e-maps", "stribeck", "velocity-field", "trajectory", "factors", "coverage",
            "pattern"]


@pytest.fixture
def phone(browser, server_url):
    """An explorer in a touch phone's viewport (390 x 844)."""
    ctx = browser.new_context(viewport={"width": 390, "height": 844}, has_touch=True, is_mobile=True,
                              device_scale_factor=2)
    page = ctx.new_page()
    page.problems = PageProblems(page)
    yield ExplorerPage(page, server_url)
    ctx.close()


#: Where a plot's legend, its entries, the card header and the mode bar are (page pixels); null: no legend.
LEGEND_GEOMETRY = """id => {
  const gd = document.getElementById('plot-' + id);
  const rect = (e) => {
    const r = e.getBoundingClientRect();
    return { x: r.x, y: r.y, width: r.width, height: r.height };
  };
  const legend = gd.querySelector('.legend');
  if (!legend) return null;
  const bar = gd.querySelector('.modebar');
  return {
    plot: rect(gd), header: rect(gd.closest('.card').querySelector('header')), legend: rect(legend),
    bar: bar ? rect(bar) : { x: 1e9, y: 0, width: 0, height: 0 },
    entries: [...legend.querySelectorAll('.traces')].map(rect),
    drawn: gd._fullData.filter(t => t.showlegend && t.visible !== false && t.type !== 'heatmap').length,
  };
}"""


def box(page, selector):
    return page.locator(selector).first.bounding_box()


def test_phone_layout_puts_the_parameters_in_a_drawer_and_the_plots_full_width(phone, artifacts_dir):
    page = phone.page
    assert phone.open()["ok"]
    assert no_sideways_overflow(page)
    # the parameters are out of the way until asked for
    assert page.evaluate("getComputedStyle(document.getElementById('controls')).visibility") == "hidden"
    for pid in PLOT_IDS:
        page.locator(f"#card-{pid}").scroll_into_view_if_needed()
        b = box(page, f"#plot-{pid}")
        assert b["width"] >= 300 and b["x"] >= 0 and b["x"] + b["width"] <= 390, (pid, b)
    assert no_sideways_overflow(page)
    page.evaluate("document.getElementById('main').scrollTop = 0")
    page.screenshot(path=str(artifacts_dir / "phone-390x844.png"))
    page.click("#controls-toggle")
    page.wait_for_timeout(400)  # the drawer slides in
    assert page.get_attribute("#controls-toggle", "aria-expanded") == "true"
    slider = box(page, "#slider-process-pad_speed")
    assert slider["x"] >= 0 and slider["x"] + slider["width"] <= 390
    page.screenshot(path=str(artifacts_dir / "phone-drawer-390x844.png"))
    before = phone.state()["process"]["pad_speed"]
    cycle = phone.cycle()
    page.touchscreen.tap(slider["x"] + 0.8 * slider["width"], slider["y"] + slider["height"] / 2)
    assert phone.wait_updated(cycle)["ok"]
    after = phone.state()["process"]["pad_speed"]
    assert after > 2 * before  # 80 % of the slider range is far above the paper's 200 ft/min
    page.keyboard.press("Escape")
    assert page.get_attribute("#controls-toggle", "aria-expanded") == "false"
    assert no_sideways_overflow(page)
    page.problems.assert_none()  # among them plotly's 'Expected length, "-Infinity"' of a too-small plot


@pytest.mark.parametrize("size", list(SIZES))
def test_every_plot_keeps_its_legend_below_the_mode_bar_and_inside_the_card(explorer, page, size,
                                                                            artifacts_dir):
    w, h = SIZES[size]
    page.set_viewport_size({"width": w, "height": h})
    explorer.open()
    page.select_option("#preset-select", "heavily_patterned_wafer")
    assert explorer.settle()["ok"]
    for pid in PLOT_IDS:
        page.locator(f"#card-{pid}").scroll_into_view_if_needed()
        explorer.wait_until("id => document.getElementById('plot-' + id).querySelector('.main-svg')", pid)
        got = page.evaluate(LEGEND_GEOMETRY, pid)
        if got is None:  # no legend (the heatmaps)
            continue
        assert len(got["entries"]) == got["drawn"], (pid, got)
        plot, header, bar, lg = got["plot"], got["header"], got["bar"], got["legend"]
        for i, e in enumerate(got["entries"]):
            assert e["y"] >= plot["y"] - 1 and e["y"] >= header["y"] + header["height"] - 1, (pid, i, e, plot)
            assert e["x"] + e["width"] <= plot["x"] + plot["width"] + 1, (pid, i, e, plot)
        if lg["x"] + lg["width"] > bar["x"]:  # side by side: the legend starts below the mode bar
            assert lg["y"] >= bar["y"] + bar["height"] - 2, (pid, lg, bar)
    page.screenshot(path=str(artifacts_dir / f"pattern-preset-{size}.png"))
    page.problems.assert_none()


@pytest.mark.parametrize("size", list(SIZES))
def test_e_map_colorbars_clear_of_the_other_map(explorer, page, size):
    w, h = SIZES[size]
    page.set_viewport_size({"width": w, "height": h})
    explorer.open()
    page.locator("#card-e-maps").scroll_into_view_if_needed()
    explorer.wait_until("() => document.querySelectorAll('#plot-e-maps .colorbar').length === 2")
    bars = page.locator("#plot-e-maps .colorbar")
    first, second = bars.nth(0).bounding_box(), bars.nth(1).bounding_box()
    ticks = page.locator("#plot-e-maps .subplot.x2y2 .yaxislayer-above, #plot-e-maps .yaxislayer-above").all()
    # E_s's colorbar (ticks and title) ends before the E_r map begins, side by side or stacked
    er = page.evaluate("""() => { const gd = document.getElementById('plot-e-maps');
        const fl = gd._fullLayout, r = gd.getBoundingClientRect();
        return { x: r.x + fl.xaxis2._offset, y: r.y + fl.yaxis2._offset, h: fl.yaxis2._length }; }""")
    stacked = er["y"] > first["y"] + first["height"] - 1
    if not stacked:
        y2_labels = page.evaluate("""() => {
            const l = [...document.querySelectorAll('#plot-e-maps .y2tick text')]
              .map(t => t.getBoundingClientRect().x);
            return l.length ? Math.min(...l) : null; }""")
        assert y2_labels is not None and first["x"] + first["width"] <= y2_labels, (first, y2_labels)
    plot = box(page, "#plot-e-maps")
    assert second["x"] + second["width"] <= plot["x"] + plot["width"] + 1
    assert ticks
    page.problems.assert_none()


def test_mode_bar_has_distinct_png_and_svg_icons_and_no_share_button(explorer, page):
    explorer.open()
    bar = page.locator("#plot-stribeck .modebar")
    page.hover("#plot-stribeck")
    png = bar.locator("[data-title*='png' i]").first.locator("path").get_attribute("d")
    svg = bar.locator("[data-title='Download plot as SVG'] path").get_attribute("d")
    assert png and svg and png != svg
    assert page.locator(".modebar [data-title^='Share']").count() == 0
    page.problems.assert_none()


def test_invalid_pressure_dims_the_headline_names_the_typed_value_and_stays_out_of_the_url(explorer, page):
    explorer.open()
    ms = page.inner_text("#readout-spindle")
    page.fill("#ctl-process-pressure", "-2")
    page.press("#ctl-process-pressure", "Enter")
    assert not explorer.settle()["ok"]
    err = page.inner_text("#err-process-pressure")
    assert err.startswith("-2 psi") and "psi" in err and " Pa" not in err and "13789" not in err, err
    assert "outside the allowed range 0 to" in err
    for sel in ("#readout-spindle", "#methods-table tbody"):
        opacity = page.evaluate("s => getComputedStyle(document.querySelector(s)).opacity", sel)
        assert float(opacity) < 0.6, sel
    assert page.inner_text("#readout-spindle") == ms  # the last valid numbers, dimmed
    assert page.locator("#headline-note").is_visible()
    assert "stale" in page.get_attribute("#card-torque-time", "class")
    assert "process.pressure" not in parse_qs(urlparse(page.url).query)
    # an empty entry: the same
    page.fill("#ctl-process-pressure", "")
    page.press("#ctl-process-pressure", "Enter")
    assert page.inner_text("#err-process-pressure") == "Enter a number."
    assert "stale" in page.get_attribute("#headline", "class")
    assert "process.pressure" not in parse_qs(urlparse(page.url).query)
    # a valid value clears it all and is kept in the URL
    page.fill("#ctl-process-pressure", "4")
    page.press("#ctl-process-pressure", "Enter")
    assert explorer.settle()["ok"]
    assert "stale" not in page.get_attribute("#headline", "class")
    assert page.locator("#headline-note").is_hidden()
    pressure = float(parse_qs(urlparse(page.url).query)["process.pressure"][0])
    assert pressure == pytest.approx(4 * 6894.757, rel=1e-6)
    assert explorer.readout("spindle") == pytest.approx(6.155 * 4 / 3, rel=0.01)  # torque ∝ pressure


def test_sections_shortcuts_help_and_tab_stops(explorer, page, artifacts_dir):
    explorer.open()
    # skip link first in the tab order
    page.keyboard.press("Tab")
    assert page.evaluate("document.activeElement.classList.contains('skip-link')")
    page.keyboard.press("Enter")
    page.keyboard.press("?")
    assert page.locator("#help-popover").is_visible()
    assert "g" in page.inner_text("#help-popover") and "monitor" in page.inner_text("#help-popover")
    page.screenshot(path=str(artifacts_dir / "help-1366x768.png"))
    page.keyboard.press("Escape")
    assert page.locator("#help-popover").is_hidden()
    page.keyboard.press("g")
    page.keyboard.press("m")
    assert page.evaluate("document.activeElement.id") == "monitor-view"
    top = box(page, "#monitor-view")["y"]
    assert 0 <= top < 768
    page.click(".jump-links a[data-section='plots']")
    assert page.evaluate("document.activeElement.id") == "plots"
    page.click(".jump-links a[data-section='lessons']")
    assert page.locator("#lessons-menu").is_visible()
    page.keyboard.press("Escape")
    # the "i" of a parameter is a button that shows its description
    info = page.locator("[data-path='process.pressure'] .info")
    info.focus()
    page.keyboard.press("Enter")
    assert page.locator("#tip-process-pressure").is_visible()
    assert "Allowed:" in page.inner_text("#tip-process-pressure")
    # a plot card: its own controls and exports in the tab order, plotly's mode bar out of it
    stops = page.evaluate("""() => [...document.querySelectorAll('#card-stribeck *')]
        .filter(e => e.tabIndex >= 0 && !e.disabled && e.offsetParent !== null).length""")
    assert stops <= 4, stops
    assert page.evaluate("[...document.querySelectorAll('.modebar-btn')].every(b => b.tabIndex === -1)")
    # (the viewer's frame, where it is loaded: in software WebGL only once the page has rested)
    assert page.locator("#scene-frame").count() == 0 or page.get_attribute("#scene-frame", "title")
    page.problems.assert_none()


HEADLINE_GEOMETRY = """() => {
  const r = (s) => { const e = typeof s === 'string' ? document.querySelector(s) : s;
                     const b = e.getBoundingClientRect();
                     return [Math.round(b.x * 10) / 10, Math.round(b.y * 10) / 10,
                             Math.round(b.width * 10) / 10, Math.round(b.height * 10) / 10]; };
  const cells = [...document.querySelectorAll('#methods-table th, #methods-table td')];
  return { headline: r('#headline'), table: r('#methods-table'), plots: r('#plots'),
           readouts: [...document.querySelectorAll('#headline .readout')].map(r),
           clipped: cells.filter((c) => c.scrollWidth > c.clientWidth).map((c) => c.textContent),
           rows: [...document.querySelectorAll('#methods-table tr')].map((t) => r(t)[3]),
           text: document.querySelector('#methods-table tbody').textContent };
}"""


@pytest.mark.parametrize("size, query", [("laptop", ""), ("projector", ""),
                                         ("projector", "lesson=relative-velocity")])
def test_the_headline_holds_still_while_its_numbers_change_length(explorer, page, size, query):
    # numbers of another length (a drag through pressures and pad speeds) must not move the page: a
    # table row that wraps to two lines moves everything below it, and at the projector size it moved
    # the 3D view into sight and out again during a drag
    w, h = SIZES[size]
    page.set_viewport_size({"width": w, "height": h})
    explorer.open(query)
    first = page.evaluate(HEADLINE_GEOMETRY)
    assert first["clipped"] == [] and len(set(first["rows"][1:])) == 1, first
    seen = {first["text"]}
    # slider positions (as a drag leaves them) of the pressure and the pad speed, where they are shown
    moves = [(k, pos) for k in ("pressure", "pad_speed") for pos in ("min", "max", "mid")]
    for key, pos in moves:
        slider = f"#slider-process-{key}"
        if not page.locator(slider).is_visible():
            continue
        page.evaluate("""([s, pos]) => { const e = document.querySelector(s);
          e.value = pos === 'mid' ? String((Number(e.min) + Number(e.max)) / 2) : e[pos];
          e.dispatchEvent(new Event('input', { bubbles: true })); }""", [slider, pos])
        assert explorer.settle()["ok"], (key, pos)
        now = page.evaluate(HEADLINE_GEOMETRY)
        seen.add(now["text"])
        assert now["clipped"] == [], (key, pos, now)
        for part in ("headline", "table", "plots", "readouts", "rows"):
            assert now[part] == first[part], (key, pos, part, now[part], first[part])
    lengths = {len(t) for t in seen}
    assert len(lengths) >= 3, seen  # the numbers did change length
