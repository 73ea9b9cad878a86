"""Tests of cmpmodel.identification: the static fit of the friction parameters to steady torques.

The fit is checked against the truth of noise-free synthetic points, against
ordinary weighted linear least squares where the steady model is linear in
the fitted parameters, and against the 1/sqrt(N) shrinking of its intervals
when every condition is measured N times.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import cmpmodel
from cmpmodel import Params, identification
from cmpmodel import monitor as mon
from cmpmodel.integrals import e_integrals
from tests.conftest import steady_torques_at

NO_COND = {"conditioner": {"enabled": False}}


def test_the_fit_is_one_function_under_its_old_names():
    assert cmpmodel.fit_steady is identification.fit_steady is mon.fit_steady
    assert mon.SteadyFit is identification.SteadyFit and mon.steady_points is identification.steady_points
    assert mon.FIT_PARAMETERS == ("mu_c", "mu_s", "stribeck_velocity", "sigma2", "theta")


def test_noise_free_points_give_back_the_true_parameters():
    # slow pads put sliding speeds near v_s on the wafer: mu_s and v_s are identifiable, theta never is
    truth = Params.from_dict({"friction": {"mu_c": 0.3, "mu_s": 0.45, "stribeck_velocity": 0.02,
                                           "sigma2": 0.008}, **NO_COND})
    conds = [(p, v, w) for p in (1e4, 3e4) for v in (0.005, 0.02, 0.05, 0.3, 1.0, 2.0) for w in (0.5, 2.0)]
    P = np.array(conds)
    mr, ms = steady_torques_at(truth, conds)
    fit = identification.fit_steady(P[:, 0], P[:, 1], P[:, 2], mr, ms, params=Params.from_dict(NO_COND),
                                    roller_std=0.05, spindle_std=0.05)
    assert fit.converged and fit.held == ("theta",)
    for k in ("mu_c", "mu_s", "stribeck_velocity", "sigma2"):
        assert fit.estimates[k] == pytest.approx(getattr(truth.friction, k), rel=1e-6), k
        lo, hi = fit.ci[k]
        assert lo < fit.estimates[k] < hi
    assert fit.residual_std < 1e-6  # [N·m]: the model goes through every point
    assert fit.combinations["mu_c/theta"]["value"] == pytest.approx(0.3, rel=1e-6)


def _linear_design(conds, R, r_roll, roller_std, spindle_std):
    """Weighted design of M_r = r p (c0 E_r + sigma2 pi R^2 v_p), M_s = p (c0 E_s + sigma2 pi omega R^4 / 2).

    The exact steady torques at theta = 1 when no sliding speed on the wafer is
    near v_s (eqs. 5, 7, 8, 11-13 of Yi 2005).
    """
    rows = []
    for p, v, w in conds:
        E_s, E_r = e_integrals(v, w, R)
        rows.append(np.array([r_roll * p * E_r, r_roll * p * math.pi * R * R * v]) / roller_std)
    for p, v, w in conds:
        E_s, E_r = e_integrals(v, w, R)
        rows.append(np.array([p * E_s, p * math.pi * w * R**4 / 2.0]) / spindle_std)
    return np.array(rows)


def test_where_the_model_is_linear_the_fit_is_weighted_linear_least_squares():
    # fast pads (slowest sliding speed >= 0.2 m/s, v_s = 0.01 m/s): the torques are linear in mu_c and
    # sigma2, so the estimates, standard deviations and interval widths are those of ordinary weighted
    # least squares, computed here directly with numpy
    base = Params.from_dict(NO_COND)
    truth = base.updated({"friction": {"mu_c": 0.32, "sigma2": 0.009}})
    conds = [(p, v, w) for p in (1e4, 2e4, 3e4) for v in (0.5, 1.0, 2.0) for w in (1.0, 2.0)]
    P = np.array(conds)
    mr, ms = steady_torques_at(truth, conds)
    rng = np.random.default_rng(21)
    roller_std, spindle_std = 0.05, 0.02
    yr = mr + rng.normal(0.0, roller_std, mr.size)
    ys = ms + rng.normal(0.0, spindle_std, ms.size)
    fit = identification.fit_steady(P[:, 0], P[:, 1], P[:, 2], yr, ys, params=base, fit=("mu_c", "sigma2"),
                                    roller_std=roller_std, spindle_std=spindle_std)
    X = _linear_design(conds, base.wafer.radius, base.tool.roller_radius, roller_std, spindle_std)
    y = np.concatenate([yr / roller_std, ys / spindle_std])
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    cov = np.linalg.inv(X.T @ X)
    assert fit.held == () and fit.converged
    np.testing.assert_allclose([fit.estimates["mu_c"], fit.estimates["sigma2"]], coef, rtol=1e-7)
    np.testing.assert_allclose([fit.std["mu_c"], fit.std["sigma2"]], np.sqrt(np.diag(cov)), rtol=1e-5)
    rss = float(np.sum((y - X @ coef) ** 2))
    assert fit.residual_std == pytest.approx(math.sqrt(rss / (y.size - 2)), rel=1e-6)
    z = 1.959963984540054  # 97.5 % normal quantile (34 degrees of freedom: no Student-t correction)
    for k in ("mu_c", "sigma2"):
        sd_log = fit.std[k] / fit.estimates[k]
        lo, hi = fit.ci[k]
        assert lo == pytest.approx(fit.estimates[k] * math.exp(-z * sd_log), rel=1e-9)
        assert hi == pytest.approx(fit.estimates[k] * math.exp(z * sd_log), rel=1e-9)


def test_intervals_shrink_as_one_over_the_root_of_the_repeats():
    # every condition measured 4 times with the same std: the information is 4 times larger, the
    # standard deviations half, the intervals nested
    base = Params.from_dict(NO_COND)
    truth = base.updated({"friction": {"mu_c": 0.32, "sigma2": 0.009}})
    conds = [(p, v, w) for p in (1e4, 3e4) for v in (0.5, 2.0) for w in (1.0, 2.0)]
    mr, ms = steady_torques_at(truth, conds)
    fits = []
    for repeats in (1, 4):
        P = np.array(conds * repeats)
        fits.append(identification.fit_steady(P[:, 0], P[:, 1], P[:, 2], np.tile(mr, repeats),
                                              np.tile(ms, repeats), params=base, fit=("mu_c", "sigma2"),
                                              roller_std=0.05, spindle_std=0.05))
    once, four = fits
    for k in ("mu_c", "sigma2"):
        assert four.estimates[k] == pytest.approx(getattr(truth.friction, k), rel=1e-7)
        assert four.std[k] == pytest.approx(once.std[k] / 2.0, rel=1e-6)
        assert once.ci[k][0] < four.ci[k][0] < four.ci[k][1] < once.ci[k][1]
    assert four.n_points == 4 * once.n_points


def test_a_parameter_the_conditions_cannot_separate_is_held_and_named():
    # theta alone (with mu_c fitted) is the exact symmetry of the steady model: it is held, the ratio stays
    base = Params.from_dict(NO_COND)
    conds = [(p, v, w) for p in (1e4, 3e4) for v in (0.5, 2.0) for w in (1.0, 2.0)]
    P = np.array(conds)
    mr, ms = steady_torques_at(base.updated({"friction": {"mu_c": 0.3}}), conds)
    fit = identification.fit_steady(P[:, 0], P[:, 1], P[:, 2], mr, ms, params=base, fit=("mu_c", "theta"),
                                    roller_std=0.05)
    assert fit.held == ("theta",) and fit.std["theta"] is None and fit.ci["theta"] is None
    assert fit.warnings[0].startswith("theta, mu_c: not separately identifiable")
    d = fit.null_directions[0]
    np.testing.assert_allclose(np.abs([d["mu_c"], d["theta"]]), [2**-0.5, 2**-0.5], atol=1e-6)
    assert fit.estimates["mu_c"] == pytest.approx(0.3, rel=1e-7)
