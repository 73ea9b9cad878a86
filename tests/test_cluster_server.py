"""The server on a Dask cluster (``cmp-explorer --dask-scheduler``): the same answers, computed by the
cluster's workers; a scheduler that cannot be reached at start is a clear message and exit status 1."""

from __future__ import annotations

import json
import socket
import subprocess
import urllib.request

import pytest

from tests.conftest import EXPLORER, ROOT, api_client, started_at, stop, wait_health

distributed = pytest.importorskip("distributed")

SWEEP = {"sweep": {"vary": {"process.pad_speed": [0.5, 1.0, 2.0], "process.pressure": [1e4, 2e4]},
                   "outputs": ["spindle_torque", "roller_torque"]}}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def post(base: str, path: str, body) -> dict:
    req = urllib.request.Request(base + path, data=json.dumps(body).encode(),
                                 headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=300) as r:
        return json.load(r)


def test_an_unreachable_scheduler_at_start_is_a_message_and_exit_1():
    address = f"tcp://127.0.0.1:{free_port()}"
    r = subprocess.run([*EXPLORER, "--port", "0", "--no-browser", "--no-warmup", "--dask-scheduler", address],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 1
    assert f"cannot reach the Dask scheduler at {address}" in r.stderr


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=None) as c, distributed.Client(c) as client:
        yield c, client


def test_a_server_on_a_cluster_answers_identically_and_the_cluster_computes(cluster):
    c, client = cluster
    proc = subprocess.Popen([*EXPLORER, "--port", "0", "--no-browser", "--no-warmup",
                             "--dask-scheduler", c.scheduler_address], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        base = f"http://127.0.0.1:{started_at(proc).group(1)}"
        wait_health(base, timeout=30, proc=proc)
        before = client.run_on_scheduler(lambda dask_scheduler: dask_scheduler.transition_counter)
        remote = post(base, "/api/sweep", SWEEP)
        after = client.run_on_scheduler(lambda dask_scheduler: dask_scheduler.transition_counter)
        assert after > before  # the scheduler ran the sweep's tasks
        with api_client() as local:
            here = local.post("/api/sweep", json=SWEEP).json()
        assert remote["columns"] == here["columns"] and remote["shape"] == here["shape"] == [3, 2]
    finally:
        stop(proc)
