"""A save that got its 201 survives ``kill -9`` of the server: a burst of concurrent saves to a real
``cmp-explorer`` process on a SQLite file (and on PostgreSQL), the process killed in the middle, then
the database checked."""

from __future__ import annotations

import http.client
import json
import os
import random
import re
import signal
import sqlite3
import subprocess
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import sqlalchemy as sa

from tests.conftest import EXPLORER

ROOT = Path(__file__).resolve().parent.parent
#: Threads saving at once, and the acknowledged saves after which the server is killed.
WRITERS = 8
KILL_AFTER = 60


def start_server(*extra: str) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([*EXPLORER, "--port", "0", "--no-browser", "--no-warmup",
                             *extra], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    m = re.search(r"http://127\.0\.0\.1:(\d+)/", proc.stdout.readline())
    assert m, "no URL printed"
    base = f"http://127.0.0.1:{m.group(1)}"
    for _ in range(400):
        try:
            with urllib.request.urlopen(f"{base}/api/health", timeout=2):
                return proc, base
        except OSError:
            time.sleep(0.05)
    proc.kill()
    raise RuntimeError("server did not come up")


def post_study(base: str, name: str, state: dict) -> str:
    body = json.dumps({"name": name, "state": state}).encode()
    req = urllib.request.Request(f"{base}/api/studies", data=body,
                                 headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=30) as r:
        assert r.status == 201
        return json.load(r)["id"]


def test_acknowledged_saves_survive_kill_9(database_url):
    proc, base = start_server("--database", database_url)
    acknowledged: dict[str, dict] = {}
    failures: list[BaseException] = []
    lock = threading.Lock()
    enough = threading.Event()

    def writer(k: int) -> None:
        rng = random.Random(k)
        for i in range(10_000):
            # a few thousand floats of full precision, as pinned snapshots carry
            state = {"writer": k, "i": i, "pinned": [{"t": [rng.uniform(-1e3, 1e3) for _ in range(2000)]}],
                     "name": f"säve {k}/{i}"}
            try:
                study_id = post_study(base, f"burst {k}-{i}", state)
            # the server is gone: before the answer, or between its headers and its body (IncompleteRead:
            # the client never learnt the id, so the save was not acknowledged)
            except (OSError, urllib.error.URLError, http.client.HTTPException) as exc:
                with lock:
                    failures.append(exc)
                return
            with lock:
                acknowledged[study_id] = state
                if len(acknowledged) >= KILL_AFTER:
                    enough.set()

    threads = [threading.Thread(target=writer, args=(k,)) for k in range(WRITERS)]
    try:
        for t in threads:
            t.start()
        assert enough.wait(timeout=120), f"only {len(acknowledged)} saves in 120 s"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        for t in threads:
            t.join(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate()
    assert proc.returncode == -signal.SIGKILL
    assert not any(t.is_alive() for t in threads)
    # every writer was still saving when the server died
    assert len(failures) == WRITERS and len(acknowledged) >= KILL_AFTER

    if database_url.startswith("sqlite"):
        conn = sqlite3.connect(sa.make_url(database_url).database)  # recovers the WAL left behind
        try:
            assert conn.execute("PRAGMA integrity_check").fetchall() == [("ok",)]
        finally:
            conn.close()
    engine = sa.create_engine(database_url)
    try:
        with engine.connect() as conn:
            rows = dict(conn.exec_driver_sql("SELECT id, state FROM studies").all())
            versions = set(conn.exec_driver_sql("SELECT version FROM studies").scalars())
    finally:
        engine.dispose()
    missing = set(acknowledged) - set(rows)
    assert not missing, f"{len(missing)} of {len(acknowledged)} acknowledged saves are lost"
    for study_id, state in acknowledged.items():
        assert json.loads(rows[study_id]) == state
    assert versions == {1}
