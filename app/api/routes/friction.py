"""``POST /api/friction``: Stribeck curve g, h and its tangent, and the |v_r| range on the wafer.

In the Sommerfeld lubrication mode the curve also carries its Sommerfeld-number axis, the wafer's
band of So and the bounds of the boundary, mixed and hydrodynamic regimes (docs/MODEL.md §2.1).
"""

from __future__ import annotations

import math

import numpy as np
from fastapi import APIRouter
from pydantic import BaseModel, Field

from cmpmodel import friction, kinematics
from cmpmodel.outputs import units_of

from ...schemas import FrictionRequest
from ..deps import model_errors, params_from
from ..responses import SI_CSV, CsvQuery, FastJSONResponse, FormatQuery, csv_response

router = APIRouter(prefix="/friction", tags=["friction"])

UNITS = units_of("speed", "g", "h", "linear", "c0", "c1", "linearization_speed", "speed_range",
                "stribeck_velocity", "sigma2", "sommerfeld", "sommerfeld_range", "linearization_sommerfeld")


class LubricationRegime(BaseModel):
    """One lubrication regime as a range of the Sommerfeld number So [-] (docs/MODEL.md §2.1)."""

    name: str = Field(description="boundary, mixed or hydrodynamic")
    sommerfeld_min: float = Field(description="smallest So of the regime [-]")
    sommerfeld_max: float | None = Field(description="largest So of the regime [-]; null: no upper bound")


class FrictionResult(BaseModel):
    lubrication: str
    speed: list[float]
    g: list[float]
    h: list[float]
    linear: list[float]
    c0: float
    c1: float
    linearization_speed: float
    speed_range: tuple[float, float]
    stribeck_velocity: float = Field(description="Stribeck velocity at the wafer pressure [m/s] (the "
                                                 "effective v_s = So_s p delta/eta in the Sommerfeld mode)")
    sigma2: float = Field(description="viscous coefficient at the wafer pressure [s/m] (k_h eta/(p delta) "
                                      "in the Sommerfeld mode)")
    sommerfeld: list[float] | None = Field(description="So of every curve point [-]; null in the velocity "
                                                       "mode")
    sommerfeld_range: tuple[float, float] | None = Field(
        description="smallest and largest So on the wafer at the operating point [-]; null in the velocity "
                    "mode")
    linearization_sommerfeld: float | None = Field(description="So at the linearization speed [-]")
    regimes: list[LubricationRegime] | None = Field(
        description="non-empty lubrication regimes in order of So; null in the velocity mode")
    units: dict[str, str]


def _regimes(f) -> list[dict]:
    """Boundary, mixed and hydrodynamic regimes as So ranges, leaving out the empty ones."""
    b = friction.lubrication_regimes(f)
    so_b, so_h = b["boundary_mixed"], b["mixed_hydrodynamic"]
    out = [{"name": "boundary", "sommerfeld_min": 0.0, "sommerfeld_max": so_b}]
    if so_h is None or so_h > so_b:
        out.append({"name": "mixed", "sommerfeld_min": so_b, "sommerfeld_max": so_h})
    if so_h is not None:
        out.append({"name": "hydrodynamic", "sommerfeld_min": so_h, "sommerfeld_max": None})
    return out


@router.post("", response_model=FrictionResult, summary="Stribeck curve and the sliding speeds on the wafer")
def stribeck_curve(body: FrictionRequest | None = None, fmt: FormatQuery = "json",
                   csv_opts: CsvQuery = SI_CSV):
    """g (eq. 4), the steady coefficient h = g/theta + sigma2 v, its tangent c0 + c1 v at the pad
    speed under the wafer center (eq. 6), on log-spaced sliding speeds from v_s/100 up to
    ``curve.speed_max`` (default: the power of ten above 1.25 × max(largest |v_r| on the wafer, 10 v_s));
    ``speed_range`` is the smallest and largest |v_r| on the wafer (eq. 1).

    Sommerfeld mode (``friction.lubrication = "sommerfeld"``): v_s and sigma2 are those of the law at
    the wafer pressure p (``friction.velocity_law``), and the axis is laid out in So = eta v/(p delta)
    (from So_s/100 to the power of ten above 1.25 × max(largest So on the wafer, 10 So_s)), so that
    it stays put while p and the speeds move; ``sommerfeld`` is So at every curve point,
    ``sommerfeld_range`` the wafer's So band and ``regimes`` the boundary, mixed and hydrodynamic
    ranges of ``cmpmodel.friction.lubrication_regimes``."""
    body = body or FrictionRequest()
    params = params_from(body)
    f, v = params.friction, params.sliding_speed
    p = params.process.pressure  # the Sommerfeld lubrication mode needs it
    somm = f.lubrication == "sommerfeld"
    with model_errors(body):
        # every tool kind is a relative rotation at |omega'| with the pad sliding at v' under the center
        lo, hi = kinematics.speed_range(v, abs(params.relative_spin), params.wafer.radius)
        vs, s2 = friction.velocity_law(f, p)
        if somm:  # So = v / V(p): lay the axis out in So, then map it to speeds at this pressure
            v_ref = vs / f.stribeck_sommerfeld  # V(p) = p delta / eta [m/s]
            top_so = body.curve.speed_max / v_ref if body.curve.speed_max else \
                10.0 ** math.ceil(math.log10(1.25 * max(hi / v_ref, 10.0 * f.stribeck_sommerfeld)))
            top = top_so * v_ref
        else:
            # a power of ten: the curve stays put while the operating speeds move within a decade
            top = body.curve.speed_max or 10.0 ** math.ceil(math.log10(1.25 * max(hi, 10.0 * vs)))
        bottom = min(vs / 100.0, top / 1e3)
        speed = np.geomspace(bottom, top, body.curve.points)
        g = friction.stribeck(speed, f, p)
        h = friction.steady_coefficient(speed, f, p)
        c0, c1 = friction.linearize(v, f, p)
        so = friction.sommerfeld_number(speed, p, f) if somm else None
    linear = c0 + c1 * speed  # eq. (6)
    if fmt == "csv":
        cols = {"speed": speed, "g": g, "h": h, "linear": linear}
        if somm:
            cols = {"speed": speed, "sommerfeld": so, "g": g, "h": h, "linear": linear}
        return csv_response(cols, {k: UNITS[k] for k in cols}, "stribeck.csv", csv_opts)
    out = {"lubrication": f.lubrication, "speed": speed, "g": g, "h": h, "linear": linear, "c0": c0, "c1": c1,
           "linearization_speed": v, "speed_range": [lo, hi], "stribeck_velocity": vs, "sigma2": s2,
           "sommerfeld": None, "sommerfeld_range": None, "linearization_sommerfeld": None, "regimes": None,
           "units": UNITS}
    if somm:
        so_lo, so_hi, so_v = (float(x) for x in friction.sommerfeld_number([lo, hi, v], p, f))
        out.update(sommerfeld=so, sommerfeld_range=[so_lo, so_hi], linearization_sommerfeld=so_v,
                   regimes=_regimes(f))
    return FastJSONResponse(out)
