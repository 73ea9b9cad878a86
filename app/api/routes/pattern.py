"""``POST /api/pattern``: STI step height, contact fraction and pattern factor over time (Section V)."""

from __future__ import annotations

import numpy as np
from fastapi import APIRouter
from pydantic import BaseModel

from cmpmodel import pattern
from cmpmodel.outputs import units_of

from ...schemas import PatternRequest
from ..deps import model_errors, params_from
from ..responses import SI_CSV, CsvQuery, FastJSONResponse, FormatQuery, csv_response

router = APIRouter(prefix="/pattern", tags=["pattern"])

UNITS = units_of("t", "step_height", "contact_fraction", "pattern_factor", "torque_factor",
                "average_pressure", "contact_time", "planarization_time", "time_constant")
_SERIES = ("step_height", "contact_fraction", "pattern_factor", "torque_factor", "average_pressure")


class PatternResult(BaseModel):
    t: list[float]
    step_height: list[float]
    contact_fraction: list[float]
    pattern_factor: list[float]
    torque_factor: list[float]
    average_pressure: list[float]
    contact_time: float
    planarization_time: float
    time_constant: float
    units: dict[str, str]


@router.post("", response_model=PatternResult, summary="STI step height and pattern factor (Fig. 13)")
def pattern_series(body: PatternRequest | None = None, fmt: FormatQuery = "json",
                   csv_opts: CsvQuery = SI_CSV):
    """Step height h(t) (eqs. 25, 29), contact fraction a_c(t) (eqs. 26-27, 30-31), pattern factor
    lambda_p = 1/a_c (eqs. 28, 32), the torque factor lambda_p^(n-1) of eq. (34) and the average
    pressure p lambda_p (eq. 33). Default window: 1.5 × the time to 99 % contact."""
    body = body or PatternRequest()
    params = params_from(body)
    with model_errors(body):
        t_plan = pattern.planarization_time(params)
        tau = params.time_constant
        duration = body.window.duration
        if duration is None:
            duration = 1.5 * t_plan if t_plan > 0 else 5.0 * tau
        t = np.linspace(0.0, duration, body.window.points)
        out = {"t": t, "step_height": pattern.step_height(t, params),
               "contact_fraction": pattern.contact_fraction(t, params),
               "pattern_factor": pattern.pattern_factor(t, params),
               "torque_factor": pattern.torque_factor(t, params),
               "average_pressure": pattern.average_pressure(t, params)}
        scalars = {"contact_time": pattern.contact_time(params), "planarization_time": t_plan,
                   "time_constant": tau}
    if fmt == "csv":
        return csv_response(out, UNITS, "pattern.csv", csv_opts)
    return FastJSONResponse({**out, **scalars, "units": UNITS})
