"""The belt loop of the linear tool, and the conditioned trail it carries round it.

The belt of length L runs over two rollers of radius r: a stadium of two
straight runs of length s = L / 2 - pi r joined by half circles. A pad point is
named by its arc coordinate u in [0, L), counted along the direction of travel
from the upstream end of the top run; the top run is the pad surface under the
wafer, at height ``top_z``, with x from -s/2 to s/2 in the tool frame of
:mod:`cmpmodel.kinematics` (pad moving in +x). The point at u lifted by h along
the outward normal is c + (r + h) n(theta), n = (sin theta, 0, cos theta), with
c = (c_x, top_z - r) on the roller-axis line, theta growing from 0 to pi over
the front roller and from pi to 2 pi over the rear one, and c_x moving with u
along the straight runs only.

:func:`conditioned_trail` places the disk-center trail of the conditioner
(Fig. 9(b) of Yi 2005) on that loop: each sample laid at conditioner time s is
carried v_p (t - s) along the loop and weighs beta^k, k = floor((t - s) / T_p)
belt cycles later (eq. 20).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._kernels import belt as _k
from .conditioning import sweep_geometry
from .errors import ParameterError
from .params import Params, check_params


class BeltLoop(NamedTuple):
    """Shape of the belt loop: the straight-run length, the roller radius, the top-run height."""

    span: float  #: s, length of each straight run [m]
    roller_radius: float  #: r [m]
    top_z: float = 0.0  #: height of the top run (the pad surface) [m]

    @property
    def length(self) -> float:
        """Loop length L = 2 s + 2 pi r [m]."""
        return 2.0 * self.span + 2.0 * math.pi * self.roller_radius


class Trail(NamedTuple):
    """The conditioned trail at one instant; arrays of one length, unused entries masked by ``valid``."""

    laid_at: np.ndarray  #: (M,) laying time s [s] (0 where not valid)
    positions: np.ndarray  #: (M, 3) sample positions on the loop [m]
    wxyz: np.ndarray  #: (M, 4) rotation about +y by theta (the surface normal), unit quaternions
    weights: np.ndarray  #: (M,) forgetting weight beta^k [-] (0 where not valid)
    cycles: np.ndarray  #: (M,) k, belt cycles since laid
    valid: np.ndarray  #: (M,) laid at s >= 0 within the window, at most N cycles ago
    theta: np.ndarray  #: (M,) tilt of the surface about +y [rad]


def loop_points(u, y, loop: BeltLoop, lift=0.0):
    """Points of the belt loop at arc coordinates ``u`` and lateral positions ``y``.

    Parameters
    ----------
    u : array_like
        Arc coordinate along the loop [m] (any real; taken modulo L).
    y : array_like
        Lateral position across the belt [m].
    loop : BeltLoop
        Shape of the loop.
    lift : array_like
        Distance off the surface along its outward normal [m].

    Returns
    -------
    positions : ndarray
        Points (..., 3) [m], broadcast over ``u``, ``y`` and ``lift``.
    theta : ndarray
        Tilt of the surface about +y [rad]; the outward normal is (sin theta, 0, cos theta).
    """
    if not (loop.span >= 0.0 and loop.roller_radius > 0.0):
        raise ParameterError("loop", f"got span {loop.span!r} m, roller radius {loop.roller_radius!r} m; "
                             "allowed: span >= 0 and roller radius > 0",
                             value=loop, allowed="span >= 0 and roller radius > 0")
    u, y, lift = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (u, y, lift)))
    shape = u.shape
    pos = np.empty((u.size, 3))
    theta = np.empty(u.size)
    _k.loop_points(np.ascontiguousarray(u).ravel(), np.ascontiguousarray(y).ravel(),
                   np.ascontiguousarray(lift).ravel(), float(loop.span), float(loop.roller_radius),
                   float(loop.top_z), pos, theta)
    return pos.reshape(*shape, 3), theta.reshape(shape)


def conditioned_trail(t: float, params: Params, loop: BeltLoop, *, rail_x: float, spacing: float,
                      size: int, window: float, max_laps: int = 8,
                      lift: tuple[float, float] = (0.0012, 0.0003)) -> Trail:
    """The disk-center trail on the belt loop at time t (eqs. 15-17 and 20 of Yi 2005).

    Sample 0 is laid at s = t, sample i >= 1 at floor(t / spacing) spacing -
    (i - 1) spacing, so that laid samples keep their laying times from one t to
    the next. The pad point under the disk center at time s, at tool-frame
    x_c(s), is at u = x_c(s) + s_run / 2 + v_p (t - s) at time t and keeps its
    lateral position y_c(s).

    Parameters
    ----------
    t : float
        Time [s].
    params : Params
        Model parameters (conditioner, pad speed, belt length for T_p and N).
    loop : BeltLoop
        Shape of the loop the trail is drawn on.
    rail_x : float
        Along-tool position of the sweep limits [m] (see ``conditioning.disk_position``).
    spacing : float
        Time between laid samples [s].
    size : int
        Number of samples M.
    window : float
        Oldest laying age kept [s].
    max_laps : int
        Cycle count above which the lift stops growing.
    lift : (float, float)
        Lift of the newest samples off the surface is lift[0] + lift[1] max_laps
        [m], less lift[1] per cycle of age, so newer cycles lie on top.

    Returns
    -------
    Trail
        Laying times, positions, orientations, weights, cycles, validity and tilts.
    """
    params = check_params(params)
    if not (spacing > 0.0 and math.isfinite(spacing)) or size < 1:
        raise ParameterError("spacing", f"got spacing {spacing!r} s, size {size!r}; allowed: spacing > 0, "
                             "size >= 1", value=spacing, allowed="spacing > 0, size >= 1")
    n = int(size)
    out = Trail(laid_at=np.empty(n), positions=np.empty((n, 3)), wxyz=np.empty((n, 4)), weights=np.empty(n),
                cycles=np.empty(n, np.int64), valid=np.empty(n, np.bool_), theta=np.empty(n))
    _k.trail(float(t), float(spacing), float(window), float(params.belt_period), int(params.cycles),
             float(params.conditioner.forgetting), float(params.process.pad_speed), sweep_geometry(params),
             float(rail_x), float(loop.span), float(loop.roller_radius), float(loop.top_z), float(lift[0]),
             float(lift[1]), int(max_laps), *out)
    return out


def _warmup() -> None:
    """Compile every kernel of this module once on tiny input."""
    loop = BeltLoop(1.0, 0.1)
    loop_points([0.0, 1.0], 0.0, loop)
    conditioned_trail(1.0, Params(), loop, rail_x=-0.3, spacing=0.01, size=8, window=1.0)
