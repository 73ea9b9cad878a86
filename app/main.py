"""Assemble the explorer: the API under ``/api``, the UI at ``/``, plotly.js from the plotly package.

``uvicorn cmp_explorer.main:app`` serves it; ``cmp-explorer`` (:mod:`app.cli`) does the
same with a port check and a browser. Nothing here computes physics.
"""

from __future__ import annotations

import asyncio
import time
from contextlib import asynccontextmanager
from pathlib import Path

import plotly
from fastapi import APIRouter, Depends, FastAPI
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles

from . import api_docs, auth, resources, security, viser_proxy
from .api import errors, limits
from .api.routes import (
    batch,
    conditioning,
    friction,
    health,
    integrals,
    jobs,
    kinematics,
    lessons,
    monitor,
    outputs,
    parameters,
    pattern,
    presets,
    scene,
    sensitivity,
    simulate,
    studies,
    sweep,
    torques,
    units,
)
from .api.warm import kernels_for
from .jobs import JobRunner
from .settings import Settings, get_settings
from .studies import StudyStore, database_url
from .warmup import Warmup

#: plotly.js as shipped inside the installed plotly Python package (no CDN).
PLOTLY_JS = Path(plotly.__file__).resolve().parent / "package_data" / "plotly.min.js"

#: One router per resource, mounted under /api. A request is matched against the routes in this
#: order, a regular expression each: the batch and the model routes a slider step asks for come
#: first (matching /api/simulate after the 30 routes before it cost more than half a millisecond).
API_ROUTERS = [batch.router, torques.router, simulate.router, conditioning.router, kinematics.router,
               friction.router, integrals.router, pattern.router, scene.router, parameters.router,
               presets.router, units.router, lessons.router, monitor.router, studies.router, outputs.router,
               sweep.router, sensitivity.router, jobs.router, health.router]


class ServerTiming(security.ResponseStartMiddleware):
    """ASGI middleware: a ``Server-Timing: app;dur=<ms>`` header with the time to the response start
    (parsing, computing, serializing), for the benchmarks and the browser's network panel."""

    def editor(self, scope):
        """Adds the time [ms] from the request's arrival to its response start."""
        t0 = time.perf_counter()

        def timed(message):
            ms = (time.perf_counter() - t0) * 1e3
            return {**message, "headers": [*message.get("headers", []),
                                           (b"server-timing", f"app;dur={ms:.3f}".encode())]}

        return timed


def create_app(settings: Settings | None = None, *, engine=None) -> FastAPI:
    """The FastAPI application for ``settings`` (default: :func:`app.settings.get_settings`).

    ``engine`` is where the jobs of ``/api/jobs`` compute: a :class:`cmpmodel.engine.Engine`
    shared by all jobs, or a factory making one per job (:class:`app.jobs.JobRunner`); default
    the local thread pool.
    """
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        app.state.studies.open()  # schema created or upgraded before the first request
        app.state.jobs.open()
        if settings.warmup:
            app.state.warmup.start()
        else:
            app.state.warmup.skip()
        yield
        await asyncio.to_thread(app.state.jobs.close)  # cancels the jobs and waits for them to stop
        app.state.scene.close()
        app.state.studies.close()

    app = FastAPI(
        title="CMP Friction Explorer",
        summary="Wafer/pad friction in linear CMP after Yi (2005): torques, E integrals, "
                "conditioning, STI pattern and time series.",
        version=resources.version(), lifespan=lifespan, docs_url=None, redoc_url=None)
    app.state.settings = settings
    app.state.warmup = Warmup()
    app.state.studies = StudyStore(database_url(settings.database), settings.max_study_bytes)
    app.state.jobs = JobRunner(settings, engine)
    app.state.engine = engine  # where the synchronous sweeps and studies compute too (None: here)
    errors.install(app)
    app.add_middleware(ServerTiming)
    app.add_middleware(security.BodySizeLimit, **limits.body_size_limits(settings))
    auth.install(app, settings)  # outside the body limit: no body is read without the token
    app.add_middleware(security.SecurityHeaders)
    app.add_middleware(security.HeadAsGet)
    limits.install_openapi(app)

    # every API request is validated against this app's limits (app.api.limits)
    api = APIRouter(prefix="/api", dependencies=[Depends(limits.app_limits)])
    for router in API_ROUTERS:  # model routes wait for the kernels they need (first start)
        api.include_router(router, dependencies=kernels_for(router.prefix))
    app.include_router(api)
    viser_proxy.install(app)
    api_docs.install(app)  # /docs with Swagger UI from the fastapi-offline package

    static_dir = Path(settings.static_dir)
    app.mount("/static", StaticFiles(directory=static_dir), name="static")

    @app.get("/", include_in_schema=False)
    def index() -> FileResponse:
        return FileResponse(static_dir / "index.html", headers={"Cache-Control": "no-cache"})

    @app.get("/favicon.ico", include_in_schema=False)
    def favicon() -> FileResponse:
        return FileResponse(static_dir / "favicon.svg", media_type="image/svg+xml")

    @app.get("/vendor/plotly.min.js", include_in_schema=False)
    def plotly_js() -> FileResponse:
        return FileResponse(PLOTLY_JS, media_type="text/javascript",
                            headers={"Cache-Control": "public, max-age=86400"})

    return app


#: The application with the settings of the environment (``uvicorn cmp_explorer.main:app``).
app = create_app()
