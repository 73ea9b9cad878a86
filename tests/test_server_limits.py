"""The server against clients that hold it: idle and half-open connections beyond the descriptor limit,
a client that never reads its response, an oversized upload sent at once, HEAD requests.

Each test runs ``python -m cmp_explorer`` in a subprocess (the limits live in the real server, not in the ASGI
app), with small timeouts from the environment.
"""

from __future__ import annotations

import json
import os
import re
import resource
import signal
import socket
import subprocess
import tempfile
import time
import urllib.error
import urllib.request
from pathlib import Path

from tests.conftest import EXPLORER, wait_health

ROOT = Path(__file__).resolve().parent.parent


class Served:
    """``python -m cmp_explorer`` on a free port, stderr to a file (a pipe nobody reads could block it)."""

    def __init__(self, env: dict[str, str] | None = None, nofile: int | None = None):
        self.err_file = tempfile.TemporaryFile(mode="w+")
        limit = (lambda: resource.setrlimit(resource.RLIMIT_NOFILE, (nofile, nofile))) if nofile else None
        self.proc = subprocess.Popen(
            [*EXPLORER, "--port", "0", "--no-browser", "--no-warmup",
             "--log-level", "info"], cwd=ROOT, stdout=subprocess.PIPE, stderr=self.err_file, text=True,
            env={**os.environ, **(env or {})}, preexec_fn=limit)
        line = self.proc.stdout.readline()
        m = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
        assert m, line + self.stderr()
        self.port = int(m.group(1))
        self.base = f"http://127.0.0.1:{self.port}"
        try:
            wait_health(self.base, timeout=20, proc=self.proc)
        except AssertionError:
            self.close()
            raise AssertionError("server did not come up: " + self.stderr()) from None

    def stderr(self) -> str:
        self.err_file.seek(0)
        return self.err_file.read()

    def stderr_size(self) -> int:
        return os.fstat(self.err_file.fileno()).st_size

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=30)
        self.proc.stdout.close()

    def __enter__(self) -> Served:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
        self.err_file.close()


def _status(base: str, path: str = "/api/health", timeout: float = 3.0) -> int:
    try:
        with urllib.request.urlopen(f"{base}{path}", timeout=timeout) as r:
            return r.status
    except urllib.error.HTTPError as exc:
        return exc.code


def _vm(pid: int, key: str) -> int:
    """A ``/proc/<pid>/status`` memory figure [kB]."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1])
    raise KeyError(key)


# -- connections held open ------------------------------------------------------------------------
def test_half_open_connections_beyond_the_descriptor_limit_do_not_lock_clients_out():
    with Served({"CMP_EXPLORER_HEADER_TIMEOUT": "2"}, nofile=256) as srv:
        held = []
        try:
            for _ in range(600):  # more than the server may open files; headers never finished
                s = socket.create_connection(("127.0.0.1", srv.port), timeout=5)
                s.sendall(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n")
                held.append(s)
            t0 = time.monotonic()
            first = _status(srv.base, timeout=3)  # a fresh client is answered at once: 200 or a quick 503
            assert first in (200, 503)
            assert time.monotonic() - t0 < 3
            status = first
            while status != 200 and time.monotonic() - t0 < 10:  # the held ones time out after 2 s
                time.sleep(0.2)
                status = _status(srv.base, timeout=3)
            assert status == 200, f"no 200 within {time.monotonic() - t0:.1f} s"
            # the held connections were closed by the server, each with a 408 or a 503
            answered = 0
            for s in held[:50] + held[-50:]:
                s.settimeout(5)
                data = b""
                try:
                    while chunk := s.recv(4096):
                        data += chunk
                except OSError:
                    pass
                answered += data.startswith((b"HTTP/1.1 408", b"HTTP/1.1 503"))
            assert answered >= 90, answered
        finally:
            for s in held:
                s.close()
        assert srv.stderr_size() < 20_000, srv.stderr()[-2000:]


def test_a_slow_client_cannot_hold_a_connection_with_unfinished_headers():
    with Served({"CMP_EXPLORER_HEADER_TIMEOUT": "1.5"}) as srv:
        s = socket.create_connection(("127.0.0.1", srv.port), timeout=10)
        t0 = time.monotonic()
        try:
            for part in (b"GET /api/health HTTP/1.1\r\n", b"Host: 127.0.0.1\r\n", b"X-A: 1\r\n"):
                s.sendall(part)  # a header line every half second, never the blank line
                time.sleep(0.5)
            data = s.recv(4096)
        finally:
            s.close()
        took = time.monotonic() - t0
        assert data.startswith(b"HTTP/1.1 408"), data
        assert b"header_timeout" in data
        assert 1.2 < took < 5


# -- a client that never reads ----------------------------------------------------------------------
LARGE_CSV = json.dumps({"simulation": {"duration": 3600, "dt": 0.02, "friction": "steady"}}).encode()


def _request_and_never_read(port: int) -> socket.socket:
    s = socket.create_connection(("127.0.0.1", port), timeout=10)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    s.sendall(b"POST /api/simulate?format=csv HTTP/1.1\r\nHost: 127.0.0.1\r\n"
              b"Content-Type: application/json\r\nContent-Length: %d\r\n\r\n%s" % (len(LARGE_CSV), LARGE_CSV))
    return s


def test_sigterm_exits_despite_a_client_that_never_reads():
    env = {"CMP_EXPLORER_SHUTDOWN_TIMEOUT": "2", "CMP_EXPLORER_WRITE_TIMEOUT": "600"}
    with Served(env) as srv:
        s = _request_and_never_read(srv.port)
        try:
            time.sleep(4)  # the run is computed and its answer is being written
            t0 = time.monotonic()
            srv.proc.send_signal(signal.SIGTERM)
            srv.proc.wait(timeout=30)
            took = time.monotonic() - t0
        finally:
            s.close()
        assert srv.proc.returncode == 0, srv.stderr()
        assert took < 10, took
        assert "Traceback" not in srv.stderr()


def test_a_response_without_write_progress_is_aborted():
    with Served({"CMP_EXPLORER_WRITE_TIMEOUT": "2"}) as srv:
        s = _request_and_never_read(srv.port)
        try:
            time.sleep(8)  # computed, written until the buffers are full, then no progress for 2 s
            s.settimeout(10)
            data = b""
            try:
                while chunk := s.recv(1 << 16):
                    data += chunk
            except OSError:  # a reset: the server aborted
                pass
        finally:
            s.close()
        assert data.startswith(b"HTTP/1.1 200"), data[:200]
        assert not data.endswith(b"0\r\n\r\n")  # cut short: the chunked body never ended
        assert len(data) < 5_000_000
        assert _status(srv.base) == 200


# -- an oversized upload sent without waiting ---------------------------------------------------------
def test_an_oversized_upload_sent_at_once_reads_the_413():
    with Served() as srv:
        body = b"{" + b" " * (3 * 1024 * 1024) + b"}"  # over max_body_bytes (1 MiB)
        s = socket.create_connection(("127.0.0.1", srv.port), timeout=20)
        try:
            s.sendall(b"POST /api/torques HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                      b"Content-Length: %d\r\n\r\n" % len(body) + body)
            data = b""
            while chunk := s.recv(65536):
                data += chunk
        finally:
            s.close()
        head, _, payload = data.partition(b"\r\n\r\n")
        assert head.startswith(b"HTTP/1.1 413"), data[:300]
        assert "max_body_bytes" in json.loads(payload)["detail"][0]["msg"]


# -- HEAD ------------------------------------------------------------------------------------------------
def test_head_is_answered_like_get_without_a_body():
    with Served() as srv:
        for path in ("/", "/api/health"):
            get = urllib.request.urlopen(f"{srv.base}{path}", timeout=5)
            body = get.read()
            head = urllib.request.urlopen(urllib.request.Request(f"{srv.base}{path}", method="HEAD"),
                                          timeout=5)
            assert head.status == 200
            assert head.read() == b""
            assert head.headers["content-type"] == get.headers["content-type"]
            assert int(head.headers["content-length"]) == len(body)


# -- exports -------------------------------------------------------------------------------------------
MAX_DYNAMIC = {"simulation": {"duration": 3600, "dt": 0.018, "friction": "dynamic"}}


def _post(base: str, path: str, body: dict, timeout: float = 600) -> tuple[int, int]:
    """Status and size of the answer, read in blocks."""
    req = urllib.request.Request(f"{base}{path}", data=json.dumps(body).encode(),
                                 headers={"Content-Type": "application/json"})
    size = 0
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            while chunk := r.read(1 << 20):
                size += len(chunk)
            return r.status, size
    except urllib.error.HTTPError as exc:
        return exc.code, len(exc.read())


def test_the_largest_export_is_streamed_within_150_mb_of_peak_memory():
    with Served() as srv:
        small = {"simulation": {"duration": 600, "dt": 0.05, "friction": "dynamic"}}
        assert _post(srv.base, "/api/simulate?format=csv", small)[0] == 200  # kernels compiled
        before = _vm(srv.proc.pid, "VmHWM")
        status, size = _post(srv.base, "/api/simulate?format=csv", MAX_DYNAMIC)
        growth = (_vm(srv.proc.pid, "VmHWM") - before) / 1024
        assert status == 200 and size > 55e6  # 200,001 rows of every series
        assert growth <= 150, f"peak RSS grew by {growth:.0f} MB"


def test_heavy_requests_beyond_the_limit_get_a_429_naming_it():
    with Served({"CMP_EXPLORER_MAX_HEAVY_REQUESTS": "1", "CMP_EXPLORER_HEAVY_SAMPLES": "50000"}) as srv:
        holder = _request_and_never_read(srv.port)  # 180,001 samples, answer being sent: holds the slot
        try:
            time.sleep(4)
            heavy = json.dumps({"simulation": {"duration": 600, "dt": 0.01}}).encode()
            req = urllib.request.Request(f"{srv.base}/api/simulate", data=heavy,
                                         headers={"Content-Type": "application/json"})
            try:
                urllib.request.urlopen(req, timeout=60)
                raise AssertionError("a second heavy request was served")
            except urllib.error.HTTPError as exc:
                assert exc.code == 429
                item = json.load(exc)["detail"][0]
            assert "max_heavy_requests" in item["msg"] and "50,000 samples" in item["allowed"]
            light = {"simulation": {"duration": 60, "dt": 0.05}}
            assert _post(srv.base, "/api/simulate", light)[0] == 200  # 1,201 samples: not heavy
        finally:
            holder.close()  # the client leaves: its slot is free again
        deadline = time.monotonic() + 20
        while _post(srv.base, "/api/simulate", {"simulation": {"duration": 600, "dt": 0.01}})[0] != 200:
            assert time.monotonic() < deadline, "the slot of a client that left was never freed"
            time.sleep(0.5)
