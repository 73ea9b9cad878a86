"""The first start after an install: numba's cache is empty, and a page opened at once must get no error.

The server is started with ``NUMBA_CACHE_DIR`` pointing at an empty folder, so
every kernel compiles during the warm-up. Every request the page makes when it
opens (and each model route's default request) is sent at once, concurrently:
each must answer 200 (waiting for the kernels it needs), and ``/api/health``
must report the warm-up's progress meanwhile.
"""

from __future__ import annotations

import json
import subprocess
import urllib.request
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from tests.conftest import EXPLORER, started_at, stop, wait_health

ROOT = Path(__file__).resolve().parent.parent

#: (path, body) of what the page asks at load (static/app.js sources) plus every default model request
PAGE_REQUESTS = [
    ("/api/parameters", None), ("/api/units", None), ("/api/presets", None), ("/api/lessons", None),
    ("/api/torques", {}), ("/api/integrals/map", {"wafer": {"radius": 0.15}}),
    ("/api/friction", {"curve": {"points": 160}}), ("/api/kinematics", {"field": {"grid": 41}}),
    ("/api/simulate", {"simulation": {"duration": 30, "dt": 0.1}}),
    ("/api/conditioning", {"window": {"points": 600, "coverage": False, "exact": False}}),
    ("/api/conditioning", {}), ("/api/pattern", {}),
]


def fetch(base: str, path: str, body) -> tuple[int, str]:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(base + path, data=data, headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=600) as r:
            return r.status, ""
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read().decode(errors="replace")[:400]


@pytest.fixture
def cold_server(tmp_path):
    env = {**__import__("os").environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba-cache")}
    proc = subprocess.Popen([*EXPLORER, "--port", "0", "--no-browser"], cwd=tmp_path,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        base = f"http://127.0.0.1:{started_at(proc).group(1)}"
        wait_health(base, timeout=30, proc=proc)
        yield base
    finally:
        stop(proc, timeout=30)


def test_every_request_of_a_page_opened_at_the_first_start_answers_200(cold_server):
    with urllib.request.urlopen(f"{cold_server}/api/health", timeout=10) as r:
        health = json.load(r)
    assert health["warm"] is False and health["pending"], health  # really compiling: the cache is empty
    assert health["estimated_seconds_left"] > 0
    with ThreadPoolExecutor(len(PAGE_REQUESTS)) as pool:
        results = list(pool.map(lambda pb: fetch(cold_server, *pb), PAGE_REQUESTS))
    failed = [(p, s, text) for (p, _), (s, text) in zip(PAGE_REQUESTS, results) if s != 200]
    assert not failed, failed
