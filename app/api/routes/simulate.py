"""``POST /api/simulate``: spindle and roller torque time series of a setting or a recipe (eqs. 19-34)."""

from __future__ import annotations

from fastapi import APIRouter, Request
from pydantic import BaseModel

from cmpmodel.simulate import UNITS as SIMULATION_UNITS
from cmpmodel.simulate import simulate as run_simulation

from ...schemas import SimulateRequest, SimulationOptions
from ..deps import model_errors, params_from
from ..errors import InputError, error_item
from ..limits import AppLimits, schema_with_limits
from ..responses import SI_CSV, CsvQuery, FormatQuery, csv_response, json_response

router = APIRouter(prefix="/simulate", tags=["simulate"])

#: The terms each total is the sum of (SimulationResult: total = base + conditioning + pattern + noise).
PARTS = {name: [f"{name}_{p}" for p in ("base", "conditioning", "pattern", "noise")]
         for name in ("spindle_torque", "roller_torque")}


class SimulationResult(BaseModel):
    t: list[float]
    series: dict[str, list[float]]
    parts: dict[str, list[str]]
    units: dict[str, str]
    friction: str
    dt: float
    duration: float
    samples: int


@router.post("", response_model=SimulationResult, summary="Torque time series of a setting or a recipe")
def simulate_run(request: Request, limits: AppLimits, body: SimulateRequest | None = None,
                 fmt: FormatQuery = "json", csv_opts: CsvQuery = SI_CSV):
    """Spindle and roller torque over time with their parts: the base torque (exact steady, or the
    dynamic LuGre model from rest), the conditioning term dM lambda (eqs. 19, 22), the pattern term
    of eq. (34) and sensor noise; with the factors lambda_s, lambda_r, lambda_p, the step height
    and the settings per sample. Without a recipe the process settings run for ``duration``
    (default 60 s at dt = 0.05 s). The linear belt tool only. A run of more than ``heavy_samples``
    samples counts against ``max_heavy_requests`` (429 beyond) until its answer has been sent."""
    body = body or SimulateRequest()
    params = params_from(body)
    sim = body.simulation
    duration = sum(s.duration for s in sim.recipe) if sim.recipe else sim.duration
    limits.check_samples("simulation", sim.dt, duration)
    if sim.series is not None:
        unknown = [n for n in sim.series if n not in SIMULATION_UNITS or n == "t"]
        if unknown:
            raise InputError([error_item(["simulation", "series"], f"simulation.series: unknown series "
                                         f"{unknown[0]!r}", unknown[0],
                                         "names among "
                                         + ", ".join(n for n in SIMULATION_UNITS if n != "t"))])
    recipe = [s.model_dump() for s in sim.recipe] if sim.recipe else None
    with limits.heavy(request, int(duration / sim.dt) + 1) as slot:
        with model_errors(body, options="simulation"):
            result = run_simulation(params, duration=sim.duration, dt=sim.dt, friction=sim.friction,
                                    recipe=recipe, noise=sim.noise, seed=sim.seed)
        names = [n for n in result.series_names if n != "t" and (sim.series is None or n in sim.series)]
        if fmt == "csv":
            return slot.keep(csv_response({"t": result.t, **{n: getattr(result, n) for n in names}},
                                          result.units, "simulation.csv", csv_opts))
        return slot.keep(json_response({
            "t": result.t, "series": {n: getattr(result, n) for n in names},
            "parts": {k: [p for p in v if p in names] for k, v in PARTS.items()},
            "units": {n: result.units[n] for n in ("t", *names)}, "friction": result.friction,
            "dt": result.dt, "duration": result.duration, "samples": int(result.t.size)}))


@router.get("/options", summary="The options of a time series, as JSON Schema")
def simulation_options(request: Request) -> dict:
    """The JSON Schema of the ``simulation`` group of ``POST /api/simulate``: defaults, bounds (from
    the running server's settings) and choices, so a form offers what the server accepts."""
    return schema_with_limits(SimulationOptions, request.app.state.settings)
