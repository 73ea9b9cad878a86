"""The field on the wafer: face image, force arrows and stick point of the relative motion.

On every tool the relative motion is a rigid rotation (docs/MODEL.md §6), so
the field is that of a linear tool with pad speed
:attr:`cmpmodel.Params.sliding_speed` and spin :attr:`cmpmodel.Params.relative_spin`,
drawn in the ``/wafer`` frame; on the orbital tool that frame turns with the pad
velocity (:func:`field_angle`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cmpmodel import friction, kinematics
from cmpmodel.errors import ParameterError
from cmpmodel.params import Params

from .colors import colormap

COLOR_MODES = ("speed", "force")
FACE_PIXELS = 96  # resolution of the wafer-face image


@dataclass(frozen=True)
class ViewOptions:
    """What the wafer face shows: ``color_by`` "speed" (|v_r|) or "force" (p h(|v_r|)), the arrows, and
    the unit system of its legend (``units`` "si": m/s and kPa, "eng": ft/min and psi, as the page);
    and whether a room's reflections light the scene (``environment``; false: lamps only, a third of
    the work of a frame where WebGL runs in software)."""

    color_by: str = "speed"
    arrows: bool = True
    units: str = "si"
    environment: bool = True

    def __post_init__(self):
        if self.color_by not in COLOR_MODES:
            allowed = "one of " + ", ".join(repr(m) for m in COLOR_MODES)
            raise ParameterError("view.color_by", f"got {self.color_by!r}; allowed: {allowed}",
                                 value=self.color_by, allowed=allowed)
        for name in ("arrows", "environment"):
            value = getattr(self, name)
            if not isinstance(value, bool):
                raise ParameterError(f"view.{name}", f"expected true or false, got {value!r}",
                                     value=value, allowed="true or false")
        if self.units not in LEGEND_UNITS:
            raise ParameterError("view.units", f"got {self.units!r}; allowed: one of "
                                 + ", ".join(repr(u) for u in LEGEND_UNITS), value=self.units,
                                 allowed="one of " + ", ".join(repr(u) for u in LEGEND_UNITS))


#: Units of the wafer-face legend by unit system: SI unit of the field -> the unit shown.
LEGEND_UNITS = {"si": {"m/s": "m/s", "Pa": "kPa"}, "eng": {"m/s": "ft/min", "Pa": "psi"}}


@dataclass(frozen=True)
class FaceField:
    """The field shown on the wafer face, in the reference frame of ``/wafer``."""

    image: np.ndarray  # (n, n, 4) RGBA; row 0 is the -y edge, column 0 the -x edge
    lo: float  # smallest value on the wafer [unit]
    hi: float  # largest value on the wafer [unit]
    unit: str  # "m/s" or "Pa"
    label: str  # what the colours show, for the legend


def reference_velocity(params: Params, x, y):
    """Relative velocity in the ``/wafer`` frame [m/s]: the rigid relative rotation of every tool kind.

    v_r = (-v' - omega' y, omega' x) with v' = ``params.sliding_speed`` and
    omega' = ``params.relative_spin`` (eq. 1 of Yi 2005; docs/MODEL.md §6). For
    the linear and rotary tools this is the tool-frame field itself; for the
    orbital tool the tool-frame field is this one turned by :func:`field_angle`.
    """
    return kinematics.relative_velocity(x, y, params.sliding_speed, params.relative_spin)


def field_angle(params: Params, t: float) -> float:
    """Angle of the ``/wafer`` frame about +z at time t [rad]: the direction of the pad velocity.

    0 for the linear and rotary tools (pad under the wafer center moving in +x);
    Omega_o t + pi/2 for the orbital tool, whose pad moves at
    e_o Omega_o (-sin Omega_o t, cos Omega_o t).
    """
    if params.tool.kind == "orbital":
        return params.tool.orbit_speed * t + 0.5 * math.pi
    return 0.0


def force_density(params: Params, speed):
    """Steady friction force per unit area p h(|v_r|) [Pa] (eq. 4 of Yi 2005)."""
    p = params.process.pressure
    if p == 0:  # a lifted wafer carries no friction (in either lubrication mode)
        return np.zeros_like(np.asarray(speed, dtype=float))
    return p * friction.steady_coefficient(speed, params.friction, p)


def face_field(params: Params, mode: str, n: int = FACE_PIXELS) -> FaceField:
    """RGBA image of |v_r| (``mode="speed"``) or p h(|v_r|) (``"force"``) on the wafer; clear outside."""
    R = params.wafer.radius
    px = 2.0 * R / n
    c = (np.arange(n) + 0.5) * px - R
    X, Y = np.meshgrid(c, c)  # viser shows image row 0 at -y and column 0 at -x
    vx, vy = reference_velocity(params, X, Y)
    speed = np.hypot(vx, vy)
    inside = np.hypot(X, Y) <= R
    if mode == "force":
        value, unit, label = force_density(params, speed), "Pa", "friction force density p·h(|v_r|)"
    else:
        value, unit, label = speed, "m/s", "sliding speed |v_r|"
    lo, hi = float(value[inside].min()), float(value[inside].max())
    span = hi - lo
    norm = (value - lo) / span if span > 1e-12 * max(abs(hi), 1e-300) else np.full_like(value, 0.5)
    rgba = np.empty((n, n, 4), np.uint8)
    rgba[..., :3] = colormap(norm, mode)
    edge = np.clip((R - np.hypot(X, Y)) / px + 0.5, 0.0, 1.0)  # anti-aliased rim
    rgba[..., 3] = np.round(255 * edge).astype(np.uint8)
    return FaceField(image=rgba, lo=lo, hi=hi, unit=unit, label=label)


def force_arrows(params: Params, lift: float = 0.009) -> tuple[np.ndarray, np.ndarray]:
    """Arrows (N, 2, 3) along the friction force on the wafer, -v_r/|v_r|, in the ``/wafer`` frame.

    Length 0.16 R times the local force density over its largest value on the
    wafer (at least a third of that, so every direction stays readable).
    """
    R = params.wafer.radius
    x, y = kinematics.ring_points(R)
    vx, vy = reference_velocity(params, x, y)
    speed = np.hypot(vx, vy)
    density = force_density(params, speed)
    scale = density / max(float(density.max()), 1e-300)
    length = 0.16 * R * np.maximum(scale, 1.0 / 3.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        dx = np.where(speed > 0, -vx / speed, 0.0) * length
        dy = np.where(speed > 0, -vy / speed, 0.0) * length
    start = np.stack([x - 0.5 * dx, y - 0.5 * dy, np.full_like(x, lift)], axis=1)
    end = np.stack([x + 0.5 * dx, y + 0.5 * dy, np.full_like(x, lift)], axis=1)
    return np.stack([start, end], axis=1).astype(np.float32), speed


def stick_point(params: Params) -> tuple[float, float] | None:
    """Zero of the relative velocity in the ``/wafer`` frame [m], when it lies on the wafer.

    The relative motion is a rotation at omega' about (0, -v'/omega') (eq. 1
    of Yi 2005), on the wafer when v' < |omega'| R, i.e. v_p < omega R on the
    linear tool. None when it is off the wafer or omega' = 0.
    """
    v, w, R = params.sliding_speed, params.relative_spin, params.wafer.radius
    if w == 0.0 or abs(v) > abs(w) * R:
        return None
    return 0.0, -v / w
