"""A recorded slider drag in real headless Chromium: the frame times, plotted.

Opens the explorer (default view, 1366 x 768, or ``--query``/``--width``/``--height``), waits ``--wait``
ms after its first update, and drags the pad-speed slider: an ``input`` event every 16 ms for 2 s, like
a hand on a mouse; then, a second later, once more. The page records the time of every animation frame
(``requestAnimationFrame``: an interval over 16.7 ms is a frame the browser did not give, the main
thread or the GPU process being busy), every long task (``PerformanceObserver``) and every update
cycle's end (``cmp:updated``: the setting drawn, the cycle's duration), for the page as it is and, as
the baseline in the same run, for ``?draw=full`` (debounced updates, every plot drawn anew with
``Plotly.react``). Prints per drag: the frame intervals p50/p95/max from the drag's start until its last
value is drawn, the frames over 50 ms, the main thread's long-task time, the distinct settings drawn per
second, whether the last one drawn is the slider's last value and how long after the drag's end it was
drawn. Writes an HTML page (plotly.js inline, opens offline) with the frame intervals over each drag and
a mark at each drawn setting (``--out``, default ``drag-frames.html`` in the current folder).

Run: ``python bench/bench_drag.py [--out drag-frames.html] [--query lesson=conditioning] [--wait 1000]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench._common import start_server  # noqa: E402
from bench.bench_browser import CHROMIUM_ARGS, settle, wait_ready  # noqa: E402

RECORD = """async (ms) => {
  const slider = document.getElementById('slider-process-pad_speed');
  const frames = [], cycles = [], long = [];
  const observer = new PerformanceObserver((list) => {
    for (const e of list.getEntries()) long.push([e.startTime, e.duration]);
  });
  try { observer.observe({ type: 'longtask', buffered: false }); } catch (err) { /* not offered */ }
  const on = (e) => cycles.push([performance.now(), e.detail.ms ?? null, e.detail.params]);
  document.addEventListener('cmp:updated', on);
  slider.value = '100';
  let recording = true;
  const frame = (t) => { frames.push(t); if (recording) requestAnimationFrame(frame); };
  requestAnimationFrame(frame);
  const t0 = performance.now();
  await new Promise((resolve) => {
    const timer = setInterval(() => {
      if (performance.now() - t0 >= ms) { clearInterval(timer); resolve(); return; }
      slider.value = String(Number(slider.value) + 1);
      slider.dispatchEvent(new Event('input', { bubbles: true }));
    }, 16);
  });
  const e = window.cmpExplorer;
  for (let i = 0; i < 600 && !(e.last && e.last.params === e.stateKey()); i++) {
    await new Promise((r) => setTimeout(r, 20));
  }
  recording = false;
  observer.disconnect();
  document.removeEventListener('cmp:updated', on);
  return { t0, end: t0 + ms, frames, cycles, long, final: e.last.params === e.stateKey(),
           last: e.stateKey() };
}"""


def record(browser, url: str, viewport: tuple[int, int], ms: int, wait: int,
           no_3d: bool) -> tuple[dict, dict]:
    """The first drag after the page opened, and a second one a second later."""
    context = browser.new_context(viewport={"width": viewport[0], "height": viewport[1]})
    if no_3d:
        context.route("**/static/scene.js", lambda route: route.fulfill(
            status=200, content_type="text/javascript", body="// 3D view left out\n"))
    page = context.new_page()
    page.goto(url)
    wait_ready(page)
    page.wait_for_timeout(wait)  # the first cycle's follow-ups (views coming into sight, warm-up)
    settle(page)
    first = page.evaluate(RECORD, ms)
    page.wait_for_timeout(1000)
    settle(page)
    again = page.evaluate(RECORD, ms)
    context.close()
    return first, again


def summary(rec: dict, ms: int) -> dict:
    """Frame intervals from the drag's start until the last value is drawn; settings drawn during the
    drag; the time from the drag's end until its last value is drawn."""
    t0, end = rec["t0"], rec["end"]
    done = max([end] + [t for t, _, p in rec["cycles"] if p == rec["last"]])
    frames = np.array([t for t in rec["frames"] if t0 <= t <= done + 17])
    gaps = np.diff(frames) if len(frames) > 1 else np.array([np.nan])
    drawn = {p for t, _, p in rec["cycles"] if t0 <= t <= end + 1}
    long = sum(d for s, d in rec["long"] if t0 <= s <= done)
    return {"p50": float(np.percentile(gaps, 50)), "p95": float(np.percentile(gaps, 95)),
            "max": float(gaps.max()), "slow": int((gaps > 50).sum()), "frames": len(frames), "long": long,
            "states": len(drawn) / (ms / 1000), "final": rec["final"], "after": done - end}


def write_html(path: Path, runs: dict) -> None:
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    fig = make_subplots(rows=len(runs), cols=1, shared_xaxes=True, vertical_spacing=0.12,
                        subplot_titles=[f"{name}: frame intervals" for name in runs])
    for row, (name, rec) in enumerate(runs.items(), start=1):
        t0 = rec["t0"]
        frames = np.array(rec["frames"])
        fig.add_trace(go.Scatter(x=(frames[1:] - t0).tolist(), y=np.diff(frames).tolist(),
                                 mode="lines+markers", marker={"size": 4}, name=f"{name}: frame interval",
                                 hovertemplate="t %{x:.0f} ms<br>frame %{y:.1f} ms<extra></extra>"),
                      row=row, col=1)
        cyc = [(t - t0, d) for t, d, _ in rec["cycles"]]
        if cyc:
            fig.add_trace(go.Scatter(x=[c[0] for c in cyc], y=[c[1] for c in cyc], mode="markers",
                                     marker={"symbol": "diamond", "size": 7},
                                     name=f"{name}: a setting drawn (its cycle's duration)",
                                     hovertemplate="drawn at %{x:.0f} ms<br>cycle %{y:.0f} ms"),
                          row=row, col=1)
        for ref in (16.7, 50):
            fig.add_hline(y=ref, line={"dash": "dot", "width": 1, "color": "#888"}, row=row, col=1)
        fig.update_yaxes(title_text="ms", type="log", row=row, col=1)
    fig.update_xaxes(title_text="time since the drag began [ms]", row=len(runs), col=1)
    fig.update_layout(height=360 * len(runs), template="plotly_white")
    fig.write_html(path, include_plotlyjs=True, full_html=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("drag-frames.html"), help="the HTML page to write")
    ap.add_argument("--query", default="", help="the explorer's URL query (e.g. lesson=conditioning)")
    ap.add_argument("--width", type=int, default=1366)
    ap.add_argument("--height", type=int, default=768)
    ap.add_argument("--ms", type=int, default=2000, help="the drag's length [ms]")
    ap.add_argument("--wait", type=int, default=1000, help="from the page's first update to the drag [ms]")
    ap.add_argument("--without-3d", action="store_true",
                    help="with the embedded 3D view (static/scene.js) left out")
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    proc, port = start_server()
    runs, missed = {}, []
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
            for name, extra in (("the page", ""), ("baseline ?draw=full", "draw=full")):
                q = "&".join(x for x in (args.query, extra) if x)
                url = f"http://127.0.0.1:{port}/" + (f"?{q}" if q else "")
                runs[f"{name}, first drag"], runs[f"{name}, a second drag"] = record(
                    browser, url, (args.width, args.height), args.ms, args.wait, args.without_3d)
            browser.close()
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    for name, rec in runs.items():
        s = summary(rec, args.ms)
        print(f"{args.width}x{args.height} {args.query or 'default view'}, {name}: {s['frames']} frames, "
              f"interval p50 {s['p50']:.1f} ms, p95 {s['p95']:.1f} ms, max {s['max']:.0f} ms, "
              f"{s['slow']} over 50 ms; long tasks {s['long']:.0f} ms; {s['states']:.1f} settings drawn/s; "
              f"last value drawn {s['final']}, {s['after']:.0f} ms after the drag ended", flush=True)
        if not s["final"]:
            missed.append(f"{name}: the last value was not drawn")
    write_html(args.out, runs)
    print(f"frame times plotted in {args.out.resolve()}")
    print("missed: " + ("; ".join(missed) if missed else "none"))
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
