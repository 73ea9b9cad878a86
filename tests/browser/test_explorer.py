"""The explorer in real headless Chromium: what a person meets when they open it.

Run alone with ``pytest tests/browser``; screenshots go to ``test-artifacts/``.
"""

from __future__ import annotations

import csv
import io
import math
import re
from urllib.parse import parse_qs, urlparse

import pytest
from conftest import ExplorerPage

PLOT_IDS = ["torque-time", "e-maps", "stribeck", "velocity-field", "trajectory", "factors", "coverage",
            "pattern"]
FT_MIN = 0.3048 / 60


def plot_traces(page, plot_id: str) -> int:
    """Number of traces plotly drew in a plot (0 if it never rendered)."""
    script = ("id => { const gd = document.getElementById('plot-' + id); return gd && gd._fullData"
              " && gd.querySelector('.main-svg') ? gd._fullData.length : 0 }")
    return page.evaluate(script, plot_id)


def test_page_loads_clean_and_every_plot_renders(explorer, page, artifacts_dir):
    favicon = []
    page.on("response", lambda r: favicon.append(r.status) if "favicon" in r.url else None)
    last = explorer.open()
    assert last["ok"], last
    assert set(last["plots"]) == set(PLOT_IDS)
    for pid in PLOT_IDS:
        assert plot_traces(page, pid) > 0, pid
        card = page.locator(f"#card-{pid}")
        assert card.locator(".plot-error").is_hidden()
        explain = card.locator(".explain").inner_text()
        sentences = len(re.findall(r"[.!?](?:\s+(?=[A-Z])|$)", explain.strip()))
        assert 2 <= sentences <= 3, (pid, sentences, explain)
    assert favicon and all(s == 200 for s in favicon)
    # PNG and SVG export through plotly's mode bar
    for pid in PLOT_IDS:
        bar = page.locator(f"#plot-{pid} .modebar")
        assert bar.locator("[data-title='Download plot as SVG']").count() == 1, pid
        assert bar.locator("[data-attr='zoom'], [data-title*='png']").count() >= 1, pid
    for name in ("spindle", "drive", "mu", "ratio"):
        assert math.isfinite(explorer.readout(name))
    # the paper example: 200 ft/min, 20 rpm, 3 psi -> M_s about 6.2 N·m, M_r about 51 N·m
    assert explorer.readout("spindle") == pytest.approx(6.15, rel=0.01)
    assert explorer.readout("drive") == pytest.approx(51.3, rel=0.01)
    page.screenshot(path=str(artifacts_dir / "explorer-1366x768.png"))
    page.problems.assert_none()


def test_layout_at_projector_resolution(explorer, page, artifacts_dir):
    page.set_viewport_size({"width": 1920, "height": 1080})
    explorer.open()
    size = page.evaluate("({w: document.documentElement.scrollWidth, vw: innerWidth,"
                         " font: parseFloat(getComputedStyle(document.documentElement).fontSize)})")
    assert size["w"] <= size["vw"]  # nothing sticks out sideways
    assert size["font"] >= 16  # larger type for a projector
    for pid in PLOT_IDS:
        box = page.locator(f"#plot-{pid}").bounding_box()
        assert box["width"] >= 450 and box["height"] >= 300, (pid, box)
    page.screenshot(path=str(artifacts_dir / "explorer-1920x1080.png"))
    page.problems.assert_none()


def test_pad_speed_slider_moves_the_spindle_torque_the_way_physics_says(explorer, page):
    explorer.open()
    ms0, mr0 = explorer.readout("spindle"), explorer.readout("drive")
    slider = page.locator("#slider-process-pad_speed")
    slider.focus()
    for _ in range(40):  # keyboard: 40 steps right = +60 ft/min
        page.keyboard.press("ArrowRight")
    assert explorer.settle()["ok"]
    vp = explorer.state()["process"]["pad_speed"]
    assert vp == pytest.approx((200 + 40 * 1.5) * FT_MIN, rel=0.02)
    ms1, mr1 = explorer.readout("spindle"), explorer.readout("drive")
    # fast-pad regime: M_s ~ p pi R^4 omega (c0 / (4 v_p) + c1 / 2) falls as the pad speeds up (eq. 10)
    assert ms1 < ms0
    expected = (0.35 / (4 * vp) + 0.0025) / (0.35 / (4 * 1.016) + 0.0025)
    assert ms1 / ms0 == pytest.approx(expected, rel=0.03)
    assert abs(mr1 / mr0 - 1) < 0.05  # the roller torque barely moves (eq. 14)
    # the number box follows the slider, in ft/min
    shown = float(page.input_value("#ctl-process-pad_speed"))
    assert shown == pytest.approx(vp / FT_MIN, rel=1e-3)
    page.problems.assert_none()


def test_units_switch_changes_what_is_shown_not_the_physics(explorer, page):
    explorer.open()
    before = explorer.state()
    torque_text = page.inner_text("#readout-spindle")
    assert float(page.input_value("#ctl-process-pad_speed")) == pytest.approx(200)
    assert page.inner_text("[data-path='process.pad_speed'] .unit") == "ft/min"
    assert float(page.input_value("#ctl-process-pressure")) == pytest.approx(3)
    page.check("#units-si")
    explorer.wait_until("document.querySelector(\"[data-path='process.pad_speed'] .unit\").textContent"
                        " === 'm/s'")
    assert float(page.input_value("#ctl-process-pad_speed")) == pytest.approx(1.016)
    assert float(page.input_value("#ctl-process-carrier_speed")) == pytest.approx(20 * math.pi / 30, rel=1e-4)
    assert float(page.input_value("#ctl-process-pressure")) == pytest.approx(20684, rel=1e-4)
    assert explorer.state() == before  # the physics did not change
    assert page.inner_text("#readout-spindle") == torque_text
    xtitle = page.evaluate("document.getElementById('plot-stribeck').layout.xaxis.title.text")
    assert "m/s" in xtitle
    assert parse_qs(urlparse(page.url).query)["units"] == ["si"]
    page.problems.assert_none()


def test_url_round_trip_restores_the_state(explorer, page, context):
    explorer.open()
    slider = page.locator("#slider-process-carrier_speed")
    slider.focus()
    for _ in range(10):
        page.keyboard.press("ArrowRight")
    page.click("details[data-group=friction] > summary")
    page.fill("#ctl-friction-mu_c", "0.3")
    page.press("#ctl-friction-mu_c", "Enter")
    page.check("#units-si")
    explorer.wait_until("new URLSearchParams(location.search).get('friction.mu_c') === '0.3'")
    explorer.settle()
    state, url = explorer.state(), page.url
    readout = explorer.readout("spindle")
    q = parse_qs(urlparse(url).query)
    assert "process.carrier_speed" in q and q["units"] == ["si"]
    other = context.new_page()
    try:
        other.goto(url)
        ExplorerPage(other, explorer.url).wait_until("Boolean(window.cmpExplorer && window.cmpExplorer.last)")
        restored = other.evaluate("JSON.parse(JSON.stringify(window.cmpExplorer.state.params))")
        assert restored["friction"]["mu_c"] == 0.3
        for g, values in state.items():
            for k, v in values.items():
                assert restored[g][k] == pytest.approx(v, rel=1e-11) if isinstance(v, float) else \
                    restored[g][k] == v, f"{g}.{k}"
        assert float(other.get_attribute("#readout-spindle", "data-si")) == pytest.approx(readout, rel=1e-9)
        assert other.is_checked("#units-si")
        assert float(other.input_value("#ctl-friction-mu_c")) == 0.3
    finally:
        other.close()
    page.problems.assert_none()


def test_a_preset_loads(explorer, page):
    explorer.open()
    page.select_option("#preset-select", "pad_slower_than_wafer_edge")
    assert explorer.settle()["ok"]
    st = explorer.state()["process"]
    assert st["pad_speed"] == pytest.approx(50 * FT_MIN) and st["carrier_speed"] == pytest.approx(4 * math.pi)
    assert float(page.input_value("#ctl-process-carrier_speed")) == pytest.approx(120)
    # the pad is slower than the wafer edge: the velocity-field plot marks the stick point (plots below
    # the fold are brought up to date when they scroll into view)
    page.locator("#card-velocity-field").scroll_into_view_if_needed()
    explorer.wait_until("() => document.getElementById('plot-velocity-field').data"
                        ".some(t => t.name && t.name.includes('stick point'))", timeout=10_000)
    assert "process.pad_speed" in parse_qs(urlparse(page.url).query)
    page.click("#reset-button")
    explorer.settle()
    assert explorer.state()["process"]["pad_speed"] == pytest.approx(1.016)
    assert page.input_value("#preset-select") == "paper_example"
    page.problems.assert_none()


def test_csv_download_has_the_expected_columns(explorer, page, artifacts_dir):
    # in SI (the page's engineering units give the columns in ft/min and rpm: tests/browser/test_classroom.py)
    explorer.open("units=si")
    with page.expect_download() as info:
        page.click("#card-stribeck [data-export=csv]")
    dl = info.value
    assert dl.suggested_filename == "stribeck.csv"
    path = artifacts_dir / "stribeck.csv"
    dl.save_as(str(path))
    rows = list(csv.reader(io.StringIO(path.read_text())))
    assert rows[0] == ["speed [m/s]", "g [1]", "h [1]", "linear [1]"]
    assert len(rows) > 100 and all(len(r) == 4 for r in rows)
    with page.expect_download() as info:
        page.click("#card-e-maps [data-export=csv]")
    rows = list(csv.reader(io.StringIO(open(info.value.path()).read())))
    assert rows[0] == ["pad_speed [m/s]", "carrier_speed [rad/s]", "E_s [m^3]", "E_r [m^2]"]
    assert len(rows) == 100 * 100 + 1
    with page.expect_download() as info:
        page.click("#card-factors [data-export=json]")
    assert info.value.suggested_filename == "factors.json"
    page.problems.assert_none()


def test_bad_value_is_reported_next_to_its_control(explorer, page):
    explorer.open()
    page.fill("#ctl-process-pad_speed", "5000")  # above 20 m/s = 3937 ft/min
    page.press("#ctl-process-pad_speed", "Enter")
    assert not explorer.settle()["ok"]
    err = page.locator("#err-process-pad_speed")
    assert err.is_visible()
    text = err.inner_text()
    assert "outside the allowed range" in text and "3937 ft/min" in text
    assert page.locator("#global-error").is_hidden()
    page.fill("#ctl-process-pad_speed", "300")
    page.press("#ctl-process-pad_speed", "Enter")
    assert explorer.settle()["ok"]
    assert err.is_hidden()


def test_busy_indicator_and_stale_requests_cancelled(explorer, page):
    explorer.open()
    held = []

    def hold_first(route):  # the first request of the step hangs; later ones go through
        if held:
            route.continue_()
        else:
            held.append(route)

    # a step's model requests travel together (POST /api/batch)
    page.route("**/api/batch", hold_first)
    aborted = []
    page.on("requestfailed", lambda r: aborted.append(r.url) if "/api/batch" in r.url else None)
    page.locator("#slider-process-pressure").focus()
    page.keyboard.press("ArrowRight")
    # a request slower than 200 ms shows the busy indicator
    explorer.wait_until("() => !document.getElementById('busy').hidden", timeout=5000)
    assert len(held) == 1
    page.keyboard.press("ArrowRight")  # a newer setting: the held request is now stale and cancelled
    for _ in range(100):
        if aborted:
            break
        page.wait_for_timeout(50)
    assert aborted, "the stale request was not cancelled"
    assert explorer.settle()["ok"]
    assert page.locator("#busy").is_hidden()
    page.unroute("**/api/batch")


def test_tool_kind_switch_shows_the_right_controls_and_drive_torque(explorer, page):
    explorer.open()
    assert page.locator("[data-path='tool.platen_speed']").is_hidden()
    page.click("details[data-group=tool] > summary")
    page.select_option("#ctl-tool-kind", "rotary")
    assert explorer.settle()["ok"]
    # controls that a rotary tool does not have are hidden, its own appear (registry "tools")
    assert page.locator("[data-path='process.pad_speed']").is_hidden()
    assert page.locator("[data-path='tool.belt_length']").is_hidden()
    assert page.locator("[data-path='tool.platen_speed']").is_visible()
    assert "Platen torque" in page.inner_text("#readout-drive-label")
    t = page.evaluate("fetch('/api/torques', {method: 'POST', headers: {'Content-Type': 'application/json'},"
                      " body: JSON.stringify(window.cmpExplorer.state.params)}).then(r => r.json())")
    assert explorer.readout("drive") == pytest.approx(t["methods"]["exact"]["platen_torque"], rel=1e-12)
    # the belt time series is not defined for this tool: the plot says so instead of failing
    note = page.evaluate("document.getElementById('plot-torque-time').layout.annotations.map(a => a.text)")
    assert any("linear belt" in n for n in note)
    assert page.locator("#global-error").is_hidden()
    page.problems.assert_none()
