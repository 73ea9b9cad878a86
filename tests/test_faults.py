"""Faults: a taken port, SIGTERM, a computation that fails, a dropped 3D-view websocket."""

from __future__ import annotations

import json
import re
import signal
import socket
import subprocess
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from tests.conftest import EXPLORER

ROOT = Path(__file__).resolve().parent.parent


def start_server(*extra: str) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([*EXPLORER, "--port", "0", "--no-browser", "--no-warmup",
                             "--log-level", "info", *extra], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    m = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
    assert m, line
    base = f"http://127.0.0.1:{m.group(1)}"
    for _ in range(400):
        try:
            with urllib.request.urlopen(f"{base}/api/health", timeout=2) as r:
                assert json.load(r)["status"] == "ok"
            return proc, base
        except OSError:
            time.sleep(0.05)
    proc.kill()
    raise RuntimeError("server did not come up")


def test_port_in_use_exits_nonzero_with_a_message():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        r = subprocess.run([*EXPLORER, "--port", str(port), "--no-browser", "--no-warmup"],
                           cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 1
    assert f"port {port} on 127.0.0.1 is already in use" in r.stderr and "--port" in r.stderr
    assert "Traceback" not in r.stderr


def test_sigterm_shuts_down_cleanly():
    proc, base = start_server()
    try:
        req = urllib.request.Request(f"{base}/api/torques", data=b"{}",
                                     headers={"Content-Type": "application/json"})
        with urllib.request.urlopen(req, timeout=10) as r:
            assert r.status == 200
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=20)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "Traceback" not in err and "Error" not in err, err
    assert "Shutting down" in err or "Finished server process" in err, err
    assert took < 20
    with pytest.raises(OSError):  # the port is released
        urllib.request.urlopen(f"{base}/api/health", timeout=2)


def test_sigterm_during_a_running_request_still_exits_cleanly():
    proc, base = start_server()
    try:
        import threading

        result = {}

        def heavy():
            body = json.dumps({"simulation": {"duration": 600, "dt": 0.01}}).encode()
            req = urllib.request.Request(f"{base}/api/simulate", data=body,
                                         headers={"Content-Type": "application/json"})
            try:
                with urllib.request.urlopen(req, timeout=60) as r:
                    result["status"] = r.status
            except Exception as exc:  # the server may close the connection while shutting down
                result["error"] = exc

        t = threading.Thread(target=heavy)
        t.start()
        time.sleep(0.3)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=60)
        t.join(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "Traceback" not in err, err


# -- a failure inside one computation -------------------------------------------------
def test_a_failing_model_function_gives_an_error_with_a_message_and_the_server_stays_healthy(
        client, monkeypatch):
    from cmpmodel import torque

    def broken(*args, **kwargs):
        raise RuntimeError("kernel exploded")

    monkeypatch.setattr(torque, "steady_torques", broken)
    r = client.post("/api/torques", json={})
    assert r.status_code == 500
    (item,) = r.json()["detail"]
    assert "internal error" in item["msg"] and "RuntimeError" in item["msg"]
    assert "kernel exploded" not in r.text  # no internals leak to the client
    assert r.headers["x-content-type-options"] == "nosniff"
    # other routes, and the same route once fixed, still work
    assert client.get("/api/health").json()["status"] == "ok"
    assert client.post("/api/friction", json={}).status_code == 200
    monkeypatch.undo()
    assert client.post("/api/torques", json={}).status_code == 200


def test_a_parameter_error_inside_a_computation_is_a_422_naming_the_field(client, monkeypatch):
    from cmpmodel import integrals
    from cmpmodel.errors import ParameterError

    def refuse(*args, **kwargs):
        raise ParameterError("wafer.radius", "got 0.15; allowed: a different one", value=0.15,
                             allowed="a different one")

    monkeypatch.setattr(integrals, "e_integrals", refuse)
    r = client.post("/api/integrals/map", json={})
    assert r.status_code == 422
    (item,) = r.json()["detail"]
    assert item["field"] == "wafer.radius" and item["allowed"]
    assert item["msg"] == "wafer.radius: got 0.15; allowed: a different one"
    monkeypatch.undo()
    assert client.post("/api/integrals/map", json={}).status_code == 200


def test_another_value_error_inside_a_computation_is_a_422_of_the_body(client, monkeypatch):
    """A ValueError that is no ParameterError names no field: its message is not read for one."""
    from cmpmodel import integrals

    def refuse(*args, **kwargs):
        raise ValueError("wafer.radius: got 0.15; allowed: a different one")

    monkeypatch.setattr(integrals, "e_integrals", refuse)
    r = client.post("/api/integrals/map", json={})
    assert r.status_code == 422
    (item,) = r.json()["detail"]
    assert item["field"] == "" and item["loc"] == ["body"]
    assert item["msg"] == "wafer.radius: got 0.15; allowed: a different one"


def test_viser_websocket_drop_and_reconnect():
    """The 3D view's websocket through the explorer port: dropped by the server, a new one connects."""
    pytest.importorskip("websockets")
    import viser
    from cmp_explorer.viser_proxy import SUBPROTOCOL_PREFIX
    from websockets.sync.client import connect

    proc, base = start_server()
    ws_url = base.replace("http", "ws") + "/scene/viewer/faulttab"
    proto = f"{SUBPROTOCOL_PREFIX}{viser.__version__}"
    try:
        first = connect(ws_url, subprotocols=[proto], open_timeout=30)
        first.recv(timeout=30)  # the scene starts streaming
        req = urllib.request.Request(f"{base}/api/scene/faulttab/connection", method="DELETE")
        with urllib.request.urlopen(req, timeout=30) as r:
            assert json.load(r)["closed"] == 1
        from websockets.exceptions import ConnectionClosed

        with pytest.raises(ConnectionClosed):  # the server closed it
            while True:
                first.recv(timeout=10)
        # the proxy accepts only once its own new connection to viser is up, with viser's subprotocol
        second = connect(ws_url, subprotocols=[proto], open_timeout=30)
        assert second.subprotocol == proto
        second.close()
        with urllib.request.urlopen(f"{base}/api/health", timeout=10) as r:
            assert json.load(r)["status"] == "ok"
    finally:
        proc.terminate()
        proc.wait(timeout=20)
