"""Settings of the explorer server: one object for host, port, request limits and the database.

Values come from the defaults below, overridden by environment variables
``CMP_EXPLORER_<NAME>`` (e.g. ``CMP_EXPLORER_PORT=8080``), overridden in turn
by command-line options of ``cmp-explorer``.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from . import resources


@dataclass(frozen=True)
class Settings:
    """Server configuration and the limits that keep one request from hogging the server."""

    #: Interface the server binds to.
    host: str = "127.0.0.1"
    #: TCP port of the UI, the API and the docs.
    port: int = 8000
    #: Open the UI in a web browser once the server listens.
    open_browser: bool = True
    #: Compile the numba kernels in a background thread at start-up.
    warmup: bool = True
    #: Folder of the browser UI (index.html, CSS, JS modules, favicon).
    static_dir: Path = field(default_factory=resources.static_dir)
    #: Largest number of points per axis of a map grid (E-integral maps, coverage maps, fields).
    max_grid_count: int = 400
    #: Largest number of time steps of one simulation (duration / dt).
    max_simulation_steps: int = 200_000
    #: Longest simulated duration [s].
    max_duration: float = 3600.0
    #: Largest number of samples of a time series (conditioning, pattern) or a curve.
    max_series_points: int = 20_000
    #: Largest number of steps of a recipe.
    max_recipe_steps: int = 100
    #: Largest request body [bytes] (JSON parameter sets and recipes are a few kB).
    max_body_bytes: int = 1_048_576
    #: Largest uploaded CSV of the monitor [bytes] (the request-body limit under /api/monitor).
    max_csv_bytes: int = 8_388_608
    #: Largest coverage-map work: grid points x belt laps x trail pieces per lap (about 3 ns each).
    max_coverage_work: int = 1_000_000_000
    #: Largest state of one saved study [bytes of JSON] (the request-body limit under /api/studies).
    max_study_bytes: int = 16_777_216
    #: Database of the saved studies: a SQLAlchemy URL (``sqlite:///path/file.sqlite3``,
    #: ``postgresql+psycopg://user:password@host/db``); empty means the SQLite file
    #: ``studies.sqlite3`` in the user's data folder (see :mod:`app.studies.db`).
    database: str = ""
    #: Longest computation of the exact conditioned-region torques of one request [s]; it runs in
    #: chunks of samples and stops with a 422 once this is exceeded.
    max_exact_seconds: float = 5.0
    #: Access token every request needs (see :mod:`app.auth`); empty: none on a loopback bind, a
    #: generated one on any other.
    token: str = ""
    #: Serve a non-loopback bind without a token (explicit opt-out).
    no_token: bool = False
    #: Longest wait for the complete headers of a request, from the connection's opening or its last
    #: response [s]; the connection is closed then.
    header_timeout: float = 10.0
    #: Longest idle time of a kept-alive connection between two requests [s].
    keep_alive_timeout: float = 5.0
    #: Longest time a response may make no progress (a client that stopped reading) [s]; it is aborted.
    write_timeout: float = 30.0
    #: Longest time spent reading and discarding the rest of an upload answered early (a 413) [s].
    drain_timeout: float = 5.0
    #: Longest wait for running requests at shutdown (SIGTERM, Ctrl+C) [s]; they are cancelled then.
    shutdown_timeout: float = 10.0
    #: Most open connections; beyond them a new connection gets a 503 at once. Never more than half the
    #: file descriptors the process may still open (see :func:`app.server.connection_budget`).
    max_connections: int = 1000
    #: Most heavy requests (more than ``heavy_samples`` samples: long runs, their exports) computed or
    #: streamed at once; one more gets a 429.
    max_heavy_requests: int = 4
    #: Samples beyond which a simulation, a synthetic log or an analysed log is a heavy request.
    heavy_samples: int = 20_000
    #: Host names the server answers to besides localhost (the Host header; comma-separated in the
    #: environment).
    allowed_hosts: tuple[str, ...] = ()
    #: Address of a Dask scheduler (``tcp://host:8786``) the sweeps, sensitivity studies and jobs run
    #: on; empty: on this machine (see :mod:`app.cluster`).
    dask_scheduler: str = ""
    #: Largest number of operating points of one sweep (/api/sweep).
    max_sweep_points: int = 40_000
    #: Largest base sample size N of a Sobol' analysis (/api/sensitivity); a power of 2.
    max_sobol_samples: int = 4096
    #: Longest computation of one sweep or sensitivity analysis [s]; its chunks of points stop
    #: starting once this is exceeded, and the request gets a 422.
    max_sweep_seconds: float = 30.0
    #: Jobs (/api/jobs) computed at once, each on a thread of the server's job pool; later ones queue.
    max_running_jobs: int = 2
    #: Jobs that may wait for a free place beyond the running ones; one more is refused with a 429.
    max_queued_jobs: int = 16
    #: How long the result of a finished job is kept [s]; it is dropped afterwards (a 404 then).
    job_result_seconds: float = 3600.0
    #: Longest computation of one job [s]: its chunks of points stop starting once this is exceeded
    #: and the job fails. Jobs are not bound by max_sweep_seconds: that is what they are for.
    max_job_seconds: float = 3600.0

    @classmethod
    def from_env(cls, environ: dict[str, str] | None = None, **overrides) -> Settings:
        """Defaults, then ``CMP_EXPLORER_*`` environment variables, then ``overrides``."""
        environ = os.environ if environ is None else environ
        values = {}
        for f in dataclasses.fields(cls):
            raw = environ.get(f"CMP_EXPLORER_{f.name.upper()}")
            if raw is None:
                continue
            default = f.default_factory() if f.default is dataclasses.MISSING else f.default
            values[f.name] = _parse(f.name, raw, default)
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)


def _parse(name: str, raw: str, default):
    if isinstance(default, bool):
        if raw.lower() in ("1", "true", "yes", "on"):
            return True
        if raw.lower() in ("0", "false", "no", "off"):
            return False
        raise ValueError(f"CMP_EXPLORER_{name.upper()}: expected true or false, got {raw!r}")
    if isinstance(default, Path):
        return Path(raw)
    if isinstance(default, tuple):
        return tuple(part.strip() for part in raw.split(",") if part.strip())
    try:
        return type(default)(raw)
    except ValueError:
        raise ValueError(f"CMP_EXPLORER_{name.upper()}: expected {type(default).__name__}, "
                         f"got {raw!r}") from None


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The process-wide settings (read once from the environment)."""
    return Settings.from_env()
