"""Slider change -> every visible plot updated, in real headless Chromium: p50/p95, CPU, drag, load.

Starts ``cmp-explorer`` on a free port (serving this checkout's ``static/``), opens the explorer in
Chromium at a laptop (1366 x 768) and a projector (1920 x 1080) viewport, in the default view, in
each lesson (``/?lesson=<id>``) and with four pinned snapshots in compare, and measures:

- a slider step: the pad-speed slider moved one position, like an arrow key does; the time in the
  page from its ``input`` event to the end of the update cycle that draws every visible plot with
  the new setting (requests, JSON, plotly included), p50 and p95, and the CPU time of the page's
  main thread per step from a Chromium trace (which a busy shared machine does not inflate the way
  it inflates wall time);
- a continuous drag: an ``input`` event every 16 ms for 2 s; the distinct settings drawn per second
  (``cmp:updated`` records with a new ``params``) and whether the last one drawn is the slider's
  last value (the cycle's ``params`` equal the store's, and the torque plot shows the answer held
  for it);
- page load (server and browser cache warm): from navigation to every plot above the fold drawn.

Each figure is printed for the page as it is and, as the baseline measured in the same run, for the
same page opened with ``?draw=full`` (debounced updates, every plot drawn anew with
``Plotly.react``), with the ratio new / baseline. Also printed once: fetch + parse of the same
requests without drawing, what the server and the network alone cost. Targets: step p95 <= 60 ms,
<= 35 ms CPU per step, >= 20 drawn states per second in a drag, load <= 1.0 s. ``--without-3d``
adds runs with the embedded 3D view (static/scene.js) left out.

``--smoke`` (run by ``.ci/run``) measures the default view at 1366 x 768 only and fails when the page
is not clearly faster than its own baseline: CPU per step <= 0.8x and step p95 <= 0.9x the
``?draw=full`` figures, >= 3 states/s in a drag, the last value drawn.

Run: ``python bench/bench_browser.py [--n 30] [--quick] [--smoke] [--without-3d] [--only TEXT]``.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench._common import start_server  # noqa: E402

CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync"]

STEP = """async (direction) => {
  const slider = document.getElementById('slider-process-pad_speed');
  const done = new Promise((resolve) => {
    const on = (e) => { if (e.detail.params === window.cmpExplorer.stateKey()) {
      document.removeEventListener('cmp:updated', on); resolve(e.detail); } };
    document.addEventListener('cmp:updated', on);
  });
  const t0 = performance.now();
  slider.value = String(Number(slider.value) + direction);
  slider.dispatchEvent(new Event('input', { bubbles: true }));
  const detail = await done;
  return { ms: performance.now() - t0, plots: detail.plots.length, ok: detail.ok };
}"""

# An input event every 16 ms for `ms` [ms], one slider position further each time; then wait until
# the last setting is drawn.
DRAG = """async (ms) => {
  const slider = document.getElementById('slider-process-pad_speed');
  const seen = new Set();
  const on = (e) => { if (performance.now() - t0 <= ms + 1) seen.add(e.detail.params); };
  document.addEventListener('cmp:updated', on);
  slider.value = '100';
  const t0 = performance.now();
  let events = 0;
  await new Promise((resolve) => {
    const timer = setInterval(() => {
      if (performance.now() - t0 >= ms) { clearInterval(timer); resolve(); return; }
      slider.value = String(Number(slider.value) + 1);
      slider.dispatchEvent(new Event('input', { bubbles: true }));
      events += 1;
    }, 16);
  });
  const e = window.cmpExplorer;
  for (let i = 0; i < 600 && !(e.last && e.last.params === e.stateKey()); i++) {
    await new Promise((r) => setTimeout(r, 20));
  }
  document.removeEventListener('cmp:updated', on);
  const app = e.app, gd = document.getElementById('plot-torque-time');
  const sim = app.cache.data('simulate'), trace = (gd.data || []).find((t) => t.name === 'M_s(t)');
  const want = sim && sim.series && sim.series.spindle_torque;
  const drawn = Boolean(trace && want && app.cache.isCurrent('simulate', app.state)
    && trace.y.length === want.length && trace.y.every((v, i) => v === want[i]));
  const shown = Boolean(gd && gd.closest('.card') && !gd.closest('.card').hidden);
  return { states: seen.size, perSecond: seen.size / (ms / 1000), events, slider: Number(slider.value),
           final: e.last.params === e.stateKey(), drawn: drawn || !shown };
}"""

# The time [ms since navigation] at which each plot was first drawn (data-rendered set).
FIRST_DRAWS = """
  window.__firstDraw = {};
  new MutationObserver((records) => {
    for (const r of records) {
      const id = r.target.id;
      if (id && id.startsWith('plot-') && !(id in window.__firstDraw)) {
        window.__firstDraw[id] = performance.now();
      }
    }
  }).observe(document, { subtree: true, attributes: true, attributeFilter: ['data-rendered'] });
"""

ABOVE_FOLD = """() => [...document.querySelectorAll('#plots .card:not([hidden]) .plot')]
  .filter((p) => {
    const r = p.getBoundingClientRect();
    return r.top < innerHeight && r.bottom > 0 && r.width > 0;
  })
  .map((p) => p.id)"""

FETCH_ONLY = """async (reqs) => {
  const t0 = performance.now();
  await Promise.all(reqs.map((b) => fetch(b.url, {
    method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(b.body),
  }).then((r) => r.json())));
  return performance.now() - t0;
}"""

PIN = """async (k) => { const c = window.cmpExplorer.whatif.compare; return Boolean(c.pin('S' + k)); }"""


def main_thread_cpu(trace: bytes) -> float:
    """CPU time [ms] of the page's main thread in a trace (tasks' thread time, not wall time:
    on a shared machine the wall time also counts the time the thread waited for a core)."""
    events = json.loads(trace)
    events = events["traceEvents"] if isinstance(events, dict) else events
    calls = Counter((e.get("pid"), e.get("tid")) for e in events if e.get("name") == "FunctionCall")
    if not calls:
        return float("nan")
    main = calls.most_common(1)[0][0]
    return sum(e.get("tdur", 0) for e in events
               if e.get("name") == "RunTask" and (e.get("pid"), e.get("tid")) == main) / 1e3


def wait_ready(page) -> None:
    """Until the first update cycle has finished (polled: the page's CSP refuses wait_for_function)."""
    for _ in range(600):
        if page.evaluate("Boolean(window.cmpExplorer && window.cmpExplorer.last)"):
            return
        page.wait_for_timeout(50)
    sys.exit("the explorer did not finish its first update")


def settle(page) -> None:
    for _ in range(600):
        if page.evaluate("(() => { const e = window.cmpExplorer;"
                         " return Boolean(e.last && e.last.params === e.stateKey()); })()"):
            return
        page.wait_for_timeout(30)


def measure(browser, url: str, viewport: tuple[int, int], n: int, snapshots: int, block_3d: bool) -> dict:
    """Every figure of one page (one scenario, one drawing path)."""
    context = browser.new_context(viewport={"width": viewport[0], "height": viewport[1]})
    if block_3d:
        context.route("**/static/scene.js", lambda route: route.fulfill(
            status=200, content_type="text/javascript", body="// 3D view left out\n"))
    page = context.new_page()
    page.goto(url)  # fills the browser cache
    wait_ready(page)
    page.add_init_script(FIRST_DRAWS)
    loads = []
    for _ in range(3):
        page.goto(url)
        wait_ready(page)
        above = page.evaluate(ABOVE_FOLD)
        first = page.evaluate("window.__firstDraw")
        loads.append(max(first.get(p, float("inf")) for p in above) if above else float("nan"))
    for k in range(snapshots):
        page.evaluate(STEP, 25)
        page.evaluate(PIN, k + 1)
        settle(page)
    for i in range(3):  # settle JIT, caches
        page.evaluate(STEP, 1 if i % 2 == 0 else -1)
    samples, visible = [], 0
    for i in range(n):
        r = page.evaluate(STEP, 1 if (i // 5) % 2 == 0 else -1)
        if not r["ok"]:
            sys.exit(f"an update failed at {url}")
        samples.append(r["ms"])
        visible = r["plots"]
    # main-thread CPU per update, in a separate traced pass (tracing slows the page down)
    browser.start_tracing(page=page, categories=["devtools.timeline",
                                                 "disabled-by-default-devtools.timeline"])
    traced = 8
    for i in range(traced):
        page.evaluate(STEP, 1 if i % 2 == 0 else -1)
    cpu = main_thread_cpu(browser.stop_tracing()) / traced
    drag = page.evaluate(DRAG, 2000)
    reqs = page.evaluate("window.cmpExplorer.requestsFor(window.cmpExplorer.last.plots)")
    reqs = [r for r in reqs if r["source"] != "map"]  # fetched only when the wafer radius changes
    fetch = [page.evaluate(FETCH_ONLY, reqs) for _ in range(max(5, n // 3))]
    context.close()
    p50, p95 = np.percentile(samples, [50, 95])
    return {"p50": p50, "p95": p95, "cpu": cpu, "drag": drag, "load": float(np.median(loads)),
            "fetch95": float(np.percentile(fetch, 95)), "visible": visible}


def scenarios(lessons: list[str], quick: bool) -> list[tuple[str, str, int]]:
    """(label, query, snapshots pinned) of every page measured."""
    out = [("default view", "", 0), ("compare, 4 snapshots", "", 4)]
    for lesson in lessons[:1] if quick else lessons:
        out.append((f"lesson {lesson}", f"lesson={lesson}", 0))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=30, help="slider steps per page")
    ap.add_argument("--quick", action="store_true", help="one lesson only, one viewport")
    ap.add_argument("--without-3d", action="store_true",
                    help="also measure with the embedded 3D view (static/scene.js) not loaded")
    ap.add_argument("--smoke", action="store_true",
                    help="CI: the default view at 1366 x 768 only, against bounds looser than the targets "
                         "and relative to the baseline of the same run (a busy machine slows both alike)")
    ap.add_argument("--only", default="",
                    help="only the scenarios whose name holds this text (e.g. \"1920x1080 lesson co\")")
    args = ap.parse_args()
    if args.smoke:
        args.quick, args.n = True, min(args.n, 15)
    from playwright.sync_api import sync_playwright

    proc, port = start_server()
    base = f"http://127.0.0.1:{port}/"
    missed = []
    try:
        import urllib.request
        with urllib.request.urlopen(base + "api/lessons") as r:
            lessons = [x["id"] for x in json.load(r)["lessons"]]
        viewports = [(1366, 768)] if args.quick else [(1366, 768), (1920, 1080)]
        runs = [(v, s, False) for v in viewports for s in scenarios(lessons, args.quick)]
        if args.smoke:
            runs = runs[:1]
        if args.without_3d:
            runs += [(v, s, True) for v in viewports for s in scenarios(lessons, True)[:1]]
        runs = [r for r in runs if args.only in f"{r[0][0]}x{r[0][1]} {r[1][0]}"]
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
            for (w, h), (label, query, snaps), no_3d in runs:
                def url(extra: str, query=query) -> str:
                    q = "&".join(x for x in (query, extra) if x)
                    return base + (f"?{q}" if q else "")
                new = measure(browser, url(""), (w, h), args.n, snaps, no_3d)
                old = measure(browser, url("draw=full"), (w, h), args.n, snaps, no_3d)
                name = f"{w}x{h} {label}" + (" without the 3D view" if no_3d else "")
                d, od = new["drag"], old["drag"]
                print(f"{name}: {new['visible']} visible plots; step p50 {new['p50']:.0f} ms, "
                      f"p95 {new['p95']:.0f} ms (baseline {old['p95']:.0f} ms, "
                      f"ratio {new['p95'] / old['p95']:.2f}x); "
                      f"CPU {new['cpu']:.0f} ms per step (baseline {old['cpu']:.0f}, "
                      f"{new['cpu'] / old['cpu']:.2f}x); drag {d['perSecond']:.1f} states/s "
                      f"(baseline {od['perSecond']:.1f}), last value drawn {d['final'] and d['drawn']}; "
                      f"load {new['load']:.0f} ms (baseline {old['load']:.0f}, "
                      f"{new['load'] / old['load']:.2f}x); fetch+parse only p95 {new['fetch95']:.0f} ms",
                      flush=True)
                if args.smoke:
                    checks = {"CPU per step <= 0.8x the baseline's": new["cpu"] <= 0.8 * old["cpu"],
                              "step p95 <= 0.9x the baseline's": new["p95"] <= 0.9 * old["p95"],
                              "drag >= 3 states/s": d["perSecond"] >= 3,
                              "last value drawn": d["final"] and d["drawn"]}
                    missed += [f"{name}: {k}" for k, ok in checks.items() if not ok]
                elif not no_3d:
                    checks = {"step p95 <= 60 ms": new["p95"] <= 60, "CPU <= 35 ms": new["cpu"] <= 35,
                              "drag >= 20 states/s": d["perSecond"] >= 20,
                              "last value drawn": d["final"] and d["drawn"],
                              "load <= 1.0 s": new["load"] <= 1000}
                    missed += [f"{name}: {k}" for k, ok in checks.items() if not ok]
            browser.close()
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    print("targets missed: " + ("; ".join(missed) if missed else "none"))
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
