"""The what-if studio in real headless Chromium: pinned snapshots overlaid on the plots and compared in
the headline, their URL round trip, the sweep card (drawing, clicking to set the sliders) and the
sensitivity card's tornado, checked against the model run in the test.
"""

from __future__ import annotations

import pytest
from conftest import ExplorerPage

from cmpmodel import Params, local_sensitivity, steady_torques

FT_MIN = 0.3048 / 60
LINE_PLOTS = ["torque-time", "stribeck", "factors", "pattern"]


def traces(page, plot_id: str) -> list[dict]:
    """Name, type and dash of each trace plotly drew in a plot."""
    return page.evaluate("id => (document.getElementById('plot-' + id)._fullData || []).map(t => ({"
                         "name: t.name, type: t.type, dash: t.line ? t.line.dash : null,"
                         " color: t.line ? t.line.color : null}))", plot_id)


def pin(explorer: ExplorerPage, page) -> None:
    page.click("#pin-button")


def set_number(explorer: ExplorerPage, page, path: str, shown: float) -> None:
    """Type a value (in the unit on screen) into a parameter's number box and wait for the update."""
    box = page.locator(f"#ctl-{path.replace('.', '-')}")
    box.fill(str(shown))
    box.press("Enter")
    explorer.settle()


def snapshot_traces(page, plot_id: str, name: str) -> list[dict]:
    return [t for t in traces(page, plot_id) if (t["name"] or "").startswith(f"{name}:")]


def wait_overlays(explorer, names, plots=LINE_PLOTS):
    """Bring each plot on screen (the snapshots are fetched for the plots shown) and wait for the overlays."""
    for pid in plots:
        explorer.page.locator(f"#card-{pid}").scroll_into_view_if_needed()
        explorer.wait_until("([names, id]) => names.every(n => (document.getElementById('plot-' + id)"
                            "._fullData || []).some(t => (t.name || '').startsWith(n + ':')))", [names, pid])
    explorer.wait_until("([names, plots]) => plots.every(id => names.every(n => "
                        "(document.getElementById('plot-' + id)._fullData || []).some(t => (t.name || '')"
                        ".startsWith(n + ':'))))", [names, plots])


def test_two_snapshots_are_overlaid_and_compared_in_the_headline(explorer, page, artifacts_dir):
    explorer.open()
    before = {pid: len(traces(page, pid)) for pid in LINE_PLOTS}
    pin(explorer, page)  # A: the paper example
    set_number(explorer, page, "process.pressure", 4.5)  # psi
    pin(explorer, page)  # B: 4.5 psi
    set_number(explorer, page, "process.pressure", 6.0)  # current: 6 psi
    wait_overlays(explorer, ["A", "B"])
    for pid in LINE_PLOTS:
        a, b = snapshot_traces(page, pid, "A"), snapshot_traces(page, pid, "B")
        assert a and len(a) == len(b), pid
        assert all(t["dash"] == "dash" for t in a + b), pid
        assert len({t["color"] for t in a}) == 1 and {t["color"] for t in a} != {t["color"] for t in b}, pid
        assert len(traces(page, pid)) == before[pid] + len(a) + len(b), pid
    # the E maps mark each snapshot's operating point on both maps
    wait_overlays(explorer, ["A", "B"], ["e-maps"])
    page.locator("#headline").scroll_into_view_if_needed()
    assert len(snapshot_traces(page, "e-maps", "A")) == 2
    # the headline: each number per snapshot with its difference from the current setting
    explorer.wait_until("() => document.querySelectorAll('#compare-table tbody tr[data-snapshot]')"
                        ".length === 2"
                        " && !document.querySelector('#compare-table').textContent.includes('…')")
    psi = 6894.757293168361
    current = steady_torques(Params.from_dict({"process": {"pressure": 6 * psi}}))
    for name, p in (("A", 3 * psi), ("B", 4.5 * psi)):
        t = steady_torques(Params.from_dict({"process": {"pressure": p}}))
        cell = page.locator(f"#compare-table tr[data-snapshot='{name}'] td[data-quantity='drive']")
        assert float(cell.get_attribute("data-si")) == pytest.approx(t.roller_torque, rel=1e-9)
        diff = cell.locator(".diff").inner_text()
        d = t.roller_torque - current.roller_torque
        assert diff.startswith("-") and f"{100 * d / current.roller_torque:.3g}" in diff, diff
    assert explorer.readout("drive") == pytest.approx(current.roller_torque, rel=1e-9)
    # (the numbers are rewritten in the table built when B was pinned: the current row follows the setting)
    now = page.locator("#compare-table tbody tr:not([data-snapshot]) td[data-quantity='drive']")
    assert float(now.get_attribute("data-si")) == pytest.approx(current.roller_torque, rel=1e-9)
    page.screenshot(path=str(artifacts_dir / "whatif-compare-1366x768.png"))
    # rename and remove
    name_box = page.locator(".compare-chip[data-snapshot='B'] input")
    name_box.fill("high p")
    name_box.press("Enter")
    assert "snap=high+p*process.pressure*" in page.evaluate("location.search")
    page.click(".compare-chip[data-snapshot='A'] button.remove")
    explorer.wait_until("() => !(document.getElementById('plot-stribeck')._fullData || [])"
                        ".some(t => (t.name || '').startsWith('A:'))")
    assert page.locator(".compare-chip").count() == 1
    page.problems.assert_none()


def test_snapshots_travel_in_the_url(explorer, page, context, server_url):
    explorer.open()
    set_number(explorer, page, "process.pad_speed", 300)  # ft/min
    pin(explorer, page)
    set_number(explorer, page, "process.pad_speed", 150)
    page.evaluate("window.cmpExplorer.state.set('tool.kind', 'rotary')")  # hides the pad speed
    explorer.settle()
    pin(explorer, page)
    page.evaluate("window.cmpExplorer.state.set('tool.kind', 'linear')")
    set_number(explorer, page, "process.pad_speed", 200)
    url = page.evaluate("location.href")
    assert url.count("snap=") == 2
    other = context.new_page()
    from conftest import PageProblems
    other.problems = PageProblems(other)
    second = ExplorerPage(other, server_url)
    other.goto(url)
    second.settle()
    wait_overlays(second, ["A", "B"], ["stribeck"])
    chips = other.locator(".compare-chip input")
    assert [chips.nth(i).input_value() for i in range(chips.count())] == ["A", "B"]
    snaps = other.evaluate("window.cmpExplorer.whatif.compare.save().snapshots")
    assert snaps[0]["params"]["process"]["pad_speed"] == pytest.approx(300 * FT_MIN, rel=1e-9)
    assert snaps[0]["params"]["tool"]["kind"] == "linear"
    assert snaps[1]["params"]["process"]["pad_speed"] == pytest.approx(150 * FT_MIN, rel=1e-9)
    assert snaps[1]["params"]["tool"]["kind"] == "rotary"
    assert second.state()["process"]["pad_speed"] == pytest.approx(200 * FT_MIN, rel=1e-9)
    assert other.evaluate("location.href") == url  # the page writes back the same address
    other.problems.assert_none()
    other.close()
    page.problems.assert_none()


def test_a_sweep_draws_and_a_click_moves_the_slider(explorer, page, artifacts_dir):
    explorer.open()
    card = page.locator("#card-sweep")
    card.scroll_into_view_if_needed()
    page.locator("#sweep-param-0").select_option("process.pad_speed")
    page.fill("#sweep-n-0", "40")
    page.click("#sweep-run")
    explorer.wait_until("() => window.cmpExplorer.whatif.sweep.last !== null")
    data = page.evaluate("window.cmpExplorer.whatif.sweep.result.data")
    assert data["shape"] == [40] and data["parameters"] == ["process.pad_speed"]
    spec_lo, spec_hi = data["columns"]["process.pad_speed"][0], data["columns"]["process.pad_speed"][-1]
    assert spec_lo < spec_hi
    got = traces(page, "sweep")
    assert [t["name"] for t in got[:2]] == ["spindle torque M_s", "roller torque M_r"]  # one line per output
    # the outputs are the model's at each point (the others held at the current setting)
    i = 17
    v = data["columns"]["process.pad_speed"][i]
    t = steady_torques(Params.from_dict({"process": {"pad_speed": v}}))
    assert data["columns"]["spindle_torque"][i] == pytest.approx(t.spindle_torque, rel=1e-9)
    # a click on a point of the first line sets the pad speed there
    x_shown = page.evaluate("i => document.getElementById('plot-sweep')._fullData[0].x[i]", i)
    where = page.evaluate("""i => { const gd = document.getElementById('plot-sweep');
      const fl = gd._fullLayout, tr = gd._fullData[0], r = gd.getBoundingClientRect();
      return {x: r.left + fl.xaxis._offset + fl.xaxis.l2p(tr.x[i]),
              y: r.top + fl.yaxis._offset + fl.yaxis.l2p(tr.y[i])}; }""", i)
    slider_before = page.input_value("#slider-process-pad_speed")
    page.mouse.click(where["x"], where["y"])
    explorer.settle()
    assert explorer.state()["process"]["pad_speed"] == pytest.approx(x_shown * FT_MIN, rel=1e-6)
    assert page.input_value("#slider-process-pad_speed") != slider_before
    assert float(page.input_value("#ctl-process-pad_speed")) == pytest.approx(x_shown, rel=1e-4)
    page.screenshot(path=str(artifacts_dir / "whatif-sweep-1366x768.png"))
    page.problems.assert_none()


def test_two_parameter_sweep_is_a_map_with_the_current_point(explorer, page):
    explorer.open()
    page.locator("#card-sweep").scroll_into_view_if_needed()
    page.locator("#sweep-param-0").select_option("process.pad_speed")
    page.locator("#sweep-param-1").select_option("process.carrier_speed")
    page.fill("#sweep-n-0", "20")
    page.fill("#sweep-n-1", "15")
    page.click("#sweep-run")
    explorer.wait_until("() => window.cmpExplorer.whatif.sweep.last !== null")
    kinds = [t["type"] for t in traces(page, "sweep")]
    assert kinds[0] == "heatmap" and "scatter" in kinds
    z = page.evaluate("document.getElementById('plot-sweep')._fullData[0].z")
    assert len(z) == 15 and len(z[0]) == 20  # rows along the second parameter
    # M_s grows with the carrier speed (Remark 2): up every column
    assert all(z[j + 1][0] > z[j][0] for j in range(14))
    page.locator("#sweep-style").select_option("contour")
    explorer.wait_until("() => document.getElementById('plot-sweep')._fullData[0].type === 'contour'")
    page.problems.assert_none()


def test_tornado_ranks_the_elasticities_at_the_current_point(explorer, page, artifacts_dir):
    explorer.open()
    page.locator("#card-sensitivity").scroll_into_view_if_needed()
    explorer.wait_until("() => document.getElementById('plot-sensitivity')._fullData")
    bars = page.evaluate("(() => { const t = document.getElementById('plot-sensitivity')._fullData[0];"
                         " return {x: [...t.x], y: [...t.y], hover: [...t.customdata]}; })()")
    sizes = [abs(v) for v in bars["x"]]
    # largest first; values equal to 1e-4 (what the differences resolve) are ties, in parameter order
    assert all(b <= a * (1 + 1e-4) for a, b in zip(sizes, sizes[1:])) and len(sizes) >= 4
    ref = local_sensitivity(Params(), ["spindle_torque"], None)
    top = max(range(len(ref.parameters)), key=lambda j: abs(ref.values[0, j]))
    assert ref.parameters[top] == "wafer.radius" and bars["y"][0] == "R"  # M_s ∝ R⁴ at the fast-pad limit
    assert bars["x"][0] == pytest.approx(ref.values[0, top], rel=1e-6)
    reasons = page.locator("#sens-reasons li").all_inner_texts()
    assert len(reasons) == len(bars["x"]) and reasons[0].startswith("R: 1 % more R")
    assert bars["hover"][0] in reasons[0]
    # it follows the sliders and the chosen output
    page.locator("#sens-output").select_option("roller_ripple")
    explorer.wait_until("() => document.getElementById('plot-sensitivity').dataset.output"
                        " === 'roller_ripple'")
    y = page.evaluate("[...document.getElementById('plot-sensitivity')._fullData[0].y]")
    assert "ω" not in y and "p" in y  # the carrier speed does not move the roller ripple
    page.screenshot(path=str(artifacts_dir / "whatif-tornado-1366x768.png"))
    page.problems.assert_none()


def test_sobol_indices_with_intervals(explorer, page):
    explorer.open()
    page.locator("#card-sensitivity").scroll_into_view_if_needed()
    page.locator("#sobol-box summary").click()
    page.locator("#sobol-samples").select_option("64")
    page.click("#sobol-run")
    explorer.wait_until("() => document.getElementById('plot-sobol').dataset.rendered", timeout=60_000)
    data = page.evaluate("document.getElementById('plot-sobol')._fullData.map(t => ({name: t.name,"
                         " y: [...t.y], x: [...t.x], err: t.error_x ? [...t.error_x.array] : []}))")
    assert [t["name"] for t in data] == ["first order S1", "total ST"]
    st = data[1]["x"]
    assert st == sorted(st, reverse=True) and all(e >= 0 for e in data[1]["err"]) and data[1]["err"][0] > 0
    assert data[0]["y"][0] in ("R", "ω", "p", "v_p") and len(data[0]["y"]) == 4
    page.problems.assert_none()
