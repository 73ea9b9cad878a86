"""Shared fixtures: the in-process API client, test artifacts (test-artifacts/ at the repository root).

The tests never touch the user's own studies: before any app is created, the
default database (``platformdirs.user_data_dir``) and ``CMP_EXPLORER_DATABASE``
(read by servers started as subprocesses) point into a temporary folder.
"""

from __future__ import annotations

import atexit
import contextlib
import json
import os
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.request

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
#: The command that starts the explorer server (``cmp-explorer``) in a subprocess.
EXPLORER = (sys.executable, "-m", "cmp_explorer")
ARTIFACTS = ROOT / "test-artifacts"

#: Stands in for the user's data folder during the tests.
DATA_HOME = pathlib.Path(tempfile.mkdtemp(prefix="cmp-explorer-tests-"))
atexit.register(shutil.rmtree, DATA_HOME, ignore_errors=True)
os.environ["XDG_DATA_HOME"] = str(DATA_HOME)
os.environ["CMP_EXPLORER_DATABASE"] = f"sqlite:///{DATA_HOME / 'cmp-explorer' / 'studies.sqlite3'}"

import cmp_explorer.studies.db as _studies_db  # noqa: E402 (after the environment above)

_studies_db.user_data_dir = lambda appname, appauthor=None: str(DATA_HOME / appname)


def started_at(proc, pattern: str = r"http://127\.0\.0\.1:(\d+)/") -> re.Match:
    """The match of ``pattern`` in the first line an explorer subprocess printed (its address).

    Fails with everything the process printed when the line is not its address.
    """
    line = proc.stdout.readline()
    m = re.search(pattern, line)
    if not m:
        proc.kill()
        raise AssertionError(f"the explorer did not start: {line!r} {proc.stdout.read()}")
    return m


def wait_health(base: str, *, warm: bool = False, timeout: float = 900.0, proc=None) -> dict:
    """Poll ``GET base/api/health`` until it answers (with ``warm``: until it reports the kernels compiled).

    A cold numba cache compiles every kernel first, minutes on a busy 2-core machine: hence the long
    default. Returns the last health document; fails when ``timeout`` passes or ``proc`` exits first.
    """
    deadline = time.monotonic() + timeout
    while True:
        try:
            with urllib.request.urlopen(f"{base}/api/health", timeout=5) as r:
                health = json.load(r)
            if health["warm"] or not warm:
                return health
        except OSError:
            pass
        if time.monotonic() > deadline or (proc is not None and proc.poll() is not None):
            raise AssertionError(f"the explorer at {base} did not become {'warm' if warm else 'ready'}")
        time.sleep(0.1)


def stop(proc, timeout: float = 60.0) -> None:
    """SIGTERM a server subprocess; kill it if it has not exited after ``timeout`` seconds."""
    proc.terminate()
    try:
        proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def make_app(**settings):
    """The real application for in-process tests: no warm-up (kernels compile on first use) and the
    ``Host: testserver`` of FastAPI's TestClient accepted; ``settings`` override the rest."""
    from cmp_explorer.main import create_app
    from cmp_explorer.settings import Settings

    return create_app(Settings(**{"allowed_hosts": ("testserver",), "warmup": False, **settings}))


@contextlib.contextmanager
def api_client(**settings):
    """A TestClient of :func:`make_app` (``settings`` as there); a server error comes back as its 500."""
    from fastapi.testclient import TestClient

    with TestClient(make_app(**settings), raise_server_exceptions=False) as c:
        yield c


@pytest.fixture(scope="module")
def client():
    """The client of the default application, shared by the tests of a module."""
    with api_client() as c:
        yield c


@pytest.fixture(scope="session")
def artifacts_dir() -> pathlib.Path:
    ARTIFACTS.mkdir(exist_ok=True)
    return ARTIFACTS


#: Environment variable with the URL of a PostgreSQL database the studies tests may use
#: (``postgresql+psycopg://user:password@host/db``); each test works in a schema of its own.
POSTGRES_ENV = "CMP_EXPLORER_TEST_POSTGRES_URL"


@pytest.fixture(params=["sqlite", "postgresql"])
def database_url(request, tmp_path):
    """URL of an empty studies database: a SQLite file in ``tmp_path``, then a fresh schema of the
    PostgreSQL database of :data:`POSTGRES_ENV` (dropped afterwards)."""
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'studies.sqlite3'}"
        return
    base = os.environ.get(POSTGRES_ENV, "").strip()
    if not base:
        pytest.skip(f"{POSTGRES_ENV} is not set, so there is no PostgreSQL server to test against")
    import uuid

    import sqlalchemy as sa

    schema = f"test_{uuid.uuid4().hex[:12]}"
    admin = sa.create_engine(base)
    with admin.begin() as conn:
        conn.exec_driver_sql(f"CREATE SCHEMA {schema}")
    try:
        url = sa.make_url(base).update_query_dict({"options": f"-csearch_path={schema}"})
        yield url.render_as_string(hide_password=False)
    finally:
        with admin.begin() as conn:
            conn.exec_driver_sql(f"DROP SCHEMA {schema} CASCADE")
        admin.dispose()


def steady_torques_at(truth, conds):
    """Exact steady roller and spindle torques [N·m] of ``truth`` (a ``Params``) at each condition
    ``(pressure, pad_speed, carrier_speed)`` of ``conds``: two arrays."""
    import numpy as np

    from cmpmodel import torque

    mr, ms = [], []
    for p, v, w in conds:
        at = truth.updated({"process": {"pressure": p, "pad_speed": v, "carrier_speed": w}})
        st = torque.steady_torques(at)
        mr.append(st.roller_torque)
        ms.append(st.spindle_torque)
    return np.array(mr), np.array(ms)
