"""``POST /api/integrals/map``: E_s and E_r over a pad-speed × carrier-speed grid (Fig. 7)."""

from __future__ import annotations

import numpy as np
from fastapi import APIRouter
from pydantic import BaseModel

from cmpmodel import integrals
from cmpmodel.outputs import units_of

from ...schemas import MapRequest
from ..deps import model_errors, params_from
from ..errors import InputError, error_item
from ..responses import SI_CSV, CsvQuery, FastJSONResponse, FormatQuery, csv_response

router = APIRouter(prefix="/integrals", tags=["integrals"])

UNITS = units_of("pad_speed", "carrier_speed", "E_s", "E_r")


class OperatingPoint(BaseModel):
    pad_speed: float
    carrier_speed: float
    E_s: float
    E_r: float


class MapResult(BaseModel):
    pad_speed: list[float]
    carrier_speed: list[float]
    E_s: list[list[float]]
    E_r: list[list[float]]
    wafer_radius: float
    operating_point: OperatingPoint
    units: dict[str, str]


def _axis(body: MapRequest, name: str) -> np.ndarray:
    g = body.grid
    lo, hi, n = getattr(g, f"{name}_min"), getattr(g, f"{name}_max"), getattr(g, f"{name}_count")
    if hi <= lo:
        raise InputError([error_item(["grid", f"{name}_max"],
                                     f"grid.{name}_max: must be larger than grid.{name}_min = {lo:g}",
                                     hi, f"> {lo:g}")])
    return np.linspace(lo, hi, n)


@router.post("/map", response_model=MapResult, summary="E-integral maps of Fig. 7")
def e_integral_map(body: MapRequest | None = None, fmt: FormatQuery = "json",
                  csv_opts: CsvQuery = SI_CSV):
    """E_s(v_p, omega) (eq. 8) [m^3] and E_r(v_p, omega) (eq. 13) [m^2] on a grid; rows are carrier
    speeds, columns pad speeds. Default grid: 50-800 ft/min × 0-120 rpm at 100 × 100. The
    ``operating_point`` is the current process setting."""
    body = body or MapRequest()
    params = params_from(body)
    pad, carrier = _axis(body, "pad_speed"), _axis(body, "carrier_speed")
    R = params.wafer.radius
    with model_errors(body):
        E_s, E_r = integrals.e_integrals(pad[None, :], carrier[:, None], R)
        op_s, op_r = integrals.e_integrals(params.process.pad_speed, params.process.carrier_speed, R)
    if fmt == "csv":
        V, W = np.meshgrid(pad, carrier)
        return csv_response({"pad_speed": V.ravel(), "carrier_speed": W.ravel(), "E_s": E_s.ravel(),
                             "E_r": E_r.ravel()}, UNITS, "e_integrals_map.csv", csv_opts)
    return FastJSONResponse({
        "pad_speed": pad, "carrier_speed": carrier, "E_s": E_s, "E_r": E_r, "wafer_radius": R,
        "operating_point": {"pad_speed": params.process.pad_speed,
                            "carrier_speed": params.process.carrier_speed, "E_s": op_s, "E_r": op_r},
        "units": UNITS})
