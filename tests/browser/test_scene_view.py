"""The embedded 3D view in real headless Chromium (software WebGL here: short tests, one page at a time).

What is checked: the view renders a frame that is not blank (screenshot pixel statistics), the server
holds the expected scene nodes for the tab, a slider recolours and moves the right nodes, two tabs stay
independent, the scene comes back after its websocket drops, and the scrub bar, the torque plot's
time cursor and the server's clock move together. Screenshots go to ``test-artifacts/``.
"""

from __future__ import annotations

import io
import json
import math
import time
import urllib.request

import numpy as np
import pytest
from conftest import ExplorerPage, PageProblems

Image = pytest.importorskip("PIL.Image")

EXPECTED = ["/pad/belt", "/pad/grooves", "/pad/rollers/front", "/pad/rollers/rear", "/pad/trajectory",
            "/pad/bands", "/platen", "/wafer", "/wafer/face", "/wafer/arrows", "/wafer/stick_point",
            "/carrier", "/conditioner/disk", "/conditioner/arm", "/legend"]


def until(page, expression: str, arg=None, timeout: float = 30_000):
    """Poll a JS expression until truthy (no page.wait_for_function: the page's CSP forbids eval)."""
    deadline = time.monotonic() + timeout / 1000
    while True:
        value = page.evaluate(expression, arg)
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout:g} ms waiting for {expression}")
        page.wait_for_timeout(50)


def assert_clean(page) -> None:
    """No console errors or failed requests, except the one Playwright causes itself: a screenshot
    evaluates a string in every frame, which the viewer's Content-Security-Policy (no 'unsafe-eval')
    refuses and reports as an uncaught error of the viewer frame."""
    page.problems.console = [m for m in page.problems.console if not (
        "Evaluating a string as JavaScript violates" in m and "wasm-unsafe-eval" in m)]
    page.problems.assert_none()


def api(url: str, path: str, method: str = "GET"):
    req = urllib.request.Request(url + path, method=method)
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.load(r)


def open_scene(page, url: str, query: str = "") -> str:
    """Open the explorer, bring the 3D view into sight, wait until its viewer is connected; its tab id."""
    ExplorerPage(page, url).open(query)
    until(page, "Boolean(window.cmpExplorer && window.cmpExplorer.scene)")
    page.locator("#scene-3d").scroll_into_view_if_needed()
    tab = page.evaluate("window.cmpExplorer.scene.tab")
    deadline = time.monotonic() + 60
    while not api(url, f"/api/scene/{tab}")["connected"]:
        assert time.monotonic() < deadline, "the 3D viewer did not connect"
        time.sleep(0.2)
    until(page, "!window.cmpExplorer.scene.starting")  # (a drag would stop a viewer still starting)
    # (viser's notice about software WebGL stays in a corner: Playwright's frame locators evaluate
    # strings, which the viewer's Content-Security-Policy refuses, so the test leaves the frame alone)
    return tab


def frame_pixels(page) -> np.ndarray:
    # a clip of the page: an element screenshot waits for the element to hold still, and the page
    # around it keeps animating
    png = page.screenshot(clip=page.locator("#scene-frame").bounding_box())
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def not_blank(img: np.ndarray) -> dict:
    """Pixel statistics of a rendered frame."""
    flat = img.reshape(-1, 3)
    background = np.all(flat > 245, axis=1)
    r, g, b = flat[:, 0], flat[:, 1], flat[:, 2]
    orange = (r > 180) & (r - b > 90) & (g > b) & (r - g > 30)
    return {"drawn": float(1 - background.mean()), "colours": int(len(np.unique(flat // 8, axis=0))),
            "spread": float(flat.std()), "orange": float(orange.mean())}


def rendered(page, timeout: float = 20.0) -> tuple[np.ndarray, dict]:
    """The view once it shows a drawn frame (software WebGL draws a few frames per second here)."""
    deadline = time.monotonic() + timeout
    while True:
        img = frame_pixels(page)
        stats = not_blank(img)
        if stats["drawn"] > 0.15 and stats["colours"] > 150 or time.monotonic() > deadline:
            return img, stats
        page.wait_for_timeout(500)


def test_the_3d_view_renders_the_machine_and_the_server_holds_its_nodes(page, server_url, artifacts_dir):
    tab = open_scene(page, server_url)
    page.wait_for_timeout(1500)
    img, stats = rendered(page)
    Image.fromarray(img.astype(np.uint8)).save(artifacts_dir / "scene-3d.png")
    card = page.locator("#scene-3d").bounding_box()
    page.screenshot(path=str(artifacts_dir / "scene-3d-card.png"), clip=card)
    assert stats["drawn"] > 0.15, stats  # the machine fills a good part of the view
    assert stats["colours"] > 150 and stats["spread"] > 25, stats  # shaded, not a flat fill
    assert stats["orange"] > 0.002, stats  # conditioned bands on the belt
    nodes = api(server_url, f"/api/scene/{tab}/nodes")["nodes"]
    assert set(EXPECTED) <= set(nodes)
    assert nodes["/pad/belt"]["visible"] and not nodes["/platen"]["visible"]
    state = api(server_url, f"/api/scene/{tab}")
    # animating: every update with a GPU; in software WebGL (as here) the viewer's 10 frames a second,
    # or 4 where even so the page's own frames come slowly
    assert state["playing"], state
    if state["update_rate"] is None:
        assert not page.evaluate("window.cmpExplorer.scene.software")
        assert state["frame_rate"] >= 20, state
    else:
        assert page.evaluate("window.cmpExplorer.scene.software") and state["update_rate"] in (4, 10), state
        assert state["frame_rate"] >= 0.5 * state["update_rate"], state
    assert_clean(page)


def test_a_slider_recolours_the_wafer_and_the_tool_switch_shows_the_platen(page, server_url, artifacts_dir):
    tab = open_scene(page, server_url)
    page.click("#scene-play")  # hold the clock: compare still frames
    until(page, "el => !window.cmpExplorer.scene.clock.playing", None)
    before = api(server_url, f"/api/scene/{tab}/nodes")["nodes"]
    page.wait_for_timeout(800)
    img0 = frame_pixels(page)
    slider = page.locator("#slider-process-carrier_speed")
    slider.focus()
    page.keyboard.press("End")  # 120 rpm: the pad (200 ft/min) is slower than the wafer edge
    deadline = time.monotonic() + 10
    while True:
        after = api(server_url, f"/api/scene/{tab}/nodes")["nodes"]
        if after["/wafer/face"]["data_digest"] != before["/wafer/face"]["data_digest"]:
            break
        assert time.monotonic() < deadline, "the wafer face was not recoloured"
        time.sleep(0.05)
    assert after["/wafer/stick_point"]["visible"] and not before["/wafer/stick_point"]["visible"]
    omega = page.evaluate("window.cmpExplorer.state.params.process.carrier_speed")
    assert omega == pytest.approx(4 * math.pi)
    assert after["/wafer/stick_point"]["position"][1] == pytest.approx(-(200 * 0.3048 / 60) / omega, rel=1e-6)
    assert after["/pad/belt"]["vertices_digest"] == before["/pad/belt"]["vertices_digest"]
    # the change is on screen, not only on the server (software WebGL may take a few frames to show it)
    deadline = time.monotonic() + 10
    while True:
        page.wait_for_timeout(400)
        img1 = frame_pixels(page)
        if np.abs(img1 - img0).mean() > 0.3 or time.monotonic() > deadline:
            break
    assert np.abs(img1 - img0).mean() > 0.3
    Image.fromarray(img1.astype(np.uint8)).save(artifacts_dir / "scene-3d-stick-point.png")
    # the tool-kind switch: a round platen instead of the belt, without rebuilding the scene
    connects = api(server_url, f"/api/scene/{tab}")["connects"]
    page.click("details[data-group=tool] > summary")
    page.select_option("#ctl-tool-kind", "rotary")
    deadline = time.monotonic() + 10
    while not api(server_url, f"/api/scene/{tab}/nodes")["nodes"]["/platen"]["visible"]:
        assert time.monotonic() < deadline, "the platen did not appear"
        time.sleep(0.05)
    rotary = api(server_url, f"/api/scene/{tab}/nodes")["nodes"]
    assert not rotary["/pad/belt"]["visible"] and not rotary["/conditioner"]["visible"]
    assert api(server_url, f"/api/scene/{tab}")["connects"] == connects
    page.wait_for_timeout(1000)
    Image.fromarray(frame_pixels(page).astype(np.uint8)).save(artifacts_dir / "scene-3d-rotary.png")
    assert_clean(page)


def test_two_tabs_stay_independent(context, server_url):
    first, second = context.new_page(), context.new_page()
    first.problems, second.problems = PageProblems(first), PageProblems(second)
    try:
        tab1 = open_scene(first, server_url)
        tab2 = open_scene(second, server_url, "process.carrier_speed=12")
        assert tab1 != tab2
        n1 = api(server_url, f"/api/scene/{tab1}/nodes")["nodes"]
        n2 = api(server_url, f"/api/scene/{tab2}/nodes")["nodes"]
        assert n2["/wafer/stick_point"]["visible"] and not n1["/wafer/stick_point"]["visible"]
        assert n1["/wafer/face"]["data_digest"] != n2["/wafer/face"]["data_digest"]
        # a change in the first tab leaves the second alone
        first.bring_to_front()
        first.click("details[data-group=tool] > summary")
        first.select_option("#ctl-tool-kind", "orbital")
        deadline = time.monotonic() + 10
        while not api(server_url, f"/api/scene/{tab1}/nodes")["nodes"]["/orbital_pad"]["visible"]:
            assert time.monotonic() < deadline
            time.sleep(0.05)
        later = api(server_url, f"/api/scene/{tab2}/nodes")["nodes"]
        assert not later["/orbital_pad"]["visible"] and later["/pad/belt"]["visible"]
        assert later["/wafer/face"]["data_digest"] == n2["/wafer/face"]["data_digest"]
        s1, s2 = api(server_url, f"/api/scene/{tab1}"), api(server_url, f"/api/scene/{tab2}")
        assert s1["client_id"] != s2["client_id"]
        assert s1["tool_kind"] == "orbital" and s2["tool_kind"] == "linear"
        assert_clean(first)
        assert_clean(second)
    finally:
        first.close()
        second.close()


def test_the_scene_comes_back_after_the_websocket_drops(page, server_url, artifacts_dir):
    tab = open_scene(page, server_url, "process.carrier_speed=10")
    before = api(server_url, f"/api/scene/{tab}")
    assert before["connects"] == 1
    assert api(server_url, f"/api/scene/{tab}/connection", method="DELETE")["closed"] == 1
    deadline = time.monotonic() + 30
    while True:  # the viewer reconnects by itself and the scene is built again with the tab's settings
        s = api(server_url, f"/api/scene/{tab}")
        if s["connected"] and s["connects"] == 2:
            break
        assert time.monotonic() < deadline, s
        time.sleep(0.1)
    nodes = api(server_url, f"/api/scene/{tab}/nodes")["nodes"]
    assert set(EXPECTED) <= set(nodes) and nodes["/wafer/stick_point"]["visible"]  # 10 rad/s kept
    page.wait_for_timeout(1500)
    img, stats = rendered(page)
    Image.fromarray(img.astype(np.uint8)).save(artifacts_dir / "scene-3d-reconnected.png")
    assert stats["drawn"] > 0.15 and stats["colours"] > 150, stats
    page.problems.console = [m for m in page.problems.console if "WebSocket" not in m]  # the drop itself
    assert_clean(page)


def test_scrub_bar_torque_cursor_and_scene_clock_move_together(page, server_url):
    tab = open_scene(page, server_url)
    until(page, "() => { const gd = document.getElementById('plot-torque-time');"
                " return gd && gd.data && gd.data.length > 0 && window.cmpExplorer.scene.clock.tEnd > 0; }")
    t_end = page.evaluate("window.cmpExplorer.scene.clock.tEnd")
    page.click("#scene-play")  # pause, so positions can be compared
    # the scrub bar sets the scene time on the server and moves the cursor on the torque plot
    page.evaluate("v => { const s = document.getElementById('scene-scrub'); s.value = v;"
                  " s.dispatchEvent(new Event('input', { bubbles: true })); }", "250")
    t_scrub = 0.25 * t_end
    deadline = time.monotonic() + 10
    while abs(api(server_url, f"/api/scene/{tab}")["t"] - t_scrub) > 1e-6 * t_end:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    cursor = until(page, "() => { const s = (document.getElementById('plot-torque-time').layout.shapes || [])"
                         ".find(s => s.name === 'scene-time'); return s ? s.x0 : null; }")
    assert cursor == pytest.approx(t_scrub, rel=1e-9)
    # a click on the torque plot moves the scene and the scrub bar there
    page.locator("#card-torque-time").scroll_into_view_if_needed()
    target = page.evaluate("""() => {
        const gd = document.getElementById('plot-torque-time');
        const tr = gd._fullData.findIndex(t => t.visible !== false && t.x && t.x.length > 50);
        const x = gd.data[tr].x, y = gd.data[tr].y, i = Math.floor(0.6 * x.length);
        const axis = (id, letter) => gd._fullLayout[letter + 'axis' + id.slice(1)];
        const xa = axis(gd._fullData[tr].xaxis, 'x'), ya = axis(gd._fullData[tr].yaxis, 'y');
        const box = gd.getBoundingClientRect();
        return {t: x[i], px: box.left + xa._offset + xa.l2p(x[i]), py: box.top + ya._offset + ya.l2p(y[i])};
    }""")
    page.mouse.click(target["px"], target["py"])
    deadline = time.monotonic() + 10
    while True:
        t_server = api(server_url, f"/api/scene/{tab}")["t"]
        if abs(t_server - target["t"]) < 0.02 * t_end:
            break
        assert time.monotonic() < deadline, (t_server, target)
        time.sleep(0.05)
    scrub = float(page.input_value("#scene-scrub")) / 1000 * t_end
    assert scrub == pytest.approx(t_server, abs=2e-3 * t_end)
    # slow motion: playing at x 0.05, the scene clock advances 0.05 s per second
    page.locator("#scene-3d").scroll_into_view_if_needed()
    page.select_option("#scene-slow", "0.05")
    page.click("#scene-play")
    until(page, "() => window.cmpExplorer.scene.clock.playing")
    page.wait_for_timeout(300)
    s0, w0 = api(server_url, f"/api/scene/{tab}"), time.monotonic()
    time.sleep(2.0)
    s1, w1 = api(server_url, f"/api/scene/{tab}"), time.monotonic()
    assert s1["slow_motion"] == 0.05 and s1["playing"]
    assert (s1["t"] - s0["t"]) / (w1 - w0) == pytest.approx(0.05, rel=0.1)
    assert_clean(page)


# `n` steps of the pad-speed slider, an input every 20 ms; the setting reached and, after each step,
# whether the viewer is hidden and the paused note shown.
DRAG = """async (n) => {
  const slider = document.getElementById('slider-process-pad_speed');
  const seen = [];
  for (let i = 0; i < n; i++) {  // an input every 20 ms
    slider.value = String(Number(slider.value) + 1);
    slider.dispatchEvent(new Event('input', { bubbles: true }));
    await new Promise((r) => setTimeout(r, 20));
    const frame = document.getElementById('scene-frame');  // (null: not loaded)
    seen.push([frame ? frame.style.visibility : null, document.getElementById('scene-paused-note').hidden]);
  }
  return { pad: window.cmpExplorer.state.params.process.pad_speed, seen };
}"""


def test_a_drag_reshapes_the_scene_a_few_times_a_second_and_ends_on_its_last_setting(page, server_url):
    # each re-shape is new geometry and a new wafer image for the viewer's GPU: during a drag of twenty
    # settings a second the scene gets the first one at once and then the newest every 400 ms (a request
    # in flight delays the next one further)
    tab = open_scene(page, server_url)
    # (as on a machine with a GPU: software WebGL, as here, pauses the viewer during a drag instead)
    until(page, "window.cmpExplorer.scene.renderer")
    page.evaluate("window.cmpExplorer.scene.software = false")
    puts = []
    page.on("request", lambda r: puts.append((time.monotonic(), json.loads(r.post_data or "{}")))
            if r.method == "PUT" and f"/api/scene/{tab}" in r.url else None)
    t0 = time.monotonic()
    last = page.evaluate(DRAG, 30)["pad"]  # 0.6 s, an input every 20 ms
    until(page, "() => !window.cmpExplorer.scene.inflight && !window.cmpExplorer.scene.pending")
    moves = [(t, body) for t, body in puts if t >= t0 and "process" in body]
    # (the drag takes longer than its 0.6 s while software WebGL renders the view on the same machine)
    took = moves[-1][0] - t0
    assert 2 <= len(moves) <= 2 + math.ceil(took / 0.4), [round(t - t0, 2) for t, _ in moves]
    assert moves[-1][1]["process"]["pad_speed"] == pytest.approx(last)  # the last setting always goes out
    gaps = np.diff([t for t, _ in moves])
    assert (gaps >= 0.35).all(), gaps  # (the request's own time on top of the 400 ms)
    assert_clean(page)



def test_in_software_webgl_a_drag_pauses_the_viewer_and_it_comes_back_at_the_last_setting(page, server_url):
    # software WebGL (as in headless Chromium here): compositing the viewer during a run of slider steps
    # can hold the page for seconds; the viewer is hidden during the run and re-shaped once after it
    tab = open_scene(page, server_url)
    renderer = until(page, "window.cmpExplorer.scene.renderer")
    assert "SwiftShader" in renderer and page.evaluate("window.cmpExplorer.scene.software")
    assert page.get_attribute("#scene-frame-box", "data-renderer") == "software"
    names = page.evaluate("""async () => { const { softwareRenderer } = await import('/static/scene.js');
      return ['ANGLE (Google, Vulkan 1.3.0 (SwiftShader Device (Subzero)), SwiftShader driver)',
              'llvmpipe (LLVM 15.0.7, 256 bits)', 'Microsoft Basic Render Driver',
              'ANGLE (NVIDIA, NVIDIA GeForce RTX 3060 Direct3D11 vs_5_0 ps_5_0, D3D11)',
              'Apple M2', 'Mesa Intel(R) UHD Graphics 620 (KBL GT2)', ''].map(softwareRenderer); }""")
    assert names == [True, True, True, False, False, False, False]
    puts = []
    page.on("request", lambda r: puts.append((time.monotonic(), json.loads(r.post_data or "{}")))
            if r.method == "PUT" and f"/api/scene/{tab}" in r.url else None)
    # one step: the viewer stays in sight, the setting goes out after the run's wait
    t0 = time.monotonic()
    one = page.evaluate(DRAG, 1)
    assert one["seen"] == [["", True]]
    until(page, "() => !window.cmpExplorer.scene.inflight && !window.cmpExplorer.scene.pending"
                " && !window.cmpExplorer.scene.resumeTimer")
    moves = [(t, b) for t, b in puts if "process" in b]
    assert len(moves) == 1 and moves[0][1]["process"]["pad_speed"] == pytest.approx(one["pad"])
    assert moves[0][0] - t0 >= 0.25
    # a drag: hidden from its second step on, the note shown, the scene slowed and not re-shaped
    puts.clear()
    drag = page.evaluate(DRAG, 25)
    # (hidden from the second step on, or later where steps came over 300 ms apart: a busy machine)
    seen = drag["seen"]
    k = next((i for i, v in enumerate(seen) if v == ["hidden", False]), len(seen))
    assert 1 <= k <= len(seen) - 5 and all(v == ["", True] for v in seen[:k]), seen
    assert all(v == ["hidden", False] for v in seen[k:]), seen
    assert len([b for _, b in puts if "process" in b]) <= k - 1  # (steps before the pause may go out)
    assert any(b.get("time", {}).get("update_rate") == 0.5 for _, b in puts)
    page.wait_for_timeout(200)
    assert page.evaluate("document.getElementById('scene-frame').style.visibility") == "hidden"
    # back in sight after the drag, at its last setting, at the full rate
    until(page, "() => document.getElementById('scene-frame').style.visibility === ''"
                " && document.getElementById('scene-paused-note').hidden")
    until(page, "() => !window.cmpExplorer.scene.inflight && !window.cmpExplorer.scene.pending")
    moves = [b for _, b in puts if "process" in b]
    assert 1 <= len(moves) <= k and moves[-1]["process"]["pad_speed"] == pytest.approx(drag["pad"])
    # (the rate the page asks for otherwise in software WebGL: the viewer's 10 frames a second, or 4
    # where even so its own frames come slowly)
    rate = 4 if page.evaluate("window.cmpExplorer.scene.reduced") else 10
    rates = [b["time"]["update_rate"] for _, b in puts if "update_rate" in b.get("time", {})]
    assert rates[-2:] == [0.5, rate]
    assert api(server_url, f"/api/scene/{tab}")["update_rate"] == rate
    assert_clean(page)


VIEWER_FRAMES = """async (ms) => {  // animation frames the viewer's page gets in `ms` [ms]
  const w = document.getElementById('scene-frame').contentWindow;
  let n = 0, on = true;
  const tick = () => { n += 1; if (on) w.requestAnimationFrame(tick); };
  w.requestAnimationFrame(tick);
  await new Promise((r) => setTimeout(r, ms));
  on = false;
  return n;
}"""


def test_in_software_webgl_the_viewer_draws_ten_frames_a_second_lit_by_lamps(page, server_url):
    # each frame the viewer draws holds the page until the GPU process has drawn it (software WebGL,
    # as here): the viewer is opened with a frame cap and without multisampling, and lit without the
    # environment map, its costliest part
    tab = open_scene(page, server_url)
    assert page.evaluate("window.cmpExplorer.scene.software")
    src = page.get_attribute("#scene-frame", "src")
    assert src.endswith(f"/scene/viewer/{tab}?maxfps=10&antialias=0"), src
    state = api(server_url, f"/api/scene/{tab}")
    # 10 updates a second, or 4 where the page's own frames come too slowly (a busy machine)
    assert state["view"]["environment"] is False and state["update_rate"] in (4, 10), state
    assert api(server_url, f"/api/scene/{tab}/nodes")["nodes"]["/lighting/fill"]["visible"]
    # the cap: at most about 10 animation frames a second in the viewer (60 without it); fewer on a
    # busy machine, but it animates
    frames = page.evaluate(VIEWER_FRAMES, 2000)
    assert 3 <= frames <= 22, frames
    # the viewer's WebGL context: no multisampling
    attrs = page.evaluate("""() => { const d = document.getElementById('scene-frame').contentDocument;
      const c = [...d.querySelectorAll('canvas')].map((x) => x.getContext('webgl2') || x.getContext('webgl'))
        .find(Boolean); return c && c.getContextAttributes(); }""")
    assert attrs is not None and attrs["antialias"] is False
    _, stats = rendered(page)  # (and it draws the machine, lit)
    assert stats["drawn"] > 0.15 and stats["colours"] > 150, stats
    assert_clean(page)


def test_in_software_webgl_the_viewer_loads_once_the_settings_rest(page, server_url):
    # the viewer's start (its script, the scene, the shaders) holds the page's thread for about a second
    # in software WebGL: a drag right after the page opened, or while the viewer starts, is not slowed
    # by it
    puts = []
    page.on("request", lambda r: puts.append(json.loads(r.post_data or "{}"))
            if r.method == "PUT" and "/api/scene/" in r.url else None)
    ExplorerPage(page, server_url).open("")
    until(page, "Boolean(window.cmpExplorer && window.cmpExplorer.scene && window.cmpExplorer.last)")
    page.locator("#scene-3d").scroll_into_view_if_needed()
    drag = page.evaluate(DRAG, 40)
    # not loaded while the slider moves (the note says why), from the fifth step on at the latest
    assert all(v == [None, False] for v in drag["seen"][4:]), drag["seen"]
    tab = page.evaluate("window.cmpExplorer.scene.tab")
    until(page, "Boolean(document.getElementById('scene-frame'))"
                " && document.getElementById('scene-paused-note').hidden")
    # a drag while it starts (not connected yet) stops it; it is loaded again after the next rest
    assert page.evaluate("window.cmpExplorer.scene.starting")
    again = page.evaluate(DRAG, 10)
    assert again["seen"][-1] == [None, False], again["seen"]
    assert page.evaluate("window.cmpExplorer.scene.stops") == 1
    until(page, "Boolean(document.getElementById('scene-frame'))"
                " && document.getElementById('scene-paused-note').hidden")
    deadline = time.monotonic() + 60
    while not api(server_url, f"/api/scene/{tab}")["connected"]:
        assert time.monotonic() < deadline, "the 3D viewer did not connect"
        time.sleep(0.2)
    # the scene has the last drag's last setting
    until(page, "() => !window.cmpExplorer.scene.inflight && !window.cmpExplorer.scene.pending")
    moves = [b for b in puts if "process" in b]
    assert moves and moves[-1]["process"]["pad_speed"] == pytest.approx(again["pad"])
    assert_clean(page)
