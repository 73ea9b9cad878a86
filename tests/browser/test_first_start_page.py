"""A page opened during the first start (numba's cache empty): it says it is preparing the model, then
draws its plots, with no error shown and none in the console."""

from __future__ import annotations

import os
import re
import subprocess

import pytest
from conftest import ExplorerPage

from tests.conftest import EXPLORER, started_at, stop, wait_health

pytestmark = pytest.mark.browser


@pytest.fixture
def cold_url(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba-cache")}
    proc = subprocess.Popen([*EXPLORER, "--port", "0", "--no-browser"], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        url = f"http://127.0.0.1:{started_at(proc).group(1)}"
        wait_health(url, timeout=60, proc=proc)  # until it listens (the kernels are still compiling)
        yield url
    finally:
        stop(proc)


def test_the_page_says_it_is_preparing_the_model_then_draws(page, cold_url):
    explorer = ExplorerPage(page, cold_url)
    page.goto(cold_url + "/")
    notice = page.locator("#warmup-notice")
    notice.wait_for(state="visible", timeout=30_000)
    assert re.search(r"Preparing the model \(first start, about \d+ s\)", notice.inner_text())
    explorer.wait_updated(0, timeout=600_000)  # the kernels compile: minutes on a busy 2-core machine
    explorer.wait_until("() => !document.getElementById('warmup-notice')", timeout=600_000)
    assert page.locator("#global-error").is_hidden()
    page.problems.assert_none()
