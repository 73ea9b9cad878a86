"""``POST /api/torques`` through the real app: the route returns what cmpmodel computes, and the
physics the paper states (Remarks 1 and 2) shows through it."""

from __future__ import annotations

import csv
import io
import math

import pytest

from cmpmodel import Params, torque, units


def post(client, body, **query):
    r = client.post("/api/torques", json=body, params=query)
    assert r.status_code == 200, r.text
    return r


def test_empty_body_is_the_paper_example(client):
    body = post(client, {}).json()
    p = Params()
    for m in torque.METHODS:
        ref = torque.steady_torques(p, m)
        for k in ("spindle_torque", "roller_torque", "roller_force", "lateral_force", "c0", "c1"):
            assert body["methods"][m][k] == pytest.approx(getattr(ref, k), rel=1e-12, abs=1e-12)
    assert client.post("/api/torques").json() == body  # no body at all: the same defaults


def test_headline_quantities(client):
    body = post(client, {}).json()
    ex = body["methods"]["exact"]
    R, pr = 0.15, units.to_si(3, "psi")
    # effective coefficient: belt pull over normal load
    load = pr * math.pi * R * R
    assert body["friction_coefficient"] == pytest.approx(ex["roller_force"] / load, rel=1e-12)
    assert body["torque_ratio"] == pytest.approx(ex["spindle_torque"] / ex["roller_torque"], rel=1e-12)
    # roller torque = roller radius x belt pull (eq. 12), default roller radius 0.1 m
    assert ex["roller_torque"] == pytest.approx(0.1 * ex["roller_force"], rel=1e-12)
    # Remark 1: M_s << M_r
    assert ex["spindle_torque"] < 0.2 * ex["roller_torque"]
    # approximation errors relative to exact
    for m in ("linear", "fast_pad"):
        for k in ("spindle_torque", "roller_torque"):
            rel = body["methods"][m][k] / ex[k] - 1
            assert body["errors"][m][k] == pytest.approx(rel, rel=1e-9, abs=1e-15)


def test_spindle_torque_falls_with_pad_speed_and_rises_with_carrier_speed(client):
    # Remark 2: in the fast-pad regime M_s ~ p pi R^4 omega (c0 / (4 v_p) + c1 / 2)
    speeds = [units.to_si(v, "ft/min") for v in (150, 300, 600)]
    ms = [post(client, {"process": {"pad_speed": v}}).json()["methods"]["exact"]["spindle_torque"]
          for v in speeds]
    assert ms[0] > ms[1] > ms[2]
    mr = [post(client, {"process": {"pad_speed": v}}).json()["methods"]["exact"]["roller_torque"]
          for v in speeds]
    # eq. (10): M_s(v0)/M_s(v2) = (c0/(4 v0) + c1/2) / (c0/(4 v2) + c1/2), c0 ~ mu_c, c1 ~ sigma2
    def fast_pad(v):
        return 0.35 / (4 * v) + 0.005 / 2

    assert ms[0] / ms[2] == pytest.approx(fast_pad(speeds[0]) / fast_pad(speeds[2]), rel=0.05)
    # while the roller torque hardly moves (eq. 14: M_r ~ r p pi R^2 (c0 + c1 v_p))
    assert mr[2] / mr[0] < 1.1
    w = [units.to_si(x, "rpm") for x in (5, 10, 20)]
    ms_w = [post(client, {"process": {"carrier_speed": x}}).json()["methods"]["exact"]["spindle_torque"]
            for x in w]
    assert ms_w[0] < ms_w[1] < ms_w[2]
    # nearly proportional to omega at 200 ft/min while omega R << v_p (eq. 10)
    assert ms_w[2] / ms_w[0] == pytest.approx(4.0, rel=0.02)


def test_torques_scale_linearly_with_pressure(client):
    a = post(client, {"process": {"pressure": 10000.0}}).json()["methods"]["exact"]
    b = post(client, {"process": {"pressure": 20000.0}}).json()["methods"]["exact"]
    assert b["spindle_torque"] == pytest.approx(2 * a["spindle_torque"], rel=1e-12)
    assert b["roller_torque"] == pytest.approx(2 * a["roller_torque"], rel=1e-12)


def test_no_carrier_rotation_no_spindle_torque(client):
    body = post(client, {"process": {"carrier_speed": 0.0}}).json()
    assert body["methods"]["exact"]["spindle_torque"] == 0.0
    assert body["E_s"] == 0.0
    assert body["E_r"] == pytest.approx(math.pi * 0.15**2, rel=1e-14)


def test_fast_pad_method_is_absent_at_pad_rest(client):
    body = post(client, {"process": {"pad_speed": 0.0}}).json()
    assert body["methods"]["fast_pad"] is None
    assert body["errors"]["fast_pad"] == {"spindle_torque": None, "roller_torque": None}
    assert body["methods"]["exact"]["roller_force"] == pytest.approx(0.0, abs=1e-9)


def test_csv_has_one_row_per_method_and_matches_json(client):
    payload = post(client, {"process": {"pad_speed": 2.0}}).json()
    r = post(client, {"process": {"pad_speed": 2.0}}, format="csv")
    assert r.headers["content-type"].startswith("text/csv")
    assert "attachment" in r.headers["content-disposition"]
    rows = list(csv.DictReader(io.StringIO(r.text)))
    assert [row["method"] for row in rows] == list(torque.METHODS)
    assert "spindle_torque [N·m]" in rows[0] and "roller_force [N]" in rows[0]
    for row in rows:
        m = payload["methods"][row["method"]]
        assert float(row["spindle_torque [N·m]"]) == m["spindle_torque"]
        assert float(row["roller_torque [N·m]"]) == m["roller_torque"]


def test_drive_torque_follows_the_tool_kind(client):
    linear = post(client, {}).json()
    assert linear["tool"] == "linear" and linear["drive_torque"] == "roller_torque"
    ex = linear["methods"]["exact"]
    assert ex["friction_force"] == pytest.approx(ex["roller_force"], rel=1e-12)
    assert ex["platen_torque"] is None and ex["orbital_drive_torque"] is None
    # a rotary platen far away turning slowly is a belt: Omega e = v_p and omega - Omega = omega_linear
    e, v_p, w = 20.0, 1.016, units.to_si(20, "rpm")
    big = {"tool": {"kind": "rotary", "center_offset": e, "platen_speed": v_p / e},
           "process": {"carrier_speed": w + v_p / e}}
    rot = post(client, big).json()
    assert rot["drive_torque"] == "platen_torque" and rot["methods"]["exact"]["roller_torque"] is None
    r = rot["methods"]["exact"]
    assert rot["sliding_speed"] == pytest.approx(v_p) and rot["relative_spin"] == pytest.approx(w)
    assert r["spindle_torque"] == pytest.approx(ex["spindle_torque"], rel=1e-9)
    assert r["friction_force"] == pytest.approx(ex["roller_force"], rel=1e-9)
    # the platen drive supplies e F - M_s about the platen center
    assert r["platen_torque"] == pytest.approx(e * r["friction_force"] - r["spindle_torque"], rel=1e-12)
    assert rot["torque_ratio"] == pytest.approx(r["spindle_torque"] / r["platen_torque"], rel=1e-12)
    assert set(rot["errors"]["fast_pad"]) == {"spindle_torque", "platen_torque"}
    rows = list(csv.DictReader(io.StringIO(post(client, big, format="csv").text)))
    assert "platen_torque [N·m]" in rows[0] and "roller_torque [N·m]" not in rows[0]
    orb = post(client, {"tool": {"kind": "orbital"}}).json()
    assert orb["drive_torque"] == "orbital_drive_torque"
    assert orb["methods"]["exact"]["orbital_drive_torque"] > 0


def test_the_routes_a_slider_step_asks_for_are_matched_first():
    """A request is matched against the app's routes in order (one regular expression each): the
    batch and the model routes the page asks for at each slider step lead the API, ahead of the
    routes a page asks for once (parameters, units, presets) and the studies, jobs and health routes."""
    from cmp_explorer.main import API_ROUTERS
    from fastapi.routing import APIRoute

    paths = [r.path for router in API_ROUTERS for r in router.routes if isinstance(r, APIRoute)]
    step = ["/batch", "/torques", "/simulate", "/conditioning", "/kinematics", "/friction"]
    first = [p for p in paths if any(p.startswith(s) for s in step)]
    assert paths[:len(first)] == first and len(first) >= len(step)
    assert paths.index("/parameters") > len(first)
