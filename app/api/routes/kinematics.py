"""``POST /api/kinematics``: the |v_r| field on the wafer and the directions of the friction force."""

from __future__ import annotations

import math

import numpy as np
from fastapi import APIRouter
from pydantic import BaseModel

from cmpmodel import friction, kinematics
from cmpmodel.outputs import units_of

from ...schemas import VelocityFieldRequest
from ..deps import model_errors, params_from
from ..responses import SI_CSV, CsvQuery, FastJSONResponse, FormatQuery, csv_response

router = APIRouter(prefix="/kinematics", tags=["kinematics"])

UNITS = units_of("x", "y", "vx", "vy", "speed", "traction_x", "traction_y", "stick_radius")


class Arrows(BaseModel):
    x: list[float]
    y: list[float]
    traction_x: list[float | None]
    traction_y: list[float | None]
    speed: list[float]


class FieldResult(BaseModel):
    x: list[float]
    y: list[float]
    speed: list[list[float | None]]
    arrows: Arrows
    wafer_radius: float
    stick_radius: float | None
    stick_point: tuple[float, float] | None
    speed_range: tuple[float, float]
    tool: str
    units: dict[str, str]


@router.post("", response_model=FieldResult, summary="Relative-velocity field on the wafer (eq. 1)")
def velocity_field(body: VelocityFieldRequest | None = None, fmt: FormatQuery = "json",
                   csv_opts: CsvQuery = SI_CSV):
    """|v_r| (eq. 1) on an n × n grid over the wafer (null outside it), and at ring points the
    steady friction traction the pad exerts on the wafer per unit normal force,
    -h(|v_r|) v_r / |v_r| (eq. 4; it opposes the wafer's sliding). ``stick_point`` is the point
    where |v_r| = 0 (r* = v_p/omega, phi = -90 deg on the linear tool), when it lies on the wafer.
    The orbital tool's field is shown at t = 0."""
    body = body or VelocityFieldRequest()
    params = params_from(body)
    R = params.wafer.radius
    n = body.field.grid
    axis = np.linspace(-R, R, n)
    X, Y = np.meshgrid(axis, axis)
    inside = X * X + Y * Y <= R * R * (1 + 1e-12)
    ax, ay = kinematics.ring_points(R, body.field.arrows_radial, body.field.arrows_per_ring)
    spin = params.relative_spin
    with model_errors(body):
        vx, vy = kinematics.relative_velocity_for(params, X, Y)
        speed = np.where(inside, np.hypot(vx, vy), np.nan)
        avx, avy = kinematics.relative_velocity_for(params, ax, ay)
        a_speed = np.hypot(avx, avy)
        tx, ty = friction.steady_traction(avx, avy, params.friction, params.process.pressure)
        lo, hi = kinematics.speed_range(params.sliding_speed, abs(spin), R)
        center = kinematics.rotation_center(params)
    r_star = math.hypot(*center) if center else math.inf
    if fmt == "csv":
        keep = inside.ravel()
        return csv_response({"x": X.ravel()[keep], "y": Y.ravel()[keep], "vx": vx.ravel()[keep],
                             "vy": vy.ravel()[keep], "speed": speed.ravel()[keep]}, UNITS,
                            "velocity_field.csv", csv_opts)
    return FastJSONResponse({
        "x": axis, "y": axis, "speed": speed,
        "arrows": {"x": ax, "y": ay, "traction_x": tx, "traction_y": ty, "speed": a_speed},
        "wafer_radius": R, "stick_radius": r_star if math.isfinite(r_star) else None,
        "stick_point": list(center) if center and r_star <= R else None, "speed_range": [lo, hi],
        "tool": params.tool.kind, "units": UNITS})
