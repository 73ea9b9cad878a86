"""A team server in real headless Chromium: the printed token URL logs the browser in, and so does a link
to it on another site; the page, its API calls, the 3D view and its websocket then all carry the cookie."""

from __future__ import annotations

import json
import subprocess
import time
import urllib.request

import pytest
from cmp_explorer.auth import cookie_name
from conftest import ROOT, ExplorerPage, PageProblems

from tests.conftest import EXPLORER, started_at, stop, wait_health


@pytest.fixture(scope="module")
def team_server():
    """``cmp-explorer --host 0.0.0.0`` on a free port: (base URL on 127.0.0.1, token, port)."""
    cmd = [*EXPLORER, "--host", "0.0.0.0", "--port", "0", "--no-browser"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        m = started_at(proc, r"http://127\.0\.0\.1:(\d+)/\?token=([A-Za-z0-9_-]+)")
        base, token = f"http://127.0.0.1:{m.group(1)}", m.group(2)
        wait_health(base, warm=True, proc=proc)  # health is open without the token
        yield base, token, int(m.group(1))
    finally:
        stop(proc, timeout=10)


def scene_connected(base: str, token: str, tab: str) -> bool:
    req = urllib.request.Request(f"{base}/api/scene/{tab}", headers={"Authorization": f"Bearer {token}"})
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.load(r)["connected"]


def wait_for_viewer(page, base: str, token: str) -> None:
    ExplorerPage(page, base).wait_updated(0, timeout=60_000)
    page.locator("#scene-3d").scroll_into_view_if_needed()
    tab = page.evaluate("window.cmpExplorer.scene.tab")
    deadline = time.monotonic() + 60
    while not scene_connected(base, token, tab):  # the viewer's websocket got through with the cookie
        assert time.monotonic() < deadline, "the 3D viewer did not connect"
        time.sleep(0.2)


def test_the_printed_url_logs_in_and_everything_works(browser, team_server):
    base, token, port = team_server
    context = browser.new_context(viewport={"width": 1366, "height": 768})
    try:
        page = context.new_page()
        problems = PageProblems(page)
        page.goto(f"{base}/?token={token}")
        assert page.url == f"{base}/"  # the token is gone from the address bar
        wait_for_viewer(page, base, token)
        cookie = next(c for c in context.cookies() if c["name"] == cookie_name(port))
        assert cookie["value"] == token and cookie["httpOnly"] and cookie["sameSite"] == "Strict"
        assert token not in page.evaluate("document.cookie")  # out of reach of scripts
        problems.assert_none()
    finally:
        context.close()


def test_without_the_token_the_browser_gets_nothing(browser, team_server):
    base, _, _ = team_server
    context = browser.new_context()
    try:
        page = context.new_page()
        r = page.goto(f"{base}/")
        assert r.status == 401 and "access token" in page.content()
    finally:
        context.close()


def test_a_link_from_another_site_logs_in(browser, team_server):
    """A SameSite=Strict cookie set within a navigation another site started is not sent on that
    navigation's redirect; the login page's own refresh brings it along."""
    base, token, _ = team_server
    context = browser.new_context(viewport={"width": 1366, "height": 768})
    try:
        context.route("http://course.example/", lambda route: route.fulfill(
            content_type="text/html", body=f'<a id="go" href="{base}/?token={token}">the explorer</a>'))
        page = context.new_page()
        page.goto("http://course.example/")
        with page.expect_navigation(url=f"{base}/"):
            page.click("#go")
        wait_for_viewer(page, base, token)
        assert page.url == f"{base}/"
    finally:
        context.close()
