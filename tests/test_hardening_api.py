"""What the API suggests is accepted, GETs create no state, HEAD works, a tab has one live viewer, and
large exports are streamed with the same bytes."""

from __future__ import annotations

import re
import time

import numpy as np
import pytest
from cmp_explorer.api.responses import csv_chunks, csv_text, json_chunks
from cmp_explorer.viser_proxy import REPLACED_CODE

from cmpmodel import Params, conditioning
from cmpmodel import monitor as mon
from tests.conftest import api_client
from tests.test_scene import PROTOCOL, _camera_message


def _suggested_number(allowed: str) -> float:
    m = re.search(r"(?:>=|at most(?: about)?)\s*([\d,.eE+-]+)", allowed)
    assert m, allowed
    return float(m.group(1).replace(",", ""))


# -- suggested values are accepted ----------------------------------------------------------------
@pytest.mark.parametrize("duration", [3600.0, 3599.0, 3599.5, 1000.0, 7.3])
def test_the_suggested_dt_of_a_run_is_accepted(client, duration):
    r = client.post("/api/simulate", json={"simulation": {"duration": duration, "dt": duration / 250_000}})
    assert r.status_code == 422
    item = r.json()["detail"][0]
    assert item["field"] == "simulation.dt"
    dt = _suggested_number(item["allowed"])
    body = {"simulation": {"duration": duration, "dt": dt, "series": ["spindle_torque"]}}
    ok = client.post("/api/simulate", json=body)
    assert ok.status_code == 200, ok.text[:500]
    assert ok.json()["samples"] <= 200_001


def test_the_suggested_dt_of_a_synthetic_log_is_accepted(client):
    r = client.post("/api/monitor/synthesize", json={"synthesis": {"duration": 3600, "dt": 0.01}})
    assert r.status_code == 422
    dt = _suggested_number(r.json()["detail"][0]["allowed"])
    assert dt == pytest.approx(0.018)
    ok = client.post("/api/monitor/synthesize?format=csv", json={"synthesis": {"duration": 3600, "dt": dt}})
    assert ok.status_code == 200, ok.text[:500]


def test_the_suggested_coverage_sweeps_are_accepted():
    # the limit just below the work of 505 sweeps: an estimate proportional to the sweeps says 505
    limit = conditioning.coverage_work(Params(), n_sweeps=505, n_xi=60, n_y=40) * (1 - 1e-6)
    with api_client(max_coverage_work=int(limit)) as c:
        window = {"coverage": True, "coverage_xi": 60, "coverage_y": 40, "points": 50}
        r = c.post("/api/conditioning", json={"window": {**window, "coverage_sweeps": 2000}})
        assert r.status_code == 422, r.text[:500]
        item = r.json()["detail"][0]
        assert item["field"] == "window.coverage_sweeps"
        sweeps = int(_suggested_number(item["allowed"]))
        assert 400 < sweeps < 505
        ok = c.post("/api/conditioning", json={"window": {**window, "coverage_sweeps": sweeps}})
        assert ok.status_code == 200, ok.text[:500][:500]


def test_the_body_limit_of_a_csv_upload_names_what_the_csv_check_accepts():
    limit = 4096
    row = "0.{i:04d},1.0,1.0,30000,1.0,1.0,{pad}\n"
    header = ",".join(mon.CSV_COLUMNS) + ",note\n"
    with api_client(max_csv_bytes=limit) as c:
        too_big = header + "".join(row.format(i=i, pad="x") for i in range(1, 3000))
        r = c.post("/api/monitor/analyze", content=too_big, headers={"Content-Type": "text/csv"})
        assert r.status_code == 413
        allowed = _suggested_number(r.json()["detail"][0]["allowed"])
        assert allowed == limit
        text = header + "".join(row.format(i=i, pad="") for i in range(1, 60))
        text += "0.9999,1.0,1.0,30000,1.0,1.0," + "x" * (limit - len(text) - 30) + "\n"
        text = text.encode()
        assert len(text) <= allowed
        ok = c.post("/api/monitor/analyze", content=text, headers={"Content-Type": "text/csv"})
        assert ok.status_code == 200, ok.text[:500][:500]


# -- GET creates nothing --------------------------------------------------------------------------
def test_reading_the_state_of_unknown_tabs_creates_no_sessions(client):
    manager = client.app.state.scene
    before = set(manager.sessions)
    for i in range(100):  # more than the limit of 64 open 3D views
        s = client.get(f"/api/scene/probe-{i}")
        assert s.status_code == 200
        assert s.json()["tab"] == f"probe-{i}" and not s.json()["connected"] and s.json()["connects"] == 0
        assert client.get(f"/api/scene/probe-{i}/nodes").json()["nodes"] == {}
    assert set(manager.sessions) == before
    pushed = client.put("/api/scene/probe-put", json={"view": {"color_by": "force"}})
    assert pushed.status_code == 200  # a push still creates the tab's session
    assert client.get("/api/scene/probe-put").json()["view"]["color_by"] == "force"


# -- HEAD -----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("path", ["/", "/api/health", "/api/parameters", "/static/app.js"])
def test_head_answers_like_get_without_a_body(client, path):
    get = client.get(path)
    head = client.head(path)
    assert get.status_code == head.status_code == 200
    assert head.content == b""
    assert head.headers["content-type"] == get.headers["content-type"]
    assert head.headers.get("content-length") == get.headers.get("content-length")


# -- one live viewer per tab ------------------------------------------------------------------------------
def test_a_second_viewer_of_a_tab_closes_the_first_with_a_reason(client):
    """Two real websocket clients of one tab on a real server: the older one is closed with a reason,
    the newer one is served."""
    import json
    import subprocess
    import urllib.request

    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    from tests.conftest import EXPLORER, ROOT, started_at, stop, wait_health

    proc = subprocess.Popen([*EXPLORER, "--port", "0", "--no-browser", "--no-warmup"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        port = started_at(proc).group(1)
        base, tab = f"http://127.0.0.1:{port}", "tab-twice"
        wait_health(base, timeout=60, proc=proc)

        def status() -> dict:
            with urllib.request.urlopen(f"{base}/api/scene/{tab}", timeout=10) as r:
                return json.load(r)

        url = f"ws://127.0.0.1:{port}/scene/viewer/{tab}"
        deadline = time.monotonic() + 120
        with connect(url, subprotocols=[PROTOCOL], open_timeout=60) as first:
            first.send(_camera_message())
            while not status()["connected"]:
                assert time.monotonic() < deadline
                time.sleep(0.05)
            connects = status()["connects"]
            with connect(url, subprotocols=[PROTOCOL], open_timeout=60) as second:
                second.send(_camera_message())
                with pytest.raises(ConnectionClosed) as closed:
                    while True:  # what was on its way, then the close
                        first.recv(timeout=max(1.0, deadline - time.monotonic()))
                assert closed.value.rcvd is not None and closed.value.rcvd.code == REPLACED_CODE
                assert "opened again" in closed.value.rcvd.reason
                while status()["connects"] == connects:
                    assert time.monotonic() < deadline
                    time.sleep(0.05)
                assert status()["connected"]
                assert len(second.recv(timeout=60)) > 0  # the newer viewer is served
    finally:
        stop(proc, timeout=30)
    assert b"replaced=e.code===%d" % REPLACED_CODE in client.get(f"/scene/viewer/{tab}",
                                                                headers={"Accept-Encoding": ""}).content


# -- streamed exports: the same bytes ---------------------------------------------------------------------
def test_streamed_csv_and_json_are_the_bytes_of_the_whole_documents():
    rng = np.random.default_rng(3)
    cols = {"t": np.arange(10_001) * 0.1, "a": rng.normal(size=10_001), "flag": rng.random(10_001) > 0.5}
    cols["a"][[3, 5000]] = [np.nan, np.inf]
    assert b"".join(csv_chunks(cols, {"t": "s"}, block=777)) == csv_text(cols, {"t": "s"}).encode()
    from cmp_explorer.api.responses import FastJSONResponse

    doc = {"t": cols["t"], "series": {"a": cols["a"], "b": [1.0, None]}, "n": 3, "units": {"t": "s"}}
    assert b"".join(json_chunks(doc)) == FastJSONResponse(doc).body


def test_the_streamed_synthetic_log_is_what_write_csv_writes(client):
    body = {"synthesis": {"duration": 100, "dt": 0.01, "sensor": {"spindle": False}}}
    r = client.post("/api/monitor/synthesize?format=csv", json=body)
    assert r.status_code == 200
    log = mon.read_csv(r.content)
    assert log.size == 10_001
    assert r.text == mon.write_csv(log)
