"""``POST /api/sensitivity`` through the real app: local elasticities and Sobol' indices equal
those of ``cmpmodel.sensitivity``, show the physics (M_r is proportional to p), carry the
registry's labels, and every bad input is a 422 naming the field."""

from __future__ import annotations

import pytest

from cmpmodel import Params, local_sensitivity, sobol
from cmpmodel.params import PARAMETER_BY_PATH
from tests.conftest import api_client


def ok(r):
    assert r.status_code == 200, r.text
    return r.json()


def error(r):
    assert r.status_code == 422, (r.status_code, r.text)
    (item,) = r.json()["detail"]
    assert set(item) >= {"loc", "field", "msg", "allowed"} and item["field"] in item["msg"]
    return item


LOCAL = {"method": "local", "outputs": ["roller_torque", "spindle_torque"],
         "parameters": ["process.pressure", "wafer.radius", "process.carrier_speed", "conditioner.delta_mu",
                        "conditioner.delay"]}


def test_local_elasticities_equal_the_library_and_roller_torque_is_proportional_to_pressure(client):
    out = ok(client.post("/api/sensitivity", json={"sensitivity": LOCAL}))
    ref = local_sensitivity(Params(), LOCAL["outputs"], LOCAL["parameters"])
    assert out["method"] == "local" and out["outputs"] == LOCAL["outputs"]
    assert out["parameters"] == LOCAL["parameters"]
    for i, o in enumerate(ref.outputs):
        for j, p in enumerate(ref.parameters):
            assert out["elasticities"][o][p] == ref.values[i, j]
        assert out["output_values"][o] == ref.output_values[o]
    # belt pull = friction per unit load x load: M_r = r F with F proportional to p (eqs. 11, 12)
    assert out["elasticities"]["roller_torque"]["process.pressure"] == pytest.approx(1.0, abs=1e-6)
    # the conditioner does not enter the steady torques
    assert out["elasticities"]["roller_torque"]["conditioner.delta_mu"] == 0.0
    assert out["kinds"] == {p: ("range" if p == "conditioner.delay" else "elasticity")
                            for p in LOCAL["parameters"]}
    assert out["spans"]["conditioner.delay"] == 2.0 and out["step"] == 1e-3
    assert out["units"]["process.pressure"] == "Pa" and out["units"]["roller_torque"] == "N·m"


def test_local_result_carries_the_registry_labels_and_a_reading_of_each_value(client):
    out = ok(client.post("/api/sensitivity", json={"sensitivity": LOCAL}))
    for p in LOCAL["parameters"]:
        spec = PARAMETER_BY_PATH[p]
        info = out["parameter_info"][p]
        assert info["symbol"] == spec.symbol and info["description"] == spec.description
        assert info["unit"] == spec.unit and info["equation"] == spec.equation
        assert spec.description.startswith(info["summary"].rstrip("."))
    assert out["output_info"]["roller_torque"]["label"] == "roller torque M_r"
    reasons = out["reasons"]["roller_torque"]
    e = out["elasticities"]["roller_torque"]["wafer.radius"]
    assert reasons["wafer.radius"].startswith(f"1 % more R changes roller torque M_r by {e:+.3g} %")
    assert "eqs. (5), (8), (13)" in reasons["wafer.radius"] and "eqs. (11), (12)" in reasons["wafer.radius"]
    assert reasons["conditioner.delta_mu"].startswith("roller torque M_r does not change with Δμ")
    assert reasons["conditioner.delay"].startswith("roller torque M_r does not change with t_d")


def test_a_parameter_at_zero_gets_the_range_scaled_form_and_its_reading(client):
    body = {"process": {"carrier_speed": 0.0},
            "sensitivity": {"outputs": ["roller_torque", "spindle_torque"],
                            "parameters": ["process.carrier_speed"]}}
    out = ok(client.post("/api/sensitivity", json=body))
    spec = PARAMETER_BY_PATH["process.carrier_speed"]
    assert out["kinds"] == {"process.carrier_speed": "range"}
    assert out["spans"]["process.carrier_speed"] == spec.slider_max - spec.slider_min
    value = out["elasticities"]["roller_torque"]["process.carrier_speed"]
    assert value < 0  # the spin turns part of the friction sideways: less belt pull
    assert f"over its slider span of {spec.slider_max - spec.slider_min:g} rad/s" in \
        out["reasons"]["roller_torque"]["process.carrier_speed"]
    # without rotation there is no spindle torque, hence no relative change of it
    assert out["output_values"]["spindle_torque"] == 0.0
    assert out["elasticities"]["spindle_torque"]["process.carrier_speed"] is None
    assert "zero or undefined" in out["reasons"]["spindle_torque"]["process.carrier_speed"]


def test_empty_body_is_the_local_sensitivity_of_the_spindle_torque_to_every_real_parameter(client):
    out = ok(client.post("/api/sensitivity", json={}))
    ref = local_sensitivity(Params(), "spindle_torque")
    assert out["parameters"] == list(ref.parameters) and out["outputs"] == ["spindle_torque"]
    assert "conditioner.cycles" not in out["parameters"] and "conditioner.half_range" not in out["parameters"]
    assert [out["elasticities"]["spindle_torque"][p] for p in ref.parameters] == pytest.approx(
        ref.values[0].tolist(), rel=1e-12)


SOBOL = {"method": "sobol", "outputs": ["roller_torque", "spindle_torque"],
         "parameters": ["process.pressure", "process.carrier_speed", "friction.sigma0"],
         "samples": 128, "seed": 7,
         "ranges": {"process.pressure": [1e4, 4e4]}}


def test_sobol_indices_equal_the_library_for_the_requested_parameters(client):
    out = ok(client.post("/api/sensitivity", json={"sensitivity": SOBOL}))
    ref = sobol(Params(), SOBOL["outputs"], SOBOL["parameters"], SOBOL["ranges"], samples=128, seed=7)
    assert out["parameters"] == SOBOL["parameters"] and set(out["indices"]) == set(SOBOL["outputs"])
    for i, o in enumerate(ref.outputs):
        assert set(out["indices"][o]) == set(SOBOL["parameters"])
        for j, p in enumerate(ref.parameters):
            ix = out["indices"][o][p]
            for k in ("S1", "S1_conf", "ST", "ST_conf"):
                assert ix[k] == getattr(ref, k)[i, j], (o, p, k)
            # first-order <= total within the estimators' confidence
            assert ix["S1"] <= ix["ST"] + ix["S1_conf"] + ix["ST_conf"]
    assert out["ranges"]["process.pressure"] == [1e4, 4e4]
    spec = PARAMETER_BY_PATH["process.carrier_speed"]
    assert out["ranges"]["process.carrier_speed"] == [spec.slider_min, spec.slider_max]
    assert out["log_scale"] == {"process.pressure": False, "process.carrier_speed": False,
                                "friction.sigma0": True}
    assert out["samples"] == 128 and out["evaluations"] == 128 * (3 + 2) and out["seed"] == 7
    # M_r is proportional to p, which carries most of its variance over these ranges; the steady
    # friction sigma0 z = g(v) does not depend on the bristle stiffness (eq. 2 at steady state)
    roller = out["indices"]["roller_torque"]
    assert roller["process.pressure"]["ST"] > 2 * roller["process.carrier_speed"]["ST"] > 0
    assert roller["friction.sigma0"]["S1"] == 0 and roller["friction.sigma0"]["ST"] == 0
    assert out["parameter_info"]["friction.sigma0"]["symbol"] == "σ_0"
    assert "elasticities" not in out and "indices" in out


@pytest.mark.parametrize("options, loc, says, allowed_has", [
    ({"outputs": ["roller_torq"]}, ["outputs", 0], "unknown output", "roller_torque"),
    ({"outputs": ["spindle_torque", "platen_torque"]}, ["outputs", 1], "does not apply", "roller_torque"),
    ({"parameters": ["process.pressur"]}, ["parameters", 0], "unknown parameter", "process.pressure"),
    ({"parameters": ["process.pressure", "conditioner.cycles"]}, ["parameters", 1], "integer", "float"),
    ({"parameters": ["conditioner.half_range"]}, ["parameters", 0], "null", "[0, 2] m"),
    ({"parameters": ["tool.orbit_speed"]}, ["parameters", 0], "does not apply", "process.pressure"),
    ({"parameters": []}, ["parameters"], "at least one", None),
    ({"method": "sobol", "parameters": ["process.pressure"], "samples": 100}, ["samples"], "power of 2",
     "power of 2"),
    ({"method": "sobol", "parameters": ["process.pressure"], "samples": 8,
      "ranges": {"process.pressure": [1e4, 9e5]}}, ["ranges", "process.pressure"], "9", "[0, 200000] Pa"),
    ({"method": "sobol", "parameters": ["process.pressure"], "samples": 8,
      "ranges": {"process.pressure": [3e4, 1e4]}}, ["ranges", "process.pressure"], "empty", "[0, 200000] Pa"),
    ({"method": "sobol", "parameters": ["process.pressure"], "samples": 8,
      "ranges": {"process.pressure": [1e4]}}, ["ranges", "process.pressure"], "[low, high]",
     "[0, 200000] Pa"),
    ({"method": "sobol", "parameters": ["process.pressure"], "samples": 8,
      "ranges": {"wafer.radius": [0.1, 0.2]}}, ["ranges", "wafer.radius"], "not among", "process.pressure"),
    ({"method": "global"}, ["method"], "local", "local"),
    ({"step": 0.5}, ["step"], "0.5", "0.1"),
    ({"seed": -1}, ["seed"], "-1", "0"),
    ({"sample": 8}, ["sample"], "unknown field", "samples"),
])
def test_bad_inputs_are_422_naming_the_field_and_what_is_allowed(client, options, loc, says, allowed_has):
    item = error(client.post("/api/sensitivity", json={"sensitivity": options}))
    assert item["loc"] == ["body", "sensitivity", *loc]
    assert says in item["msg"], item
    assert allowed_has is None or allowed_has in item["allowed"], item


def test_sobol_samples_are_bounded_by_the_running_apps_setting():
    body = {"sensitivity": {"method": "sobol", "parameters": ["process.pressure"], "samples": 64}}
    with api_client(max_sobol_samples=32) as small:
        item = error(small.post("/api/sensitivity", json=body))
        assert item["loc"] == ["body", "sensitivity", "samples"] and item["value"] == 64
        assert "max_sobol_samples" in item["msg"] and item["allowed"] == "a power of 2 from 2 to 32"
        body["sensitivity"]["samples"] = 32
        assert ok(small.post("/api/sensitivity", json=body))["samples"] == 32
    with api_client() as default:
        body["sensitivity"]["samples"] = 64
        assert ok(default.post("/api/sensitivity", json=body))["samples"] == 64
        body["sensitivity"]["samples"] = 8192
        assert "4,096" in error(default.post("/api/sensitivity", json=body))["msg"]


def test_local_method_ignores_the_sobol_sample_limit():
    with api_client(max_sobol_samples=2) as c:
        body = {"sensitivity": {"parameters": ["process.pressure"], "samples": 4096}}
        ok(c.post("/api/sensitivity", json=body))


def test_a_study_past_the_time_limit_stops_with_a_422():
    with api_client(max_sweep_seconds=0.0) as c:
        item = error(c.post("/api/sensitivity", json={"sensitivity": {"method": "sobol", "samples": 64,
                                                                      "parameters": ["process.pressure"]}}))
    assert item["loc"] == ["body", "sensitivity"] and "max_sweep_seconds" in item["msg"]


def test_a_parameter_the_ripple_does_not_use_is_zero_unevaluated_and_says_so(client):
    body = {"sensitivity": {"method": "local", "outputs": ["roller_ripple"]}}
    out = ok(client.post("/api/sensitivity", json=body))
    unread = out["unread"]["roller_ripple"]
    assert "process.carrier_speed" in unread and "process.pressure" not in unread
    assert out["evaluations"] == 1 + 2 * (len(out["parameters"]) - len(unread))
    assert out["elasticities"]["roller_ripple"]["process.carrier_speed"] == 0.0
    assert out["elasticities"]["roller_ripple"]["process.pressure"] == pytest.approx(1.0, abs=1e-6)
    reason = out["reasons"]["roller_ripple"]["process.carrier_speed"]
    assert "does not depend on ω at this setting" in reason, reason
