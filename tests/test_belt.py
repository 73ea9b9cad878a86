"""The belt loop and the conditioned trail on it (cmpmodel.belt) against a direct numpy evaluation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cmpmodel import Params, belt, conditioning


def stadium(u, y, lift, s, r, top_z):
    """The loop written out with numpy clips (module docstring of cmpmodel.belt)."""
    L = 2 * s + 2 * math.pi * r
    u = np.mod(u, L)
    arc = math.pi * r
    theta = np.clip((u - s) / r, 0.0, math.pi) + np.clip((u - 2 * s - arc) / r, 0.0, math.pi)
    c_x = np.clip(u, 0.0, s) - np.clip(u - s - arc, 0.0, s) - 0.5 * s
    x = c_x + (r + lift) * np.sin(theta)
    z = (top_z - r) + (r + lift) * np.cos(theta)
    return np.stack(np.broadcast_arrays(x, y, z), axis=-1), theta


@pytest.mark.parametrize("s, r, top_z", [(0.8, 0.1, 0.0), (2.0, 0.35, 0.01), (0.05, 0.7, -0.2)])
def test_loop_points_are_the_stadium(s, r, top_z):
    rng = np.random.default_rng(3)
    loop = belt.BeltLoop(s, r, top_z)
    u = rng.uniform(-3 * loop.length, 3 * loop.length, 500)
    y, lift = rng.uniform(-0.3, 0.3, 500), rng.uniform(0.0, 0.01, 500)
    p, theta = belt.loop_points(u, y, loop, lift)
    q, th = stadium(u, y, lift, s, r, top_z)
    assert np.allclose(p, q, rtol=0, atol=1e-12) and np.allclose(theta, th, rtol=0, atol=1e-12)
    # the outward normal: lifting moves the point along (sin theta, 0, cos theta)
    p0, _ = belt.loop_points(u, y, loop, 0.0)
    normal = np.stack([np.sin(theta), np.zeros_like(theta), np.cos(theta)], 1)
    assert np.allclose(p - p0, lift[:, None] * normal, atol=1e-12)
    # shapes broadcast like numpy: (n, 1) arc coordinates by (2,) lateral positions
    grid, _ = belt.loop_points(u[:7, None], np.array([-0.1, 0.1]), loop)
    assert grid.shape == (7, 2, 3)


def test_a_bad_loop_is_refused_with_its_name():
    with pytest.raises(ValueError, match="loop"):
        belt.loop_points([0.0], 0.0, belt.BeltLoop(1.0, 0.0))
    with pytest.raises(ValueError, match="spacing"):
        belt.conditioned_trail(1.0, Params(), belt.BeltLoop(1.0, 0.1), rail_x=0.0, spacing=0.0, size=4,
                               window=1.0)


@pytest.mark.parametrize("kind, t", [("linear", 0.37), ("linear", 8.4), ("radial_arm", 5.05),
                                     ("linear", 0.0)])
def test_conditioned_trail_is_eq_20_carried_round_the_loop(kind, t):
    params = Params.from_dict({"conditioner": {"kind": kind, "forgetting": 0.7}})
    L, r = params.tool.belt_length, 0.1
    loop = belt.BeltLoop(0.5 * L - math.pi * r, r, 0.0)
    v, T_p, N = params.process.pad_speed, params.belt_period, params.cycles
    ds, n, window, rail_x = 0.01, 512, 3.0 * T_p, -0.31
    tr = belt.conditioned_trail(t, params, loop, rail_x=rail_x, spacing=ds, size=n, window=window,
                                max_laps=8, lift=(0.001, 0.0002))
    # the same quantities evaluated term by term
    s = np.concatenate([[t], math.floor(t / ds) * ds - ds * np.arange(n - 1)])
    valid = (s >= 0.0) & (t - s <= window)
    s = np.where(valid, s, 0.0)
    x_c, y_c = conditioning.disk_position(s, params, rail_x=rail_x)
    k = np.floor((t - s) / T_p).astype(np.int64)
    valid &= k <= N
    lift = 0.001 + 0.0002 * (8 - np.minimum(k, 8))
    pos, theta = stadium(x_c + 0.5 * loop.span + v * (t - s), y_c, lift, loop.span, r, 0.0)
    assert np.array_equal(tr.valid, valid) and np.array_equal(tr.cycles, k)
    assert np.array_equal(tr.laid_at, s)
    assert np.allclose(tr.weights, np.where(valid, 0.7 ** k, 0.0), rtol=1e-14, atol=0)
    assert np.allclose(tr.positions, pos, rtol=0, atol=1e-12)
    assert np.allclose(tr.wxyz, np.stack([np.cos(theta / 2), 0 * theta, np.sin(theta / 2), 0 * theta], 1),
                       rtol=0, atol=1e-12)
    assert tr.laid_at[0] == t and tr.valid[0]  # the newest sample is under the disk now
