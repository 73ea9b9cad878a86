"""Local elasticities against the fast-pad scaling laws; Sobol' indices against published values."""

import math

import numpy as np
import pytest

from cmpmodel import ParameterError, Params, local_sensitivity, sobol
from cmpmodel.units import to_si

# a fast-pad point: the pad (10 m/s) outruns the wafer edge (0.5 rad/s x 0.15 m = 0.075 m/s) 130-fold
FAST = Params.from_dict({"process": {"pad_speed": 10.0, "carrier_speed": 0.5}})


def test_elasticities_follow_the_fast_pad_scaling_laws():
    r = local_sensitivity(FAST, ["spindle_torque", "roller_torque"])
    # M_r = r_roll p [c0 E_r + c1 pi R^2 v_p] with E_r -> pi R^2 (eqs. 11-14): exactly linear in p and r_roll;
    # the exact E_r deviates from pi R^2 by O((omega R / v_p)^2) ~ 6e-5, the step error is O(h^2) = 1e-6
    assert r["roller_torque", "process.pressure"] == pytest.approx(1.0, abs=1e-8)
    assert r["roller_torque", "tool.roller_radius"] == pytest.approx(1.0, abs=1e-8)
    assert r["roller_torque", "wafer.radius"] == pytest.approx(2.0, abs=1e-3)
    # M_s = p omega R^4 pi [c0 / (4 v_p) + c1 / 2] (eqs. 7, 10): proportional to omega and to R^4
    assert r["spindle_torque", "process.carrier_speed"] == pytest.approx(1.0, abs=1e-3)
    assert r["spindle_torque", "wafer.radius"] == pytest.approx(4.0, abs=1e-3)
    assert r["spindle_torque", "process.pressure"] == pytest.approx(1.0, abs=1e-8)
    # the friction coefficients enter as 1/theta (eq. 4): elasticity -1 of the Coulomb and Stribeck part
    c0, c1 = 0.35, 0.005  # mu_c / theta and sigma2 at v_p >> v_s
    share = c0 * math.pi / 4 / 10.0 / (c0 * math.pi / 4 / 10.0 + c1 * math.pi / 2)
    assert r["spindle_torque", "friction.theta"] == pytest.approx(-share, rel=1e-3)
    assert r.kinds[r.parameters.index("process.pressure")] == "elasticity"
    assert r.output_values["roller_torque"] > 0


def test_parameters_are_those_of_the_tool_and_zero_values_use_the_range():
    r = local_sensitivity(FAST, "spindle_torque")
    assert "process.pad_speed" in r.parameters and "tool.platen_speed" not in r.parameters
    assert "conditioner.cycles" not in r.parameters  # an integer (and null): no derivative
    rot = local_sensitivity(Params.from_dict({"tool": {"kind": "rotary"}}), "platen_torque")
    assert "tool.platen_speed" in rot.parameters and "process.pad_speed" not in rot.parameters
    # sigma2 = 0: the range-scaled derivative (dM_r/dsigma2) span / M_r, with M_r linear in sigma2
    p = FAST.updated({"friction": {"sigma2": 0.0}})
    z = local_sensitivity(p, "roller_force", ["friction.sigma2"])
    assert z.kinds == ("range",)
    R, v, pr = p.wafer.radius, p.process.pad_speed, p.process.pressure
    slope = pr * math.pi * R * R * v  # dF_r / dsigma2 (eq. 11)
    assert z["roller_force", "friction.sigma2"] == pytest.approx(slope * z.spans["friction.sigma2"]
                                                                 / z.output_values["roller_force"], rel=1e-6)


@pytest.mark.parametrize("pad_speed", [1.0, 1.02, 1.04, 1.05])
def test_a_parameter_without_effect_has_elasticity_zero_not_rounding_noise(pad_speed):
    # the transport delay t_d (eq. 19) shifts the conditioning ripple in time: its peak-to-peak stays;
    # the differences alone give +-1e-12 of either sign, which the tornado would show as a bar
    p = Params().updated({"process": {"pad_speed": pad_speed}})
    r = local_sensitivity(p, "roller_ripple", ["conditioner.delay", "conditioner.disk_radius"])
    assert r["roller_ripple", "conditioner.delay"] == 0.0
    assert abs(r["roller_ripple", "conditioner.disk_radius"]) > 0.1  # a real effect, resolved


def test_local_bad_inputs_name_the_field():
    with pytest.raises(ParameterError) as err:
        local_sensitivity(FAST, "spindle_torque", ["friction.muc"])
    assert err.value.path == "friction.muc" and "friction.mu_c" in err.value.allowed
    with pytest.raises(ParameterError) as err:
        local_sensitivity(FAST, "torque")
    assert err.value.path == "outputs" and "spindle_torque" in str(err.value)


ISHIGAMI_S1 = (0.3139, 0.4424, 0.0)  # Ishigami & Homma (1990), a = 7, b = 0.1
ISHIGAMI_ST = (0.5576, 0.4424, 0.2437)


def _ishigami(X, a=7.0, b=0.1):
    return np.sin(X[:, 0]) + a * np.sin(X[:, 1]) ** 2 + b * X[:, 2] ** 4 * np.sin(X[:, 0])


def test_sobol_reproduces_the_ishigami_indices():
    names = ["x1", "x2", "x3"]
    r = sobol(None, "y", names, {n: (-math.pi, math.pi) for n in names}, samples=1024, seed=0,
              model=_ishigami)
    assert r.evaluations == 1024 * 5
    for j in range(3):
        assert abs(r.S1[0, j] - ISHIGAMI_S1[j]) <= r.S1_conf[0, j] < 0.1
        assert abs(r.ST[0, j] - ISHIGAMI_ST[j]) <= r.ST_conf[0, j] < 0.1
    again = sobol(None, "y", names, {n: (-math.pi, math.pi) for n in names}, samples=1024, seed=0,
                  model=_ishigami)
    assert np.array_equal(again.S1, r.S1) and np.array_equal(again.ST_conf, r.ST_conf)


def test_sobol_of_the_roller_torque_is_that_of_a_product():
    # M_r = r_roll * p * f (uniform pressure): a product of two independent uniforms X1 X2, whose
    # indices are S1_i = Var(X_i) E[X_j]^2 / V and ST_i = Var(X_i) E[X_j^2] / V, V = E[X1^2]E[X2^2] - E^2
    ranges = {"process.pressure": (to_si(1, "psi"), to_si(8, "psi")), "tool.roller_radius": (0.05, 0.3)}
    r = sobol(Params(), "roller_torque", list(ranges), ranges, samples=512, seed=1)
    m = [(lo + hi) / 2 for lo, hi in ranges.values()]
    var = [(hi - lo) ** 2 / 12 for lo, hi in ranges.values()]
    m2 = [v + mm * mm for v, mm in zip(var, m)]
    V = m2[0] * m2[1] - (m[0] * m[1]) ** 2
    for i, j in ((0, 1), (1, 0)):
        assert abs(r.S1[0, i] - var[i] * m[j] ** 2 / V) <= r.S1_conf[0, i]
        assert abs(r.ST[0, i] - var[i] * m2[j] / V) <= r.ST_conf[0, i]


def test_sobol_default_ranges_are_the_sliders_and_log_sliders_sample_in_log():
    r = sobol(Params(), "spindle_torque", ["process.pressure", "friction.stribeck_velocity"], samples=64)
    assert r.ranges["process.pressure"] == (to_si(0.5, "psi"), to_si(8, "psi"))
    assert r.log_scale == {"process.pressure": False, "friction.stribeck_velocity": True}
    assert r.S1.shape == (1, 2)


@pytest.mark.parametrize("kwargs, path", [
    ({"samples": 1000}, "samples"),
    ({"ranges": {"process.pressure": (0.0, 5e5)}}, "process.pressure"),
    ({"ranges": {"process.pressure": (2e4, 1e4)}}, "process.pressure"),
    ({"ranges": {"wafer.radius": (0.1, 0.2)}}, "ranges.wafer.radius"),
    ({"parameters": ["process.speed"]}, "process.speed"),
    ({"outputs": "platen_torque"}, "outputs"),
])
def test_sobol_bad_inputs_name_the_field(kwargs, path):
    args = {"outputs": "spindle_torque", "parameters": ["process.pressure"], "samples": 64, **kwargs}
    with pytest.raises(ParameterError) as err:
        sobol(Params(), **args)
    assert err.value.path == path
