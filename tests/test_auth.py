"""Access control of a team server: the token (header, query, cookie), the Host header, the websocket Origin.

Most tests run the ``cmp-explorer`` command itself bound to all interfaces
(``--host 0.0.0.0`` on a free port) and reach it on 127.0.0.1, so that the
checks are seen from a loopback client exactly as from any other.
"""

from __future__ import annotations

import base64
import json
import os
import re
import socket
import subprocess
import time
from pathlib import Path

import httpx
import pytest
import viser
from cmp_explorer.auth import Access, cookie_name, same_origin, split_host
from cmp_explorer.cli import main
from cmp_explorer.main import create_app
from cmp_explorer.security import exposure_warning
from cmp_explorer.settings import Settings
from fastapi.testclient import TestClient
from websockets.sync.client import connect

from tests.conftest import EXPLORER

ROOT = Path(__file__).resolve().parent.parent
PROTOCOL = f"viser-v{viser.__version__}"
TEAM_HOST = "explorer.lab.example"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """A ``python -m cmp_explorer`` process; its first stdout line and its stderr lines up to that point."""

    def __init__(self, *args: str, env: dict[str, str] | None = None):
        self.port = free_port()
        cmd = [*EXPLORER, "--port", str(self.port), "--no-browser", "--no-warmup", *args]
        self.proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     env={**os.environ, **(env or {})})
        self.line = self.proc.stdout.readline()
        self.base = f"http://127.0.0.1:{self.port}"
        for _ in range(200):  # bound before the message; wait until uvicorn answers
            try:
                httpx.get(f"{self.base}/api/health", timeout=2)
                break
            except httpx.TransportError:
                time.sleep(0.05)

    def stop(self) -> str:
        """Stop the server; returns its stderr."""
        self.proc.terminate()
        try:
            _, err = self.proc.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            _, err = self.proc.communicate()
        return err


@pytest.fixture(scope="module")
def team():
    """A team server on all interfaces with a generated token and one allowed host name."""
    server = Server("--host", "0.0.0.0", "--allowed-host", TEAM_HOST)
    m = re.search(rf"http://127\.0\.0\.1:{server.port}/\?token=([A-Za-z0-9_-]+)", server.line)
    assert m, server.line
    server.token = m.group(1)
    yield server
    server.stop()


def get(server, path, **kw):
    return httpx.get(server.base + path, follow_redirects=False, timeout=30, **kw)


def handshake(server, path="/scene/viewer/tab-auth", *, host=None, headers=None) -> int:
    """Status of a websocket handshake sent as raw bytes (every header exactly as given)."""
    lines = [f"GET {path} HTTP/1.1", f"Host: {host or f'127.0.0.1:{server.port}'}", "Upgrade: websocket",
             "Connection: Upgrade", f"Sec-WebSocket-Key: {base64.b64encode(os.urandom(16)).decode()}",
             "Sec-WebSocket-Version: 13", f"Sec-WebSocket-Protocol: {PROTOCOL}"]
    lines += [f"{k}: {v}" for k, v in (headers or {}).items()]
    with socket.create_connection(("127.0.0.1", server.port), timeout=30) as c:
        c.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
        status = c.recv(4096).split(b"\r\n", 1)[0]
    return int(status.split(b" ", 2)[1])


# -- every route class needs the token -----------------------------------------------------------
ROUTES = [("page", "GET", "/"), ("static asset", "GET", "/static/style.css"),
          ("vendor script", "GET", "/vendor/plotly.min.js"), ("API GET", "GET", "/api/parameters"),
          ("API POST", "POST", "/api/torques"), ("docs", "GET", "/docs"), ("OpenAPI", "GET", "/openapi.json"),
          ("viewer page", "GET", "/scene/viewer/tab-auth")]


@pytest.mark.parametrize("kind, method, path", ROUTES, ids=[r[0] for r in ROUTES])
def test_each_route_refuses_no_token_and_a_wrong_one(team, kind, method, path):
    wrong = team.token[:-1] + ("A" if team.token[-1] != "A" else "B")  # same length, one character off
    attempts = [{}, {"headers": {"Authorization": f"Bearer {wrong}"}},
                {"headers": {"Cookie": f"{cookie_name(team.port)}={wrong}"}}, {"params": {"token": wrong}},
                {"headers": {"Authorization": "Basic dXNlcjpwYXNz"}},
                {"headers": {"Cookie": f"cmp_explorer_token_1={team.token}"}}]  # another port's cookie
    for kw in attempts:
        r = httpx.request(method, team.base + path, json={} if method == "POST" else None, timeout=30, **kw)
        assert r.status_code == 401, (path, kw, r.status_code)
        assert "access token" in r.json()["detail"][0]["msg"]
        assert r.headers["www-authenticate"].startswith("Bearer")
        assert r.headers["x-frame-options"] == "SAMEORIGIN"  # the security headers are still there
        assert "access-control-allow-origin" not in r.headers


@pytest.mark.parametrize("kind, method, path", ROUTES, ids=[r[0] for r in ROUTES])
def test_each_route_accepts_the_token_as_header_and_cookie(team, kind, method, path):
    for kw in ({"headers": {"Authorization": f"Bearer {team.token}"}},
               {"headers": {"Cookie": f"other=1; {cookie_name(team.port)}={team.token}"}}):
        r = httpx.request(method, team.base + path, json={} if method == "POST" else None, timeout=60, **kw)
        assert r.status_code == 200, (path, kw, r.status_code, r.text[:200])
        assert "access-control-allow-origin" not in r.headers


def test_a_batch_needs_the_token_and_its_items_are_served_with_it(team):
    body = {"requests": [{"path": "/api/torques", "body": {}}, {"path": "/api/kinematics", "body": {}}]}
    r = httpx.post(f"{team.base}/api/batch", json=body, timeout=60)
    assert r.status_code == 401 and "access token" in r.json()["detail"][0]["msg"]
    r = httpx.post(f"{team.base}/api/batch", json=body, timeout=60,
                   headers={"Authorization": f"Bearer {team.token}"})
    assert r.status_code == 200
    answers = [json.loads(line) for line in r.text.splitlines()]
    assert sorted((a["index"], a["status"]) for a in answers) == [(0, 200), (1, 200)]


def test_the_token_in_an_api_url_is_accepted_as_is(team):
    r = get(team, "/api/parameters", params={"token": team.token})
    assert r.status_code == 200 and "set-cookie" not in r.headers and "process" in r.text
    r = httpx.post(f"{team.base}/api/torques", params={"token": team.token}, json={}, timeout=60)
    assert r.status_code == 200 and "set-cookie" not in r.headers


@pytest.mark.parametrize("path", ["/", "/static/style.css", "/docs", "/scene/viewer/tab-auth"])
def test_the_token_in_a_page_url_sets_the_cookie_and_redirects_to_the_clean_url(team, path):
    r = get(team, path, params={"lesson": "stick-slip", "token": team.token})
    assert r.status_code == 303
    assert r.headers["location"] == f"{path}?lesson=stick-slip"
    cookie = r.headers["set-cookie"]
    name, _, rest = cookie.partition("=")
    assert name == cookie_name(team.port) and rest.split(";")[0] == team.token
    flags = {f.strip().lower() for f in cookie.split(";")[1:]}
    assert {"httponly", "samesite=strict", "path=/"} <= flags
    assert "secure" not in flags  # plain HTTP: a Secure cookie would never come back
    assert r.headers["cache-control"] == "no-store"
    # the browser follows with the cookie and gets the page
    r2 = get(team, r.headers["location"], headers={"Cookie": f"{name}={team.token}"})
    assert r2.status_code == 200


def test_the_cookie_round_trip_of_a_browser_like_client(team):
    with httpx.Client(base_url=team.base, follow_redirects=True, timeout=30) as c:
        r = c.get("/", params={"token": team.token})
        assert r.status_code == 200 and b"CMP Friction Explorer" in r.content
        assert str(r.url) == f"{team.base}/" and len(r.history) == 1
        assert c.get("/api/parameters").status_code == 200  # the cookie alone from now on
        assert c.get("/scene/viewer/tab-auth").status_code == 200
    assert get(team, "/api/parameters").status_code == 401  # a fresh client without it


def test_redirect_stays_on_this_server(team):
    for raw in ("//evil.example/", "/\\evil.example/"):
        with socket.create_connection(("127.0.0.1", team.port), timeout=10) as c:
            c.sendall(f"GET {raw}?token={team.token} HTTP/1.1\r\nHost: 127.0.0.1:{team.port}\r\n"
                      f"Connection: close\r\n\r\n".encode())
            head = c.recv(4096).decode("latin-1")
        location = re.search(r"(?im)^location: (.*)\r$", head).group(1)
        assert head.startswith("HTTP/1.1 303") and location.startswith("/") and location[1] not in "/\\"


def test_a_link_from_another_site_gets_a_page_that_moves_on_by_itself(team):
    # a SameSite=Strict cookie is not sent within a navigation another site started, so a redirect would
    # arrive without it; the page's own refresh is a navigation of this site
    r = get(team, "/", params={"token": team.token}, headers={"Sec-Fetch-Site": "cross-site"})
    assert r.status_code == 200 and "samesite=strict" in r.headers["set-cookie"].lower()
    assert '<meta http-equiv="refresh" content="0; url=/">' in r.text and team.token not in r.text


def test_health_stays_open(team):
    r = get(team, "/api/health")
    assert r.status_code == 200 and r.json()["status"] == "ok"


def test_the_generated_url_is_printed_and_logs_in(team):
    assert len(team.token) >= 40  # token_urlsafe(32)
    assert f"http://127.0.0.1:{team.port}/?token={team.token}" in team.line
    r = get(team, f"/?token={team.token}")
    assert r.status_code == 303 and r.headers["location"] == "/"


def test_two_servers_generate_different_tokens(team):
    other = Server("--host", "0.0.0.0")
    try:
        m = re.search(r"\?token=([A-Za-z0-9_-]+)", other.line)
        assert m and m.group(1) != team.token
        assert get(other, "/api/parameters", headers={"Authorization": f"Bearer {team.token}"}).status_code \
            == 401
    finally:
        err = other.stop()
    assert "warning: bound to all interfaces" in err and "access token" in err


# -- the viewer websocket ---------------------------------------------------------------------
def test_viewer_websocket_needs_the_token(team):
    wrong = "x" * len(team.token)
    assert handshake(team) == 401
    assert handshake(team, headers={"Authorization": f"Bearer {wrong}"}) == 401
    assert handshake(team, headers={"Cookie": f"{cookie_name(team.port)}={wrong}"}) == 401
    assert handshake(team, f"/scene/viewer/tab-auth?token={wrong}") == 401


def test_viewer_websocket_accepts_the_token_each_way(team):
    assert handshake(team, headers={"Authorization": f"Bearer {team.token}"}) == 101
    assert handshake(team, headers={"Cookie": f"{cookie_name(team.port)}={team.token}"}) == 101
    assert handshake(team, f"/scene/viewer/tab-auth?token={team.token}") == 101


def test_cross_origin_websocket_is_refused_even_with_the_token(team):
    auth = {"Cookie": f"{cookie_name(team.port)}={team.token}"}
    for origin in ("http://evil.example.com", "null", f"http://127.0.0.1:{team.port + 1}",
                   f"https://127.0.0.1:{team.port}", f"http://localhost:{team.port}", "not a url"):
        assert handshake(team, headers={**auth, "Origin": origin}) == 403, origin


def test_same_origin_websocket_is_accepted_and_relayed(team):
    uri = f"ws://127.0.0.1:{team.port}/scene/viewer/tab-auth-live"
    with connect(uri, origin=f"http://127.0.0.1:{team.port}", subprotocols=[PROTOCOL], open_timeout=30,
                 additional_headers={"Cookie": f"{cookie_name(team.port)}={team.token}"}) as ws:
        assert ws.subprotocol == PROTOCOL
        assert isinstance(ws.recv(timeout=30), bytes)  # viser's first messages, through the proxy
    # the same origin under another of the server's names
    assert handshake(team, host=f"{TEAM_HOST}:{team.port}",
                     headers={"Origin": f"http://{TEAM_HOST}:{team.port}",
                              "Authorization": f"Bearer {team.token}"}) == 101


# -- the Host header ------------------------------------------------------------------------------
def test_a_bad_host_is_refused_with_a_clear_message(team):
    for host in ("evil.example.com", f"evil.example.com:{team.port}", f"{TEAM_HOST}.evil.example", ""):
        r = get(team, "/api/parameters", headers={"Host": host, "Authorization": f"Bearer {team.token}"})
        assert r.status_code == 400, host
        msg = r.json()["detail"][0]["msg"]
        assert "DNS rebinding" in msg and "--allowed-host" in msg
    assert get(team, "/api/health", headers={"Host": "evil.example.com"}).status_code == 400
    assert handshake(team, host="evil.example.com",
                     headers={"Authorization": f"Bearer {team.token}"}) == 400


def test_a_team_server_answers_to_its_names_and_addresses(team):
    auth = {"Authorization": f"Bearer {team.token}"}
    for host in (TEAM_HOST, f"{TEAM_HOST.upper()}:{team.port}", f"127.0.0.1:{team.port}", "localhost",
                 f"[::1]:{team.port}", f"192.0.2.7:{team.port}", "[2001:db8::1]"):
        assert get(team, "/api/parameters", headers={**auth, "Host": host}).status_code == 200, host


@pytest.fixture(scope="module")
def local():
    """The default app (loopback, no token) under its real address, through the test client."""
    with TestClient(create_app(Settings(warmup=False)), base_url="http://127.0.0.1:8000") as c:
        yield c


def test_a_loopback_server_answers_to_loopback_names_only(local):
    for host in ("127.0.0.1", "127.0.0.1:8000", "localhost", "localhost:8000", "[::1]", "[::1]:8000"):
        assert local.get("/api/parameters", headers={"Host": host}).status_code == 200, host
    for host in ("testserver", "192.0.2.7", "192.0.2.7:8000", "evil.example.com", "127.0.0.1.evil.example",
                 "localhost.evil.example"):
        r = local.get("/api/parameters", headers={"Host": host})
        assert r.status_code == 400, host
        assert "127.0.0.1, [::1], localhost" == r.json()["detail"][0]["allowed"]


def test_a_loopback_server_needs_no_token(local):
    assert local.get("/").status_code == 200 and local.get("/api/parameters").status_code == 200


def test_a_token_given_on_loopback_is_enforced():
    s = Settings(warmup=False, token="classroom-secret", allowed_hosts=("testserver",))
    with TestClient(create_app(s)) as c:
        assert c.get("/api/parameters").status_code == 401
        r = c.get("/api/parameters", headers={"Authorization": "Bearer classroom-secret"})
        assert r.status_code == 200
        assert c.get("/api/health").status_code == 200


def test_token_from_the_environment_is_enforced_and_not_printed():
    server = Server(env={"CMP_EXPLORER_TOKEN": "env-secret-123"})
    try:
        assert "env-secret-123" not in server.line and "?token=" not in server.line
        assert get(server, "/api/parameters").status_code == 401
        assert get(server, "/api/parameters", params={"token": "env-secret-123"}).status_code == 200
    finally:
        server.stop()


# -- opting out, the console, the settings ------------------------------------------------------
def test_no_token_prints_a_loud_warning_and_serves_without_one():
    server = Server("--host", "0.0.0.0", "--no-token")
    try:
        assert "?token=" not in server.line
        assert get(server, "/api/parameters").status_code == 200
        assert get(server, "/api/parameters", headers={"Host": "evil.example.com"}).status_code == 400
        assert handshake(server, headers={"Origin": "http://evil.example.com"}) == 403
    finally:
        err = server.stop()
    assert "WARNING: --no-token" in err and "WITHOUT an access token" in err


def test_token_and_no_token_exclude_each_other(capsys):
    assert main(["--port", "0", "--no-browser", "--token", "abc", "--no-token"]) == 2
    assert "exclude each other" in capsys.readouterr().err


def test_settings_of_access_from_the_environment():
    s = Settings.from_env({"CMP_EXPLORER_TOKEN": "t0k", "CMP_EXPLORER_NO_TOKEN": "no",
                           "CMP_EXPLORER_ALLOWED_HOSTS": " a.example, b.example:80,"})
    assert s.token == "t0k" and s.allowed_hosts == ("a.example", "b.example:80") and s.no_token is False
    a = Access.from_settings(s)
    assert a.host_allowed("B.example:8000") and not a.host_allowed("c.example")


def test_exposed_settings_generate_a_token_and_loopback_ones_do_not():
    assert Access.from_settings(Settings()).token is None
    a = Access.from_settings(Settings(host="0.0.0.0"))
    assert a.generated and len(a.token) >= 40 and a.token != Access.from_settings(Settings(host="::")).token
    assert Access.from_settings(Settings(host="0.0.0.0", no_token=True)).token is None
    assert Access.from_settings(Settings(host="0.0.0.0", token="given")).token == "given"


def test_the_exposure_warning_names_the_token():
    assert "access token" in exposure_warning("0.0.0.0", protected=True)
    assert "no login" in exposure_warning("192.168.1.20")
    assert exposure_warning("127.0.0.1", protected=True) is None


@pytest.mark.parametrize("origin, host, scheme, same", [
    ("http://127.0.0.1:8000", "127.0.0.1:8000", "ws", True),
    ("http://LOCALHOST:8000", "localhost:8000", "ws", True),
    ("http://example.org", "example.org:80", "ws", True),
    ("https://example.org", "example.org", "wss", True),
    ("http://[::1]:8000", "[::1]:8000", "ws", True),
    ("http://127.0.0.1:8001", "127.0.0.1:8000", "ws", False),
    ("https://127.0.0.1:8000", "127.0.0.1:8000", "ws", False),
    ("http://evil.example.com", "127.0.0.1:8000", "ws", False),
    ("null", "127.0.0.1:8000", "ws", False),
    ("http://127.0.0.1:8000.evil.example", "127.0.0.1:8000", "ws", False),
    ("http://127.0.0.1:8000@evil.example", "127.0.0.1:8000", "ws", False),
])
def test_same_origin(origin, host, scheme, same):
    assert same_origin(origin, host, scheme) is same


def test_split_host():
    assert split_host("Example.org:8000") == "example.org" and split_host("[::1]:80") == "[::1]"
    assert split_host("::1") == "[::1]" and split_host("localhost") == "localhost"


# -- viser listens on the loopback interface only ---------------------------------------------------
def listeners(port: int) -> set[str]:
    """Local addresses (hex, as in /proc/net/tcp*) listening on ``port``."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as f:
            for row in f.readlines()[1:]:
                local, state = row.split()[1], row.split()[3]
                addr, hexport = local.split(":")
                if state == "0A" and int(hexport, 16) == port:  # 0A: LISTEN
                    found.add(addr)
    return found


def test_viser_listens_on_loopback_whatever_the_explorer_is_bound_to():
    app = create_app(Settings(host="0.0.0.0", warmup=False))
    try:
        port = app.state.scene.start()
        assert listeners(port) == {"0100007F"}  # 127.0.0.1 and nothing else, no IPv6 wildcard
    finally:
        app.state.scene.close()


# -- viser's own port answers the proxy only ---------------------------------------------------------
def test_viser_port_refuses_pages_and_websockets_that_do_not_come_through_the_proxy():
    from cmp_explorer.scene.guard import PROXY_HEADER
    from websockets.exceptions import InvalidStatus

    app = create_app(Settings(warmup=False))
    manager = app.state.scene
    try:
        port = manager.start()
        for path in ("/", "/index.html", "/tab/x"):  # viser's client page, by any name
            r = httpx.get(f"http://127.0.0.1:{port}{path}", timeout=10)
            assert r.status_code == 403 and "explorer's own address" in r.text
            assert "<script" not in r.text
        for headers in (None, {PROXY_HEADER: "guess"}, {PROXY_HEADER: manager.proxy_key[:-1]}):
            with pytest.raises(InvalidStatus) as exc:
                connect(f"ws://127.0.0.1:{port}/tab/direct", subprotocols=[PROTOCOL], open_timeout=10,
                        additional_headers=headers)
            assert exc.value.response.status_code == 403
        assert manager.find("direct") is None  # no session came of it
        # the key the proxy sends opens it, and a second app's manager has a key of its own
        with connect(f"ws://127.0.0.1:{port}/tab/direct", subprotocols=[PROTOCOL], open_timeout=10,
                     additional_headers={PROXY_HEADER: manager.proxy_key}) as ws:
            assert ws.subprotocol == PROTOCOL
        assert create_app(Settings(warmup=False)).state.scene.proxy_key != manager.proxy_key
    finally:
        manager.close()
