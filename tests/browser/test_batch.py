"""The model requests of a slider step travel together (``postModel`` in static/api.js, POST
/api/batch), in real headless Chromium: one request per step, each answer the route's own, and
each item failing or cancelled on its own; more than a step asks for (a page load) go one by one."""

from __future__ import annotations

import json

# postModel in the page: what reaches the network and how each call ends.
CALLS = """async () => {
  const { postModel, ApiError, isAbort } = await import('/static/api.js');
  const sent = [];
  const own = window.fetch;
  window.fetch = function (url, opts) { // (the 3D view's own requests left out)
    if (!String(url).startsWith('/api/scene')) sent.push([String(url), opts && opts.body]);
    return own.apply(this, arguments);
  };
  const kind = (e) => (isAbort(e) ? 'abort' : e instanceof ApiError ? 'api' : 'other');
  const end = (p) => p.then((v) => ['ok', v], (e) => [kind(e), e instanceof ApiError ? e.detail : String(e)]);
  const out = {};
  // three in one turn, the second cancelled at once, the third invalid
  const c2 = new AbortController();
  const three = [postModel('/api/torques', {}),
                 postModel('/api/kinematics', { field: { grid: 11 } }, c2.signal),
                 postModel('/api/simulate', { process: { pad_speed: 99 } })].map(end);
  c2.abort();
  out.three = await Promise.all(three);
  out.threeSent = sent.splice(0);
  const json = { 'Content-Type': 'application/json' };
  out.direct = await (await own('/api/torques', { method: 'POST', headers: json, body: '{}' })).json();
  // one alone: a plain request to its route
  out.one = await end(postModel('/api/torques', { process: { pad_speed: 1.5 } }));
  out.oneSent = sent.splice(0);
  // all cancelled: the request itself is cancelled
  const c = new AbortController();
  const both = [postModel('/api/torques', {}, c.signal), postModel('/api/pattern', {}, c.signal)].map(end);
  await new Promise((r) => setTimeout(r, 0));
  c.abort();
  out.both = await Promise.all(both);
  out.bothSent = sent.splice(0);
  // more than a step asks for (a page load): each alone, in parallel
  const five = ['/api/torques', '/api/pattern', '/api/kinematics', '/api/friction', '/api/torques']
    .map((url, i) => end(postModel(url, i === 4 ? { process: { pad_speed: 1.5 } } : {})));
  out.five = (await Promise.all(five)).map((r) => r[0]);
  out.fiveSent = sent.splice(0).map(([url]) => url);
  // a route that is not batched goes as it is
  out.other = await end(postModel('/api/outputs', {}));
  out.otherSent = sent.splice(0);
  window.fetch = own;
  return out;
}"""


def test_calls_in_one_turn_travel_together_and_end_each_on_its_own(explorer, page):
    explorer.open()
    failed = []
    page.on("requestfailed", lambda r: failed.append(r.url))
    out = page.evaluate(CALLS)
    assert [url for url, _ in out["threeSent"]] == ["/api/batch"]
    paths = [r["path"] for r in json.loads(out["threeSent"][0][1])["requests"]]
    assert paths == ["/api/torques", "/api/simulate"]  # the one cancelled before it was sent is left out
    (ok, torques), (cancelled, _), (api, detail) = out["three"]
    assert ok == "ok" and torques == out["direct"]  # the route's own answer
    assert cancelled == "abort"
    assert api == "api" and detail[0]["field"] == "process.pad_speed" and detail[0]["allowed"]
    assert out["one"][0] == "ok" and [url for url, _ in out["oneSent"]] == ["/api/torques"]
    assert [r[0] for r in out["both"]] == ["abort", "abort"]
    assert [u for u, _ in out["bothSent"]] == ["/api/batch"]
    for _ in range(100):  # (the page's events reach this process a moment later)
        if any("/api/batch" in url for url in failed):
            break
        page.wait_for_timeout(50)
    assert any("/api/batch" in url for url in failed)  # the batch of two was cancelled with them
    assert out["five"] == ["ok"] * 5
    alone = ["/api/torques", "/api/pattern", "/api/kinematics", "/api/friction", "/api/torques"]
    assert sorted(out["fiveSent"]) == sorted(alone)
    assert [url for url, _ in out["otherSent"]] == ["/api/outputs"]


def test_a_slider_step_sends_one_request_and_draws_the_routes_answers(explorer, page):
    explorer.open()
    posts = []
    page.on("request", lambda r: posts.append((r.url, r.post_data)) if r.method == "POST" else None)
    page.locator("#slider-process-pressure").focus()
    page.keyboard.press("ArrowRight")
    assert explorer.settle()["ok"]
    api = [(url.split("/api/", 1)[1], body) for url, body in posts
           if "/api/" in url and "/api/scene" not in url]
    assert [name for name, _ in api] == ["batch"]
    asked = {r["path"]: r["body"] for r in json.loads(api[0][1])["requests"]}
    assert {"/api/torques", "/api/simulate"} <= set(asked)
    # the headline shows the torques route's own answer for the body sent
    own = page.evaluate("(b) => fetch('/api/torques', {method: 'POST',"
                        " headers: {'Content-Type': 'application/json'},"
                        " body: JSON.stringify(b)}).then((r) => r.json())", asked["/api/torques"])
    assert explorer.readout("spindle") == own["methods"]["exact"]["spindle_torque"]
    page.problems.assert_none()
