"""The 3D view under load: scene updates per second, parameter change to frame, server CPU per viewer.

Starts ``cmp-explorer`` on a free port (as a person would) and connects a headless viewer to the
proxied websocket ``/scene/viewer/<tab>`` exactly as viser's browser client does (subprotocol
``viser-v<version>``, a camera message, then it reads and decodes every frame). Measured:

- **updates/s**: frames carrying a carrier-rotation update that reach the viewer while animating
  (target >= 30, one scene update a frame at 30 frames/s);
- **parameter change -> frame**: from sending ``PUT /api/scene/<tab>`` with a new carrier speed to
  the arrival at the viewer of the frame that recolours the wafer (target <= 200 ms); baseline in
  the same run: the round trip of ``GET /api/health``;
- **server CPU**: CPU time of the server process (all threads: uvicorn, proxy, viser, animation)
  over a wall-clock interval, with no viewer (baseline) and with one animating viewer (target
  <= 15 % of a core);
- **rebuild vs move** (in this process): building the world for a client, as a rebuild on every
  slider event would, against re-shaping it for new parameters and against one animation frame.

``--browser`` adds a run with real headless Chromium showing the explorer page with the 3D view
(software WebGL here, so the browser's own frame rate is low; the server side is what is measured).

Run: ``python bench/bench_scene.py [--seconds 8] [--trials 40] [--browser]``.
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import msgspec
import numpy as np
import viser
import zstandard
from viser import _messages
from websockets.sync.client import connect

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cmp_explorer.scene import SceneManager  # noqa: E402
from cmp_explorer.scene.guard import PROXY_HEADER  # noqa: E402

from bench._common import start_server  # noqa: E402
from cmpmodel import Params  # noqa: E402

PROTOCOL = f"viser-v{viser.__version__}"
TICK = os.sysconf("SC_CLK_TCK")


def camera_message() -> bytes:
    cam = _messages.ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.3, -0.7, 0.5), fov=1.0, near=0.01, far=100.0,
        image_height=480, image_width=960, look_at=(0.0, 0.0, 0.0), up_direction=(0.0, 0.0, 1.0))
    return msgspec.msgpack.encode(cam.as_serializable_dict())


def frame_names(data: bytes, zstd: zstandard.ZstdDecompressor) -> set[str]:
    """Names of the scene nodes a viser frame updates (8-byte sizes, zstd msgpack, raw buffers)."""
    size, csize = int.from_bytes(data[:8], "little"), int.from_bytes(data[8:16], "little")
    messages = msgspec.msgpack.decode(zstd.decompress(data[16:16 + csize], max_output_size=size))["messages"]
    # "<node>#<message type>", e.g. "/carrier#SetOrientationMessage", "/wafer/face#SceneNodeUpdateMessage"
    return {f"{m['name']}#{m.get('type', '')}" for m in messages if m.get("name")}


class Viewer:
    """A headless viser client: reads every frame and notes when each node was updated."""

    def __init__(self, url: str, headers: dict | None = None):
        self.ws = connect(url, subprotocols=[PROTOCOL], max_size=None, compression=None, open_timeout=30,
                          additional_headers=headers)
        self.ws.send(camera_message())
        self.frames: list[tuple[float, set[str]]] = []
        self.lock = threading.Lock()
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self) -> None:
        zstd = zstandard.ZstdDecompressor()
        try:
            for data in self.ws:
                t = time.perf_counter()
                names = frame_names(data, zstd)
                with self.lock:
                    self.frames.append((t, names))
        except Exception:
            pass

    def count(self, since: float, until: float, prefix: str) -> int:
        with self.lock:
            return sum(1 for t, names in self.frames if since <= t < until and any(n.startswith(prefix)
                                                                                  for n in names))

    def first(self, since: float, prefix: str, timeout: float = 5.0) -> float | None:
        deadline = time.perf_counter() + timeout
        while time.perf_counter() < deadline:
            with self.lock:
                for t, names in self.frames:
                    if t >= since and any(n.startswith(prefix) for n in names):
                        return t
            time.sleep(0.0005)
        return None

    def close(self) -> None:
        self.ws.close()


def request(port: int, method: str, path: str, body: dict | None = None) -> dict:
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    try:
        c.request(method, path, body=None if body is None else json.dumps(body),
                  headers={"Content-Type": "application/json"})
        r = c.getresponse()
        data = r.read()
        if r.status != 200:
            raise RuntimeError(f"{method} {path}: HTTP {r.status} {data[:200]!r}")
        return json.loads(data)
    finally:
        c.close()


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process, all its threads [s] (Linux /proc)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def cpu_share(pid: int, seconds: float) -> float:
    """Share of one core the process used over ``seconds`` of wall-clock time [-]."""
    c0, w0 = cpu_seconds(pid), time.monotonic()
    time.sleep(seconds)
    return (cpu_seconds(pid) - c0) / (time.monotonic() - w0)


def pct(a, q):
    return float(np.percentile(np.asarray(a, dtype=float), q))


def wait_connected(port: int, tab: str, timeout: float = 60.0) -> dict:
    deadline = time.monotonic() + timeout
    while True:
        s = request(port, "GET", f"/api/scene/{tab}")
        if s["connected"]:
            return s
        if time.monotonic() > deadline:
            sys.exit(f"the viewer of {tab} did not connect")
        time.sleep(0.05)


# --------------------------------------------------------------------------- measurements
def measure_headless(port: int, seconds: float, trials: int) -> dict:
    out = {}
    out["cpu_idle"] = cpu_share(SERVER_PID, seconds)
    tab = "bench-headless"
    request(port, "PUT", f"/api/scene/{tab}", {"time": {"playing": False, "t": 0.0}})
    viewer = Viewer(f"ws://127.0.0.1:{port}/scene/viewer/{tab}")
    try:
        state = wait_connected(port, tab)
        out["build_ms_server"] = state["build_ms"]
        request(port, "PUT", f"/api/scene/{tab}", {"time": {"playing": True, "slow_motion": 0.2}})
        time.sleep(1.0)
        t0 = time.perf_counter()
        out["cpu_animating"] = cpu_share(SERVER_PID, seconds)
        t1 = time.perf_counter()
        out["updates_per_s"] = viewer.count(t0, t1, "/carrier#SetOrientationMessage") / (t1 - t0)
        out["frames_per_s"] = sum(1 for t, _ in viewer.frames if t0 <= t < t1) / (t1 - t0)
        state = request(port, "GET", f"/api/scene/{tab}")
        out["frame_ms_server"] = state["frame_ms"]
        # parameter change -> the frame with the recoloured wafer face at the viewer
        latency, round_trip, health = [], [], []
        for i in range(trials):
            omega = 2.0 + 0.5 * (i % 2) + 1e-3 * i
            t_send = time.perf_counter()
            request(port, "PUT", f"/api/scene/{tab}", {"process": {"carrier_speed": omega}})
            t_answer = time.perf_counter()
            t_seen = viewer.first(t_send, "/wafer/face#SceneNodeUpdateMessage")
            if t_seen is None:
                sys.exit("the wafer face was not updated after a parameter change")
            latency.append((t_seen - t_send) * 1e3)
            round_trip.append((t_answer - t_send) * 1e3)
            t_h = time.perf_counter()
            request(port, "GET", "/api/health")
            health.append((time.perf_counter() - t_h) * 1e3)
            time.sleep(0.08)
        out["latency_ms"], out["put_ms"], out["health_ms"] = latency, round_trip, health
    finally:
        viewer.close()
    return out


def measure_rebuild_vs_move(frames: int = 300, rebuilds: int = 12) -> dict:
    """In this process: build the world for a client, apply new parameters, move one frame."""
    manager = SceneManager()
    port = manager.start()
    viewer = Viewer(f"ws://127.0.0.1:{port}/tab/bench-inproc", {PROXY_HEADER: manager.proxy_key})
    try:
        deadline = time.monotonic() + 30
        while manager.find("bench-inproc") is None or not manager.find("bench-inproc").connected:
            if time.monotonic() > deadline:
                sys.exit("in-process viewer did not connect")
            time.sleep(0.02)
        s = manager.find("bench-inproc")
        s.update(time_={"playing": False, "t": 1.0})
        build = []
        for _ in range(rebuilds):
            t0 = time.perf_counter()
            s.attach(s.client)  # what rebuilding the world on a slider event would cost
            build.append((time.perf_counter() - t0) * 1e3)
        apply_ms = []
        for i in range(rebuilds * 4):
            p = Params.from_dict({"process": {"carrier_speed": 1.0 + 0.1 * i},
                                  "tool": {"belt_length": 2.3 + 0.01 * (i % 3)}})
            t0 = time.perf_counter()
            s.update(params=p)
            apply_ms.append((time.perf_counter() - t0) * 1e3)
        move = []
        for i in range(frames):
            s.clock.set(t=1.0 + i / 30)
            t0 = time.perf_counter()
            s.push()
            move.append((time.perf_counter() - t0) * 1e3)
        return {"build_ms": build, "apply_ms": apply_ms, "move_ms": move}
    finally:
        viewer.close()
        manager.close()


def measure_browser(port: int, seconds: float) -> dict:
    from playwright.sync_api import sync_playwright

    args = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
            "--disable-component-update", "--disable-sync"]
    out = {}
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=os.environ.get("CMP_CHROMIUM", "/usr/bin/chromium"), args=args)
        page = b.new_page(viewport={"width": 1366, "height": 768})
        try:
            page.goto(f"http://127.0.0.1:{port}/")
            for _ in range(600):
                if page.evaluate("Boolean(window.cmpExplorer && window.cmpExplorer.scene)"):
                    break
                time.sleep(0.1)
            page.locator("#scene-3d").scroll_into_view_if_needed()
            tab = page.evaluate("window.cmpExplorer.scene.tab")
            wait_connected(port, tab)
            time.sleep(3.0)
            s0 = request(port, "GET", f"/api/scene/{tab}")
            t0 = time.monotonic()
            out["cpu_server"] = cpu_share(SERVER_PID, seconds)
            s1 = request(port, "GET", f"/api/scene/{tab}")
            dt = time.monotonic() - t0
            out["relayed_per_s"] = (s1["relayed_frames"] - s0["relayed_frames"]) / dt
            out["pushed_per_s"] = (s1["frames"] - s0["frames"]) / dt
            out["page_fps"] = page.evaluate("window.cmpExplorer.scene.fps")
            out["update_rate"] = s1["update_rate"]
            # slider key -> the scene's PUT answered (network time: the server has applied the change
            # and sent the frame before it answers), against key -> the explorer's own plots redrawn
            page.evaluate("""(tab) => {
              window.__key = null; window.__put = []; window.__plots = [];
              document.addEventListener('keydown', (e) => { window.__key = e.timeStamp; }, true);
              document.addEventListener('cmp:updated', () => {
                if (window.__key !== null) window.__plots.push(performance.now() - window.__key); });
              new PerformanceObserver((list) => { for (const e of list.getEntries()) {
                const put = e.name.endsWith('/api/scene/' + tab);  // the status poll has a query
                if (window.__key !== null && put && e.startTime > window.__key)
                  window.__put.push([window.__key, e.responseEnd - window.__key]); } })
                .observe({ type: 'resource' });
            }""", tab)
            put, plots = [], []
            for i in range(10):
                page.locator("#slider-process-carrier_speed").focus()
                page.keyboard.press("ArrowRight" if i % 2 == 0 else "ArrowLeft")
                key = None
                for _ in range(3000):  # until both have happened for this key press
                    key, got_put, got_plots = page.evaluate("[window.__key, window.__put, window.__plots]")
                    mine = [d for k, d in got_put if k == key]
                    if mine and len(got_plots) > len(plots):
                        put.append(mine[0])
                        plots.append(got_plots[-1])
                        break
                    time.sleep(0.01)
                time.sleep(0.3)
            out["slider_to_scene_ms"], out["slider_to_plots_ms"] = put, plots
        finally:
            page.close()
            b.close()
    return out


def swarm(port: int, viewers: int, seconds: float) -> None:
    """Run in a process of its own: ``viewers`` headless viewers, each on its own animating tab.

    Prints one JSON line: the scene updates per second each viewer received over the last
    ``seconds`` (after every viewer is connected and its tab playing).
    """
    tabs = [f"bench-many-{i}" for i in range(viewers)]
    for tab in tabs:
        request(port, "PUT", f"/api/scene/{tab}", {"time": {"playing": True, "slow_motion": 0.2}})
    crowd = [Viewer(f"ws://127.0.0.1:{port}/scene/viewer/{tab}") for tab in tabs]
    for tab in tabs:
        wait_connected(port, tab)
    print(json.dumps({"connected": True}), flush=True)
    time.sleep(1.0)
    t0 = time.perf_counter()
    time.sleep(seconds)
    t1 = time.perf_counter()
    rates = [v.count(t0, t1, "/carrier#SetOrientationMessage") / (t1 - t0) for v in crowd]
    for v in crowd:
        v.close()
    print(json.dumps({"updates_per_s": rates}), flush=True)


def measure_many(port: int, viewers: int, seconds: float) -> dict:
    """API latency while ``viewers`` animating 3D views are connected (viewers in another process).

    Baseline in the same run: the same requests before the viewers connect. The requests are what
    a page sends on a slider step: ``POST /api/torques`` and ``GET /api/health``.
    """
    body = {"process": {"pad_speed": 2.0}}

    def api_ms(n: int) -> list[float]:
        out = []
        for i in range(n):
            body["process"]["pad_speed"] = 2.0 + 1e-3 * i
            t0 = time.perf_counter()
            request(port, "POST", "/api/torques", body)
            out.append((time.perf_counter() - t0) * 1e3)
            time.sleep(0.05)
        return out

    base = api_ms(40)
    crowd = subprocess.Popen([sys.executable, "-c", "import sys; sys.path.insert(0, sys.argv[1]); "
                              "from bench.bench_scene import swarm; "
                              "swarm(int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4]))",
                              str(ROOT), str(port), str(viewers), str(seconds)],
                             stdout=subprocess.PIPE, text=True)
    try:
        json.loads(crowd.stdout.readline())  # every viewer connected
        time.sleep(0.5)
        t_end = time.monotonic() + seconds
        loaded, cpu0, w0 = [], cpu_seconds(SERVER_PID), time.monotonic()
        while time.monotonic() < t_end:
            loaded += api_ms(5)
        cpu = (cpu_seconds(SERVER_PID) - cpu0) / (time.monotonic() - w0)
        rates = json.loads(crowd.stdout.readline())["updates_per_s"]
    finally:
        crowd.wait(timeout=60)
    return {"base_ms": base, "loaded_ms": loaded, "rates": rates, "cpu": cpu}


SERVER_PID = 0


def main() -> int:
    global SERVER_PID
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=8.0, help="wall-clock interval of each CPU measurement")
    ap.add_argument("--trials", type=int, default=40, help="parameter changes timed")
    ap.add_argument("--browser", action="store_true", help="also measure with headless Chromium")
    ap.add_argument("--viewers", type=int, default=20,
                    help="animating 3D views connected at once for the API-latency run (0: skip it)")
    args = ap.parse_args()

    inproc = measure_rebuild_vs_move()
    proc, port = start_server()
    SERVER_PID = proc.pid
    failed = False
    try:
        h = measure_headless(port, args.seconds, args.trials)
        many = measure_many(port, args.viewers, args.seconds) if args.viewers else None
        b = measure_browser(port, args.seconds) if args.browser else None
    finally:
        proc.terminate()
        proc.wait(timeout=15)

    def verdict(ok: bool) -> str:
        nonlocal failed
        failed |= not ok
        return "ok" if ok else "MISSED"

    print(f"3D view benchmark (viser {viser.__version__}, {os.cpu_count()} cores)")
    print("\nHeadless viewer on the proxied websocket, one animating tab:")
    ups = h["updates_per_s"]
    print(f"  scene updates reaching the viewer  {ups:7.1f} /s   (all frames {h['frames_per_s']:.1f} /s)"
          f"   target >= 30 /s: {verdict(ups >= 29.5)}")
    lat, put, health = h["latency_ms"], h["put_ms"], h["health_ms"]
    print(f"  parameter change -> frame at viewer p50 {pct(lat, 50):6.1f} ms  p95 {pct(lat, 95):6.1f} ms  "
          f"max {max(lat):6.1f} ms   target <= 200 ms: {verdict(pct(lat, 95) <= 200)}")
    print(f"    (PUT round trip p50 {pct(put, 50):.1f} ms; baseline GET /api/health round trip "
          f"p50 {pct(health, 50):.1f} ms; ratio {pct(lat, 50) / pct(health, 50):.1f}x)")
    cpu, idle = h["cpu_animating"], h["cpu_idle"]
    print(f"  server CPU, one animating viewer   {100 * cpu:7.1f} % of a core   (idle server "
          f"{100 * idle:.1f} %; the viewer adds {100 * (cpu - idle):.1f} %)   target <= 15 %: "
          f"{verdict(cpu <= 0.15)}")
    print(f"  server time per frame {h['frame_ms_server']:.2f} ms; scene built for the viewer in "
          f"{h['build_ms_server']:.0f} ms")
    bm, am, mm = inproc["build_ms"], inproc["apply_ms"], inproc["move_ms"]
    print("\nRebuild vs move (this process, one viewer):")
    print(f"  rebuild the world          p50 {pct(bm, 50):7.2f} ms")
    print(f"  new parameters (re-shape)  p50 {pct(am, 50):7.2f} ms   rebuild / re-shape = "
          f"{pct(bm, 50) / pct(am, 50):.1f}x")
    print(f"  one animation frame (move) p50 {pct(mm, 50):7.2f} ms   rebuild / move = "
          f"{pct(bm, 50) / pct(mm, 50):.1f}x")
    if many is not None:
        rates, base, loaded = many["rates"], many["base_ms"], many["loaded_ms"]
        print(f"\n{len(rates)} animating 3D views connected at once (viewers in another process):")
        print(f"  scene updates per viewer  min {min(rates):5.1f} /s  median {np.median(rates):5.1f} /s"
              f"   target >= 15 /s: {verdict(min(rates) >= 15)}")
        print(f"  POST /api/torques  p50 {pct(loaded, 50):6.1f} ms  p95 {pct(loaded, 95):6.1f} ms   "
              f"target p95 <= 20 ms: {verdict(pct(loaded, 95) <= 20)}")
        print(f"    (without viewers p50 {pct(base, 50):.1f} ms, p95 {pct(base, 95):.1f} ms; p95 ratio "
              f"{pct(loaded, 95) / pct(base, 95):.1f}x; server CPU {100 * many['cpu']:.0f} % of a core)")
    if b is not None:
        print("\nHeadless Chromium with the explorer page and its 3D view (software WebGL):")
        asked = "all" if b["update_rate"] is None else f"{b['update_rate']:g} /s"
        print(f"  frames relayed to the browser  {b['relayed_per_s']:6.1f} /s  (scene updates pushed "
              f"{b['pushed_per_s']:.1f} /s; the page draws {b['page_fps'] or 0:.1f} frames/s and asked for "
              f"{asked})")
        print(f"  server CPU                     {100 * b['cpu_server']:6.1f} % of a core")
        sl, pl = b["slider_to_scene_ms"], b["slider_to_plots_ms"]
        if sl and pl:
            print(f"  slider key -> scene updated on the server  p50 {pct(sl, 50):7.1f} ms  "
                  f"p95 {pct(sl, 95):7.1f} ms")
            print(f"  slider key -> the page's plots redrawn     p50 {pct(pl, 50):7.1f} ms  "
                  f"p95 {pct(pl, 95):7.1f} ms   (scene / plots = {pct(sl, 50) / pct(pl, 50):.2f}x, "
                  f"{len(sl)} changes)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
