"""Fixtures of the browser tests: a real explorer server and headless Chromium (Playwright, sync API).

The server is the ``cmp-explorer`` command itself (``python -m cmp_explorer --port 0``),
started once per session on a free port with the tests' temporary studies database;
each test gets a fresh page that records console errors and failed requests, and is
closed afterwards.
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import time
from pathlib import Path

import pytest

pytest.importorskip("playwright.sync_api")
from playwright.sync_api import sync_playwright  # noqa: E402

from tests.conftest import EXPLORER, started_at, stop, wait_health

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = os.environ.get("CMP_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync"]


def pytest_collection_modifyitems(items):
    for item in items:
        if "tests/browser" in str(item.fspath):
            item.add_marker(pytest.mark.browser)


def _check_test_database(proc) -> None:
    """Stop unless the server keeps its studies in the tests' temporary database: the one of
    ``CMP_EXPLORER_DATABASE``, which ``tests/conftest.py`` sets before the server is started (and the
    server inherits)."""
    expected = os.environ.get("CMP_EXPLORER_DATABASE", "")
    for _ in range(5):  # the lines after the address: token notes, then the studies database
        line = proc.stdout.readline()
        if line.startswith("Studies are saved in "):
            location = line.removeprefix("Studies are saved in ").strip()
            if not expected.startswith("sqlite:///") or Path(location) != Path(expected.removeprefix("sqlite:///")):
                proc.kill()
                raise RuntimeError(f"the explorer server keeps studies in {location}, not in the tests' "
                                   f"database ({expected or 'CMP_EXPLORER_DATABASE is not set'})")
            return
    proc.kill()
    raise RuntimeError("the explorer server did not say where it keeps the studies")


@pytest.fixture(scope="session")
def server_url():
    """Base URL of an explorer server started for this test session."""
    cmd = [*EXPLORER, "--host", "127.0.0.1", "--port", "0", "--no-browser"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        url = f"http://127.0.0.1:{started_at(proc).group(1)}"
        _check_test_database(proc)
        wait_health(url, warm=True, proc=proc)  # listening, and the kernels compiled
        yield url
    finally:
        stop(proc, timeout=10)


@pytest.fixture(scope="session")
def browser():
    if not Path(CHROMIUM).exists():
        pytest.skip(f"no Chromium at {CHROMIUM}")
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        yield b
        b.close()


class PageProblems:
    """Console errors, uncaught exceptions and failed requests seen by a page."""

    def __init__(self, page):
        self.console: list[str] = []
        self.failed: list[str] = []
        page.on("console", lambda m: self.console.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: self.console.append(f"uncaught: {e}\n{e.stack or ''}"))
        page.on("requestfailed", lambda r: self.failed.append(f"{r.url}: {r.failure}")
                if "net::ERR_ABORTED" not in (r.failure or "") else None)
        page.on("response", lambda r: self.failed.append(f"{r.url}: HTTP {r.status}")
                if r.status >= 400 else None)

    def assert_none(self):
        assert not self.console, f"console errors: {self.console}"
        assert not self.failed, f"failed requests: {self.failed}"


@pytest.fixture
def context(browser):
    ctx = browser.new_context(viewport={"width": 1366, "height": 768}, accept_downloads=True)
    yield ctx
    ctx.close()


@pytest.fixture
def page(context):
    pg = context.new_page()
    pg.problems = PageProblems(pg)
    yield pg
    pg.close()


def wait_until(page, expression: str, arg=None, timeout: float = 30_000) -> None:
    """Poll ``expression`` (a JS function or expression) until it is truthy.

    Not ``page.wait_for_function``: its polling compiles the predicate inside the page, which
    the explorer's Content-Security-Policy (no 'unsafe-eval') rightly refuses.
    """
    deadline = time.monotonic() + timeout / 1000
    while not page.evaluate(expression, arg):
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout:g} ms waiting for {expression}")
        page.wait_for_timeout(40)


class ExplorerPage:
    """The explorer in a page: open it, wait for its update cycles, read what it shows."""

    def __init__(self, page, url: str):
        self.page = page
        self.url = url

    def open(self, query: str = "") -> dict:
        """Load the explorer (with a URL query) and wait for its first complete update."""
        self.page.goto(self.url + "/" + (f"?{query}" if query else ""))
        return self.wait_updated(0)

    def cycle(self) -> int:
        return self.page.evaluate("window.cmpExplorer.last ? window.cmpExplorer.last.cycle : 0")

    def wait_updated(self, after: int, timeout: float = 30_000) -> dict:
        """Wait for an update cycle numbered above ``after`` to finish; returns its record."""
        wait_until(self.page, "n => window.cmpExplorer && window.cmpExplorer.last && "
                   "window.cmpExplorer.last.cycle > n", after, timeout)
        return self.page.evaluate("window.cmpExplorer.last")

    def settle(self, timeout: float = 30_000) -> dict:
        """Wait until an update cycle for the current parameters has finished and the address holds
        them (it is rewritten at most once a second during a run of changes); returns its record."""
        wait_until(self.page, "() => { const e = window.cmpExplorer; return Boolean(e && e.last &&"
                   " e.stateKey && e.last.params === e.stateKey() && !e.app.urlTimer); }", None, timeout)
        return self.page.evaluate("window.cmpExplorer.last")

    def wait_until(self, expression: str, arg=None, timeout: float = 30_000) -> None:
        wait_until(self.page, expression, arg, timeout)

    def readout(self, name: str) -> float:
        """SI value behind a headline number (spindle, drive, mu, ratio)."""
        return float(self.page.get_attribute(f"#readout-{name}", "data-si"))

    def state(self) -> dict:
        return self.page.evaluate("JSON.parse(JSON.stringify(window.cmpExplorer.state.params))")


@pytest.fixture
def explorer(page, server_url) -> ExplorerPage:
    return ExplorerPage(page, server_url)


#: The screen sizes every layout is checked at: a phone, a laptop, a projector [CSS px].
SIZES = {"phone": (390, 844), "laptop": (1366, 768), "projector": (1920, 1080)}


@pytest.fixture
def blank(page, server_url):
    """A page on the explorer's origin that runs nothing of the explorer itself."""
    page.goto(server_url + "/api/health")
    return page


def run(page, body: str, arg=None):
    """Evaluate ``body`` (the inside of an async strict-mode function of ``arg``) in the page."""
    return page.evaluate(f"async (arg) => {{ 'use strict'; {body} }}", arg)


def block_outside(page, base_url: str) -> list[str]:
    """Abort every request of ``page`` that does not go to ``base_url``; returns the list of those aborted."""
    blocked: list[str] = []

    def route(r):
        if r.request.url.startswith(base_url) or r.request.url.startswith(("data:", "blob:")):
            r.continue_()
        else:
            blocked.append(r.request.url)
            r.abort()

    page.route("**/*", route)
    return blocked


def no_sideways_overflow(page) -> bool:
    """Whether nothing sticks out of the viewport sideways."""
    return page.evaluate("document.documentElement.scrollWidth <= innerWidth")


def _js_fmt(x: float, digits: int) -> str:
    """``fmt(x, digits)`` of static/format.js."""
    if x == 0:
        return "0"
    if abs(x) >= 1e6 or abs(x) < 1e-4:
        mantissa, exponent = f"{x:.{digits - 1}e}".split("e")
        mantissa = re.sub(r"\.?0+$", "", mantissa) if "." in mantissa else mantissa
        e = int(exponent)
        return f"{mantissa}e{'+' if e >= 0 else '-'}{abs(e)}"
    y = float(f"{x:.{digits}g}")
    return str(int(y)) if y.is_integer() else repr(y)


def lesson_text(text: str, system: str = "eng") -> str:
    """What the page shows for a lesson's ``text`` (static/lesson_text.js): one line, each
    ``{{value unit}}`` in the units of ``system`` ("eng" or "si")."""
    from cmp_explorer.lessons import QUANTITY_TAG

    from cmpmodel import PARAMETERS, units

    specs = list(PARAMETERS)
    labels = {"1": "", "um": "µm"}

    def one(m: re.Match) -> str:
        value, unit, path = float(m[1]), m[2], m[3]
        quantity = units.quantity_of(unit)
        si = next(u for u, (q, f) in units.UNITS.items() if q == quantity and f == 1.0)
        if system == "si":
            target = si
        elif path:
            target = next(s.display_unit for s in specs if s.path == path)
        elif any(s.display_unit == unit for s in specs):
            target = unit
        else:
            target = next((s.display_unit for s in specs if s.unit == si), unit)
        x = units.convert(value, unit, target)
        whole = math.floor(math.log10(abs(x))) + 1 if abs(x) >= 1 else 0
        return f"{_js_fmt(x, min(max(4, whole), 6))} {labels.get(target, target)}".strip()

    return QUANTITY_TAG.sub(one, re.sub(r"\s*\n\s*", " ", text))
