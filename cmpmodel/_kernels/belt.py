"""The belt loop of the linear tool and the conditioned trail it carries.

The loop is a stadium (see :mod:`cmpmodel.belt`): a point at arc coordinate u
lifted by h off the surface is c + (r + h) n(theta), with c = (c_x, top_z - r)
on the roller-axis line, theta growing from 0 to pi over the front roller and
from pi to 2 pi over the rear one, and c_x moving with u along the straight
runs only.

The trail kernel evaluates, in one pass, the disk-center samples laid at times
s <= t (eqs. 15-17 for the disk, eq. 20 for the forgetting weight beta^k with
k = floor((t - s) / T_p)), carried round the loop at the pad speed.
"""

from __future__ import annotations

import math

import numba

from .conditioning import disk_positions

_PI = math.pi


@numba.njit(cache=True, nogil=True, inline="always")
def _clip(x, lo, hi):
    return lo if x < lo else (hi if x > hi else x)


@numba.njit(cache=True, nogil=True)
def loop_point(u, lift, span, r, top_z):
    """(x, z, theta) of the loop point at arc coordinate u [m] lifted by ``lift`` [m] along the normal."""
    L = 2.0 * span + 2.0 * _PI * r
    u = u - math.floor(u / L) * L
    arc = _PI * r
    theta = _clip((u - span) / r, 0.0, _PI) + _clip((u - 2.0 * span - arc) / r, 0.0, _PI)
    c_x = _clip(u, 0.0, span) - _clip(u - span - arc, 0.0, span) - 0.5 * span
    reach = r + lift
    return c_x + reach * math.sin(theta), (top_z - r) + reach * math.cos(theta), theta


@numba.njit(cache=True, nogil=True)
def loop_points(u, y, lift, span, r, top_z, out_pos, out_theta):
    """Points of the loop at arc coordinates u, lateral positions y, lifts ``lift`` (flat arrays)."""
    for i in range(u.size):
        x, z, theta = loop_point(u[i], lift[i], span, r, top_z)
        out_pos[i, 0] = x
        out_pos[i, 1] = y[i]
        out_pos[i, 2] = z
        out_theta[i] = theta


@numba.njit(cache=True, nogil=True)
def trail(t, ds, window, T_p, max_cycles, beta, v_p, geom, x_rail, span, r, top_z, lift0, lift_step, max_laps,
          laid_at, pos, wxyz, weight, cycles, valid, theta):
    """The trail at time t: sample 0 is laid at s = t, sample i >= 1 at floor(t / ds) ds - (i - 1) ds.

    A sample is valid when laid at s >= 0 within ``window`` and at most
    ``max_cycles`` belt cycles ago; invalid samples are laid at 0, weigh 0.
    Sample i sits at u = x_c(s) + span / 2 + v_p (t - s) lifted by
    lift0 + lift_step (max_laps - min(k, max_laps)) (newer cycles on top), with
    the orientation of the surface normal, a rotation by theta about +y.
    """
    n = laid_at.size
    head = math.floor(t / ds) * ds
    for i in range(n):
        s = t if i == 0 else head - ds * (i - 1)
        valid[i] = s >= 0.0 and t - s <= window
        laid_at[i] = s if valid[i] else 0.0
    disk_positions(laid_at, geom, x_rail, pos[:, 0], pos[:, 1])
    periodic = math.isfinite(T_p)
    for i in range(n):
        age = t - laid_at[i]
        k = int(math.floor(age / T_p)) if periodic else 0
        valid[i] = valid[i] and k <= max_cycles
        cycles[i] = k
        weight[i] = beta ** k if valid[i] else 0.0
        lift = lift0 + lift_step * (max_laps - min(k, max_laps))
        x, z, th = loop_point(pos[i, 0] + 0.5 * span + v_p * age, lift, span, r, top_z)
        pos[i, 0] = x
        pos[i, 2] = z
        theta[i] = th
        wxyz[i, 0] = math.cos(0.5 * th)
        wxyz[i, 1] = 0.0
        wxyz[i, 2] = math.sin(0.5 * th)
        wxyz[i, 3] = 0.0
