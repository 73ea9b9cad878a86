"""Pad-conditioning geometry: band areas, sweep kinematics and the conditioning factors.

Formulae (Yi 2005, Section IV; see docs/MODEL.md §4):

- disk area below the line y = u (used by eqs. 18 and 21), for u <= 0 with
  th = 2 asin(sqrt((R + u) / (2R))):  S(u) = R^2 (2 th - sin 2 th) / 2, and
  S(u) = pi R^2 - S(-u) for u > 0; 2 th - sin 2 th uses its Taylor series for
  small th, so thin edge segments keep full relative accuracy.
- sweep (eqs. 15-17): the normalized position q(s) is a triangle wave with
  q(0) = -1, q(T_c) = +1, period 2 T_c. Linear conditioner: y_c = Y q.
  Radial arm: psi = psi_max q, y_c = l_a sin psi, pad coordinate
  xi = v_p s - l_a (cos psi - cos psi_max).
- conditioning factors (eqs. 19-20): sum over belt cycles k of beta^k times the
  band areas at the disk position when the band now under the wafer was laid,
  in one kernel, :func:`band_sum` (constant settings, uniform grids, recipes,
  optional per-band terms).

Kernels take plain floats and arrays, and two named tuples: the sweep geometry
(:class:`SweepGeometry`; ``kind`` is 0 for the linear conditioner and 1 for the
radial arm) and the pad motion of a run (:class:`PadSchedule`). The geometry,
the trail points and the band areas here are shared with the kernels of the
exact conditioned-region moments (:mod:`cmpmodel._kernels.conditioned_region`)
and of the pad coverage (:mod:`cmpmodel._kernels.coverage`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

LINEAR = 0
RADIAL_ARM = 1
_PI = math.pi

# Options of the sample loops of the area factors: no ZeroDivisionError checks and
# reassociation/reciprocals allowed (no assumptions about NaN or inf), so they vectorize.
_LOOP = dict(cache=True, nogil=True, error_model="numpy", fastmath={"nsz", "arcp", "contract", "reassoc"})


class SweepGeometry(NamedTuple):
    """Conditioner sweep and the two disks of the band formulae (eqs. 15-18, 21 of Yi 2005).

    A plain named tuple of numbers, so numba kernels take it whole; build it
    from model parameters with ``cmpmodel.conditioning.sweep_geometry``.
    """

    kind: int  #: LINEAR (0) or RADIAL_ARM (1)
    half_range: float  #: Y, half the lateral sweep range [m]
    sweep_period: float  #: T_c, time of one sweep from -Y to +Y [s]
    arm_length: float  #: l_a, radial-arm length [m] (not used by the linear conditioner)
    psi_max: float  #: largest arm angle asin(Y / l_a) [rad]; 0 for the linear conditioner
    disk_radius: float  #: r_d, conditioner disk radius [m]
    wafer_radius: float  #: R, wafer radius [m]


class PadSchedule(NamedTuple):
    """Pad motion and disk state of a run, as steps of constant pad speed (a recipe).

    One step is a run at constant settings. ``step_start[0]`` and
    ``step_position[0]`` are 0; the pad speed before t = 0 is ``step_speed[0]``.
    """

    step_start: np.ndarray  #: start time of each step [s], increasing
    step_position: np.ndarray  #: belt coordinate Xi (distance the pad has moved) at each start [m]
    step_speed: np.ndarray  #: pad speed in each step [m/s], >= 0
    disk_down: np.ndarray  #: whether the disk conditions the pad in each step (bool)


# --------------------------------------------------------------------------- band areas
@numba.njit(cache=True, nogil=True)
def _x_minus_sin_x(x):
    """x - sin(x), accurate for small x (series below 0.3)."""
    if x < 0.3:
        x2 = x * x
        return x * x2 * (1.0 / 6.0 - x2 * (1.0 / 120.0 - x2 * (1.0 / 5040.0 - x2 * (
            1.0 / 362880.0 - x2 * (1.0 / 39916800.0 - x2 / 6227020800.0)))))
    return x - math.sin(x)


@numba.njit(cache=True, nogil=True)
def _area_below_neg(u, R):
    """Area of the disk of radius R below y = u, for -R <= u <= 0 [m^2]."""
    h = R + u
    if h <= 0.0:
        return 0.0
    th = 2.0 * math.asin(math.sqrt(min(h / (2.0 * R), 0.5)))
    return 0.5 * R * R * _x_minus_sin_x(2.0 * th)


@numba.njit(cache=True, nogil=True)
def disk_area_below(u, R):
    """S(u): area of the disk of radius R centered at 0 below the line y = u [m^2]."""
    if u <= -R:
        return 0.0
    if u >= R:
        return _PI * R * R
    if u <= 0.0:
        return _area_below_neg(u, R)
    return _PI * R * R - _area_below_neg(-u, R)


@numba.njit(cache=True, nogil=True)
def disk_area_between(b, a, R):
    """Area of the disk of radius R between the lines y = b and y = a (b <= a) [m^2]."""
    b = min(max(b, -R), R)
    a = min(max(a, -R), R)
    if a <= b:
        return 0.0
    if a <= 0.0:
        return _area_below_neg(a, R) - _area_below_neg(b, R)
    if b >= 0.0:
        return _area_below_neg(-b, R) - _area_below_neg(-a, R)
    return _PI * R * R - _area_below_neg(-a, R) - _area_below_neg(b, R)


@numba.njit(cache=True, nogil=True)
def band_areas_scalar(d, rd, R):
    """Signed (eq. 18) and unsigned (eq. 21) area of the wafer inside |y - d| <= r_d [m^2]."""
    lo = d - rd
    hi = d + rd
    unsigned = disk_area_between(lo, hi, R)
    if lo >= 0.0:
        return unsigned, unsigned
    if hi <= 0.0:
        return -unsigned, unsigned
    return disk_area_between(0.0, hi, R) - disk_area_between(lo, 0.0, R), unsigned


@numba.njit(cache=True, nogil=True)
def band_areas(d, rd, R, out_signed, out_unsigned):
    """band_areas_scalar over flat arrays d, rd, R (already broadcast)."""
    for i in range(d.size):
        out_signed[i], out_unsigned[i] = band_areas_scalar(d[i], rd[i], R[i])


@numba.njit(cache=True, nogil=True)
def band_first_moment_scalar(d, rd, R):
    """Integral of y over the wafer inside |y - d| <= r_d [m^3]: (2/3)[(R^2-b^2)^1.5 - (R^2-a^2)^1.5]."""
    b = min(max(d - rd, -R), R)
    a = min(max(d + rd, -R), R)
    if a <= b:
        return 0.0
    cb = max((R - b) * (R + b), 0.0)
    ca = max((R - a) * (R + a), 0.0)
    return (2.0 / 3.0) * (cb * math.sqrt(cb) - ca * math.sqrt(ca))


@numba.njit(cache=True, nogil=True)
def band_first_moments(d, rd, R, out):
    """band_first_moment_scalar over flat arrays d, rd, R (already broadcast) [m^3]."""
    for i in range(d.size):
        out[i] = band_first_moment_scalar(d[i], rd[i], R[i])


# --------------------------------------------------------------------------- kinematics
@numba.njit(cache=True, nogil=True, inline="always")
def sweep_phase(s, T_c):
    """Normalized sweep position q(s) in [-1, 1]: q(0) = -1 rising to +1 at T_c (eq. 17)."""
    period = 2.0 * T_c
    u = s - math.floor(s / period) * period
    if u < T_c:
        return -1.0 + 2.0 * u / T_c
    return 3.0 - 2.0 * u / T_c


@numba.njit(cache=True, nogil=True)
def trail_point(s, kind, v_p, Y, T_c, l_a, psi_max):
    """Disk center at conditioner time s on the pad: (xi [m], y [m]) (eqs. 15-17, Fig. 9)."""
    q = sweep_phase(s, T_c)
    if kind == LINEAR:
        return v_p * s, Y * q
    psi = psi_max * q
    return v_p * s - l_a * (math.cos(psi) - math.cos(psi_max)), l_a * math.sin(psi)


@numba.njit(cache=True, nogil=True, inline="always")
def lateral_position(s, kind, Y, T_c, l_a, psi_max):
    q = sweep_phase(s, T_c)
    if kind == LINEAR:
        return Y * q
    return l_a * math.sin(psi_max * q)


@numba.njit(cache=True, nogil=True)
def disk_positions(t, geom, x_rail, out_x, out_y):
    """Disk center in the tool frame (eqs. 15-17); x_rail is the along-tool position of the sweep limits."""
    kind, Y, T_c, l_a, psi_max = geom.kind, geom.half_range, geom.sweep_period, geom.arm_length, geom.psi_max
    c0 = math.cos(psi_max)
    for i in range(t.size):
        q = sweep_phase(t[i], T_c)
        if kind == LINEAR:
            out_x[i] = x_rail
            out_y[i] = Y * q
        else:
            psi = psi_max * q
            out_x[i] = x_rail + l_a * (math.cos(psi) - c0)
            out_y[i] = l_a * math.sin(psi)


@numba.njit(cache=True, nogil=True)
def pad_trajectory(t, geom, v_p, belt_length, out_xi, out_y):
    """Disk-center trail on the pad (Fig. 9); wrapped mod belt_length when belt_length > 0."""
    kind, Y, T_c, l_a, psi_max = geom.kind, geom.half_range, geom.sweep_period, geom.arm_length, geom.psi_max
    for i in range(t.size):
        xi, y = trail_point(t[i], kind, v_p, Y, T_c, l_a, psi_max)
        if belt_length > 0.0:
            xi = xi - math.floor(xi / belt_length) * belt_length
        out_xi[i] = xi
        out_y[i] = y


# --------------------------------------------------------------------------- conditioning factors
@numba.njit(cache=True, nogil=True)
def pad_coordinate(t, step_start, step_position, step_speed):
    """Belt coordinate Xi(t) = integral of the pad speed from 0 to t [m] (piecewise constant speed).

    The steps are those of a :class:`PadSchedule`: start times [s], belt
    coordinate at the starts [m], pad speeds [m/s].
    """
    j = np.searchsorted(step_start, t, side="right") - 1
    if j < 0:
        return step_speed[0] * t
    return step_position[j] + step_speed[j] * (t - step_start[j])


@numba.njit(cache=True, nogil=True)
def laying_time(target, s_now, step_start, step_position, step_speed):
    """Latest time s [s] with Xi(s) = target [m], and the step it falls in; (-1, -1) if before the start.

    s_now is the laying time of the k = 0 band; it is returned when the pad
    stands still in the last step (the same pad stays under the wafer).
    """
    if target < 0.0:
        return -1.0, -1
    j = np.searchsorted(step_position, target, side="right") - 1
    if j < 0:
        return -1.0, -1
    if step_speed[j] > 0.0:
        return step_start[j] + (target - step_position[j]) / step_speed[j], j
    if s_now < 0.0:
        return -1.0, -1
    j = np.searchsorted(step_start, s_now, side="right") - 1
    return s_now, max(j, 0)


# Rational approximation of asin on [-0.5, 0.5] (max error 1 ulp), from fdlibm e_asin.c
# (Copyright 1993 Sun Microsystems; "Permission to use, copy, modify, and distribute this
# software is freely granted, provided that this notice is preserved.")
_PS0 = 1.66666666666666657415e-01
_PS1 = -3.25565818622400915405e-01
_PS2 = 2.01212532134862925881e-01
_PS3 = -4.00555345006794114027e-02
_PS4 = 7.91534994289814532176e-04
_PS5 = 3.47933107596021167570e-05
_QS1 = -2.40339491173441421878e+00
_QS2 = 2.02094576023350569471e+00
_QS3 = -6.88283971605453293030e-01
_QS4 = 7.70381505559019352791e-02


@numba.njit(cache=True, nogil=True, inline="always")
def asin_small(x):
    """asin(x) for |x| <= 0.5, without a library call (so loops over it vectorize)."""
    t = x * x
    p = t * (_PS0 + t * (_PS1 + t * (_PS2 + t * (_PS3 + t * (_PS4 + t * _PS5)))))
    q = 1.0 + t * (_QS1 + t * (_QS2 + t * (_QS3 + t * _QS4)))
    return x + x * (p / q)


@numba.njit(cache=True, nogil=True, inline="always")
def _asin_ratio_fast(u, R):
    """asin(u / R) for |u| <= R; half-angle form above |u| = R/2 keeps it well conditioned."""
    au = abs(u)
    small = au <= 0.5 * R
    arg = au / R if small else math.sqrt(0.5 * (R - au) / R)
    r = asin_small(arg)
    th = r if small else 0.5 * _PI - 2.0 * r
    return th if u >= 0.0 else -th


@numba.njit(cache=True, nogil=True, inline="always")
def band_areas_vec(d, rd, R):
    """band_areas_scalar in branch-free form, S(u) = u sqrt(R^2-u^2) + R^2 asin(u/R) + pi R^2/2.

    Exact to rounding in absolute terms (~1e-16 R^2), which is what the
    factors lambda = A / (pi R^2) need; slivers at the wafer edge lose relative
    accuracy (use band_areas_scalar for those).
    """
    a = min(max(d + rd, -R), R)
    b = min(max(d - rd, -R), R)
    ca = math.sqrt(max((R - a) * (R + a), 0.0))
    cb = math.sqrt(max((R - b) * (R + b), 0.0))
    ta = _asin_ratio_fast(a, R)
    tb = _asin_ratio_fast(b, R)
    unsigned = R * R * (ta - tb) + a * ca - b * cb
    straddle = R * R * (ta + tb) + a * ca + b * cb
    signed = unsigned if b >= 0.0 else (-unsigned if a <= 0.0 else straddle)
    return signed, unsigned


@numba.njit(cache=True, nogil=True, inline="always")
def _band(s, geom, first_moment):
    """(A_s or M_1, A_r) of the band laid at conditioner time s: eqs. (18), (21) [m^2] (M_1 [m^3])."""
    d = lateral_position(s, geom.kind, geom.half_range, geom.sweep_period, geom.arm_length, geom.psi_max)
    a_s, a_r = band_areas_vec(d, geom.disk_radius, geom.wafer_radius)
    if first_moment:
        a_s = band_first_moment_scalar(d, geom.disk_radius, geom.wafer_radius)
    return a_s, a_r


@numba.njit(**_LOOP)
def band_sum(t, dt, n_cycles, pad, t_d, belt_length, beta, geom, first_moment, out_s, out_r,
             band_time, band_signed, band_unsigned):
    """Sum over the conditioned bands with forgetting: lambda_s, lambda_r of eqs. (19)-(20) of Yi 2005.

    .. math::

        \\lambda_s(t_i) = \\sum_{k=0}^{N_i} \\beta^k \\frac{A_s(y_c(s_k))}{\\pi R^2}, \\qquad
        \\lambda_r(t_i) = \\sum_{k=0}^{N_i} \\beta^k \\frac{A_r(y_c(s_k))}{\\pi R^2}

    with the band areas of eqs. (18), (21) (band_areas_vec) at the lateral
    disk position y_c (eqs. 15-17) at the laying time s_k of the band now
    under the wafer that was laid k belt cycles ago. A band exists if
    s_k >= 0 (conditioning starts at t = 0; bands of older cycles do not exist
    either) and adds its area only if the disk was down when it was laid.
    Laying time:

    - one pad step at a speed v_p > 0 (constant settings): s_k = t_i - t_d - k T_p,
      T_p = L / v_p;
    - otherwise (a recipe, or a pad at rest): the latest s_k with
      Xi(s_k) = Xi(t_i - t_d) - k L, Xi the belt coordinate (:func:`laying_time`).

    Loops run over the belt cycles outside and the samples inside, so the
    inner loop of the constant-settings case vectorizes.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times [s]. With ``dt > 0`` only t[0] is read.
    dt : float
        0 for any samples ``t``. If > 0 (and constant settings), the
        samples are the uniform grid t_i = t[0] + i dt [s]; the sweep has
        period 2 T_c, so when that is a whole number m of samples the band
        areas of each belt cycle are computed for m samples and reused.
    n_cycles : ndarray of int64, shape (1,) or (n,)
        N of eq. (20): one value for all samples, or one per sample.
    pad : PadSchedule
        Pad motion and disk state.
    t_d : float
        Transport delay from the conditioner to the wafer [s].
    belt_length : float
        Belt length L [m].
    beta : float
        Forgetting factor per belt cycle [-] (eq. 20).
    geom : SweepGeometry
        Sweep and disk geometry.
    first_moment : bool
        If True, out_s receives sum_k beta^k M_1(y_c(s_k)) / (pi R^2) [m], with
        the band's first moment M_1 (band_first_moment_scalar), instead of lambda_s.
    out_s, out_r : ndarray, shape (n,)
        lambda_s and lambda_r [-] (overwritten).
    band_time, band_signed, band_unsigned : ndarray, shape (K, n)
        Per-band terms for k < K (K = 0, e.g. shape (0, 0), for none):
        laying time s_k [s] (-1 where the band does not exist) and
        beta^k A_s / (pi R^2), beta^k A_r / (pi R^2) [-] (0 where there is no
        band or the disk was up; M_1 in place of A_s with ``first_moment``).
        out_s, out_r sum all k <= N_i, not only the rows kept.
    """
    n = out_s.size
    K = band_time.shape[0]
    R = geom.wafer_radius
    area = _PI * R * R
    for i in range(n):
        out_s[i] = 0.0
        out_r[i] = 0.0
    for k in range(K):
        for i in range(n):
            band_time[k, i] = -1.0
            band_signed[k, i] = 0.0
            band_unsigned[k, i] = 0.0
    same_n = n_cycles.size == 1
    n_max = n_cycles[0] if n > 0 or same_n else -1
    if not same_n:
        for i in range(n):
            n_max = max(n_max, n_cycles[i])
    w = 1.0
    if pad.step_start.size == 1 and pad.step_speed[0] > 0.0:
        # constant settings: the k-th band sequence is the sweep delayed by t_d + k T_p
        T_p = belt_length / pad.step_speed[0]
        on = pad.disk_down[0]
        uniform = dt > 0.0 and n > 0
        t0 = t[0] if n > 0 else 0.0
        t_max = -math.inf
        if not uniform:
            for i in range(n):
                t_max = max(t_max, t[i])
        period = 2.0 * geom.sweep_period
        m = int(round(period / dt)) if uniform else 0
        periodic = uniform and m >= 1 and m < n and abs(m * dt - period) <= 1e-12 * period
        cache_s = np.empty(m if periodic else 0)
        cache_r = np.empty(m if periodic else 0)
        for k in range(n_max + 1):
            shift = t_d + k * T_p
            wk = w if on else 0.0
            keep = k < K
            # first sample whose band exists
            i0 = 0
            if uniform:
                if not math.isfinite(shift) or (shift - t0) / dt > n:
                    break
                i0 = max(0, int(math.ceil((shift - t0) / dt)))
                while i0 > 0 and t0 + (i0 - 1) * dt - shift >= 0.0:
                    i0 -= 1
                while i0 < n and t0 + i0 * dt - shift < 0.0:
                    i0 += 1
                if i0 >= n:
                    break
            elif not (t_max - shift >= 0.0):
                break
            # fast loops (they vectorize) for plain factors; the last loop does everything
            plain = same_n and not keep and not first_moment
            if plain and periodic:
                for j in range(min(m, n - i0)):
                    cache_s[j], cache_r[j] = _band(t0 + (i0 + j) * dt - shift, geom, False)
                j = 0
                for i in range(i0, n):
                    out_s[i] += wk * cache_s[j]
                    out_r[i] += wk * cache_r[j]
                    j += 1
                    if j == m:
                        j = 0
            elif plain and uniform:
                for i in range(i0, n):
                    a_s, a_r = _band(t0 + i * dt - shift, geom, False)
                    out_s[i] += wk * a_s
                    out_r[i] += wk * a_r
            elif plain:
                for i in range(n):
                    s = t[i] - shift
                    a_s, a_r = _band(s, geom, False)
                    alive = s >= 0.0
                    out_s[i] += wk * a_s if alive else 0.0
                    out_r[i] += wk * a_r if alive else 0.0
            else:
                wa = wk / area
                cached = periodic and same_n  # every sample from i0 on has its band: areas repeat every m
                j = 0
                for i in range(i0, n):
                    s = (t0 + i * dt if uniform else t[i]) - shift
                    if not (s >= 0.0 and (same_n or k <= n_cycles[i])):
                        continue
                    if cached:
                        if i - i0 < m:
                            cache_s[j], cache_r[j] = _band(s, geom, first_moment)
                        a_s, a_r = cache_s[j], cache_r[j]
                        j += 1
                        if j == m:
                            j = 0
                    else:
                        a_s, a_r = _band(s, geom, first_moment)
                    out_s[i] += wk * a_s
                    out_r[i] += wk * a_r
                    if keep:
                        band_time[k, i] = s
                        band_signed[k, i] = a_s * wa
                        band_unsigned[k, i] = a_r * wa
            w *= beta
            if w == 0.0:
                break
    else:
        # a recipe: invert the belt coordinate for each band
        x_now = np.empty(n)
        for i in range(n):
            x_now[i] = pad_coordinate(t[i] - t_d, pad.step_start, pad.step_position, pad.step_speed)
        for k in range(n_max + 1):
            wa = w / area
            keep = k < K
            found = False
            for i in range(n):
                if not same_n and k > n_cycles[i]:
                    continue
                s, j = laying_time(x_now[i] - k * belt_length, t[i] - t_d, pad.step_start, pad.step_position,
                                   pad.step_speed)
                if j < 0:
                    x_now[i] = -math.inf  # no older band exists either
                    continue
                found = True
                a_s = 0.0
                a_r = 0.0
                if pad.disk_down[j]:
                    a_s, a_r = _band(s, geom, first_moment)
                    out_s[i] += w * a_s
                    out_r[i] += w * a_r
                if keep:
                    band_time[k, i] = s
                    band_signed[k, i] = a_s * wa
                    band_unsigned[k, i] = a_r * wa
            if not found:
                break
            w *= beta
            if w == 0.0:
                break
    for i in range(n):
        out_s[i] /= area
        out_r[i] /= area
