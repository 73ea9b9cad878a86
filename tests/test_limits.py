"""Resource limits of app.settings.Settings: each is enforced with a 4xx that names the limit, and a
request just inside it is served."""

from __future__ import annotations

import json

import pytest
from cmp_explorer.main import create_app
from cmp_explorer.security import BodySizeLimit
from cmp_explorer.settings import Settings, get_settings
from fastapi import FastAPI, WebSocket
from fastapi.testclient import TestClient

from cmpmodel import Params, conditioning
from tests.conftest import api_client

LIMITS = get_settings()  # the schema's field limits are those of the process settings


def small_client(**limits) -> TestClient:
    return api_client(**limits)


def only_error(r, status=422) -> dict:
    assert r.status_code == status, (r.status_code, r.text[:500])
    (item,) = r.json()["detail"]
    assert item["msg"] and item["allowed"]
    return item


def test_limits_live_in_the_one_settings_object(tmp_path):
    s = Settings()
    for name in ("max_grid_count", "max_simulation_steps", "max_duration", "max_series_points",
                 "max_recipe_steps", "max_body_bytes", "max_csv_bytes", "max_coverage_work",
                 "max_exact_seconds"):
        assert getattr(s, name) > 0
    e = Settings.from_env({"CMP_EXPLORER_MAX_BODY_BYTES": "1234", "CMP_EXPLORER_MAX_EXACT_SECONDS": "2.5"})
    assert e.max_body_bytes == 1234 and e.max_exact_seconds == 2.5
    # a setting whose default is made when the settings are (the packaged UI's folder)
    assert Settings.from_env({"CMP_EXPLORER_STATIC_DIR": str(tmp_path)}).static_dir == tmp_path


# -- grid points -------------------------------------------------------------------
@pytest.mark.parametrize("field", ["pad_speed_count", "carrier_speed_count"])
def test_map_grid_points(client, field):
    n = LIMITS.max_grid_count
    other = "carrier_speed_count" if field == "pad_speed_count" else "pad_speed_count"
    ok = client.post("/api/integrals/map", json={"grid": {field: n, other: 2}})
    assert ok.status_code == 200 and len(ok.json()["pad_speed" if field == "pad_speed_count"
                                                  else "carrier_speed"]) == n
    item = only_error(client.post("/api/integrals/map", json={"grid": {field: n + 1}}))
    assert item["field"] == f"grid.{field}" and item["value"] == n + 1
    assert item["allowed"] == f"[2, {n}]" and f"[2, {n}]" in item["msg"]


def test_field_and_curve_and_series_points(client):
    n = LIMITS.max_grid_count
    item = only_error(client.post("/api/kinematics", json={"field": {"grid": n + 1}}))
    assert item["field"] == "field.grid"
    m = LIMITS.max_series_points
    item = only_error(client.post("/api/friction", json={"curve": {"points": m + 1}}))
    assert item["field"] == "curve.points" and str(m) in item["allowed"]
    item = only_error(client.post("/api/pattern", json={"window": {"points": m + 1}}))
    assert item["field"] == "window.points" and str(m) in item["allowed"]
    assert client.post("/api/pattern", json={"window": {"points": m}}).status_code == 200


# -- samples and durations of a simulation -----------------------------------------
def test_simulation_samples_boundary():
    with small_client(max_simulation_steps=1000) as c:
        ok = c.post("/api/simulate", json={"simulation": {"duration": 50.0, "dt": 0.05}})
        assert ok.status_code == 200 and ok.json()["samples"] >= 1000
        item = only_error(c.post("/api/simulate", json={"simulation": {"duration": 50.0, "dt": 0.04}}))
        assert item["field"] == "simulation.dt" and item["value"] == 0.04
        assert "1,000 samples" in item["msg"] and item["allowed"] == ">= 0.05 s for this duration"
        # a recipe counts its total duration
        recipe = [{"duration": 30.0, "pressure": 2e4, "pad_speed": 1.0, "carrier_speed": 2.0}] * 2
        item = only_error(c.post("/api/simulate", json={"simulation": {"dt": 0.05, "recipe": recipe}}))
        assert item["field"] == "simulation.dt" and "over 60 s" in item["msg"]


def test_default_simulation_limit_is_reached_before_the_duration_limit(client):
    # the longest run at the finest allowed dt stays within max_simulation_steps
    d = LIMITS.max_duration
    dt = d / LIMITS.max_simulation_steps / 2
    item = only_error(client.post("/api/simulate", json={"simulation": {"duration": d, "dt": dt}}))
    assert item["field"] == "simulation.dt" and f"{LIMITS.max_simulation_steps:,}" in item["msg"]


@pytest.mark.parametrize("where", ["simulation", "window", "recipe"])
def test_durations(client, where):
    d = LIMITS.max_duration
    if where == "simulation":
        body, field = {"simulation": {"duration": d * 1.0001}}, "simulation.duration"
    elif where == "window":
        body, field = {"window": {"duration": d * 1.0001}}, "window.duration"
    else:
        step = {"duration": d * 1.0001, "pressure": 2e4, "pad_speed": 1.0, "carrier_speed": 2.0}
        body, field = {"simulation": {"recipe": [step]}}, "simulation.recipe[0].duration"
    url = "/api/pattern" if where == "window" else "/api/simulate"
    item = only_error(client.post(url, json=body))
    assert item["field"] == field and f"{d:g}" in item["allowed"]


def test_recipe_length(client):
    n = LIMITS.max_recipe_steps
    step = {"duration": 0.5, "pressure": 2e4, "pad_speed": 1.0, "carrier_speed": 2.0}
    ok = client.post("/api/simulate", json={"simulation": {"dt": 0.25, "recipe": [step] * n,
                                                           "series": ["spindle_torque"]}})
    assert ok.status_code == 200, ok.text[:300]
    item = only_error(client.post("/api/simulate", json={"simulation": {"recipe": [step] * (n + 1)}}))
    assert item["field"] == "simulation.recipe" and str(n) in item["msg"]


# -- request body size ---------------------------------------------------------------
def test_body_size_by_content_length():
    with small_client(max_body_bytes=2000) as c:
        inside = "{}" + " " * 1998  # exactly the limit: passes the middleware and parses as {}
        assert c.post("/api/torques", content=inside, headers={"Content-Type": "application/json"}
                      ).status_code == 200
        item = only_error(c.post("/api/torques", content=inside + " ",
                                 headers={"Content-Type": "application/json"}), 413)
        assert "2,001 bytes" in item["msg"] and "max_body_bytes" in item["msg"]
        assert item["allowed"] == "at most 2,000 bytes"


def test_body_size_of_a_chunked_stream_without_content_length():
    with small_client(max_body_bytes=2000) as c:
        def chunks(n):
            yield b'{"process": {"pressure": 20000'
            for _ in range(n):
                yield b" " * 100
            yield b"}}"

        ok = c.post("/api/torques", content=chunks(5), headers={"Content-Type": "application/json"})
        assert ok.status_code == 200
        r = c.post("/api/torques", content=chunks(50), headers={"Content-Type": "application/json"})
        assert "content-length" not in {k.lower() for k in r.request.headers}
        item = only_error(r, 413)
        assert "more than 2,000 bytes" in item["msg"] and "max_body_bytes" in item["msg"]


def test_default_body_limit_refuses_a_huge_string(client):
    huge = json.dumps({"tool": {"kind": "x" * (LIMITS.max_body_bytes + 10)}})
    item = only_error(client.post("/api/torques", content=huge, headers={"Content-Type": "application/json"}),
                      413)
    assert "max_body_bytes" in item["msg"]


def test_csv_upload_prefix_has_its_own_limit():
    seen = []

    async def echo(scope, receive, send):
        body = b""
        while True:
            m = await receive()
            body += m.get("body", b"")
            if not m.get("more_body"):
                break
        seen.append(len(body))
        await send({"type": "http.response.start", "status": 200, "headers": []})
        await send({"type": "http.response.body", "body": b"ok"})

    app = BodySizeLimit(echo, limit=100, limits_by_prefix={"/api/monitor": (1000, "max_csv_bytes")})
    c = TestClient(app)  # no lifespan: echo speaks HTTP only
    assert c.post("/api/monitor/analyze", content=b"x" * 1000).status_code == 200
    r = c.post("/api/monitor/analyze", content=b"x" * 1001)
    assert r.status_code == 413 and "max_csv_bytes" in r.json()["detail"][0]["msg"]
    assert c.post("/api/torques", content=b"x" * 101).status_code == 413
    assert seen == [1000]


def test_body_limit_leaves_websockets_lifespan_and_gets_alone():
    app = FastAPI()

    @app.get("/ping")
    def ping():
        return {"ok": True}

    @app.websocket("/ws")
    async def ws(websocket: WebSocket):
        await websocket.accept()
        await websocket.send_text("x" * 100)
        await websocket.close()

    with TestClient(BodySizeLimit(app, limit=0)) as c:  # lifespan passes through too
        assert c.get("/ping").json() == {"ok": True}
        with c.websocket_connect("/ws") as w:
            assert w.receive_text() == "x" * 100
        assert c.post("/ping", content=b"x").status_code == 413


# -- conditioning: coverage map work and exact-torque time ---------------------------
def test_coverage_work_estimate_scales_with_grid_and_sweeps():
    p = Params()
    w = conditioning.coverage_work(p, n_sweeps=30, n_xi=230, n_y=61)
    assert conditioning.coverage_work(p, n_sweeps=30, n_xi=460, n_y=61) == pytest.approx(2 * w)
    assert conditioning.coverage_work(p, n_sweeps=30, n_xi=230, n_y=122) == pytest.approx(2 * w)
    # laps = v_p n T_c / L (+ a constant): 10x the sweeps is about 10x the work
    assert 9.0 < conditioning.coverage_work(p, n_sweeps=300, n_xi=230, n_y=61) / w < 10.1
    with pytest.raises(ValueError, match="process.pad_speed"):
        conditioning.coverage_work(Params.from_dict({"process": {"pad_speed": 0.0}}))


def test_coverage_map_limit(client):
    ok = client.post("/api/conditioning", json={})
    assert ok.status_code == 200 and ok.json()["coverage"] is not None
    big = {"window": {"coverage_sweeps": 10_000, "coverage_xi": 800, "coverage_y": 400}}
    item = only_error(client.post("/api/conditioning", json=big))
    assert item["field"] == "window.coverage_sweeps" and item["value"] == 10_000
    assert "max_coverage_work" in item["msg"] and "sweeps" in item["allowed"]
    # the same map without coverage is served
    big["window"]["coverage"] = False
    big["window"]["exact"] = False
    assert client.post("/api/conditioning", json=big).status_code == 200
    # fast belt, slow sweep: even the default grid is refused
    item = only_error(client.post("/api/conditioning", json={
        "process": {"pad_speed": 20.0}, "conditioner": {"sweep_period": 600.0},
        "tool": {"belt_length": 0.7}}))
    assert item["field"] == "window.coverage_sweeps"


def test_exact_torque_time_limit():
    body = {"conditioner": {"cycles": 10_000},
            "window": {"points": 2000, "duration": 3600, "coverage": False}}
    with small_client(max_exact_seconds=0.02) as c:
        item = only_error(c.post("/api/conditioning", json=body))
        assert item["field"] == "window.exact" and "max_exact_seconds" in item["msg"]
        assert "0.02 s" in item["msg"] and item["allowed"].startswith("false, or fewer samples")
        body["window"]["exact"] = False
        assert c.post("/api/conditioning", json=body).status_code == 200
    # the default window is far inside the default limit (how far depends on the machine's load,
    # so this is not tested against the tight limit above)
    with small_client() as c:
        r = c.post("/api/conditioning", json={"window": {"coverage": False}})
        assert r.status_code == 200 and len(r.json()["exact_moment_spindle"]) == 1000


def test_exact_torques_in_chunks_equal_one_call():
    import numpy as np
    from cmp_explorer.api.routes.conditioning import exact_moments_within

    p = Params()
    t = np.linspace(0.0, 30.0, 301)
    s, r = exact_moments_within(t, p, budget=60.0)
    s1, r1 = conditioning.exact_conditioning_moments(t, p)
    np.testing.assert_allclose(s, s1, rtol=0, atol=0)
    np.testing.assert_allclose(r, r1, rtol=0, atol=0)


def test_steady_torques_with_an_extreme_stribeck_curve_finish(client):
    """Regression: the adaptive angular quadrature of the exact torques refined without bound for a very
    sharp Stribeck curve far from the stick point (v_s = 1e-6 m/s, exponent 0.1, r* = 100 R); its
    interval budget now bounds the work. F is checked against h(v_p) p pi R^2 (r* >> R: |v_r| ~ v_p)."""
    import math

    body = {"friction": {"stribeck_velocity": 1e-6, "stribeck_exponent": 0.1, "mu_s": 2.0, "mu_c": 0.0},
            "process": {"pad_speed": 0.01, "carrier_speed": 1e-4}, "wafer": {"radius": 0.01}}
    r = client.post("/api/torques", json=body)
    assert r.status_code == 200
    p = Params.from_dict(body)
    f = p.friction
    h = (f.mu_c + (f.mu_s - f.mu_c) * math.exp(-(0.01 / f.stribeck_velocity) ** f.stribeck_exponent)) \
        / f.theta + f.sigma2 * 0.01
    force = r.json()["methods"]["exact"]["friction_force"]
    assert force == pytest.approx(h * p.process.pressure * math.pi * 0.01**2, rel=0.02)


# -- the limits of the app serving the request, not of the process -------------------
# Each limit below is set far from its default: the app must enforce its own value, and its 422 and
# its OpenAPI schema must state that value.
SMALL = Settings(warmup=False, max_grid_count=50, max_series_points=300, max_duration=100.0,
                 max_recipe_steps=3, max_csv_bytes=2000, max_simulation_steps=5000)
STEP = {"duration": 1.0, "pressure": 2e4, "pad_speed": 1.0, "carrier_speed": 2.0}


@pytest.fixture(scope="module")
def small():
    with small_client(**{f: getattr(SMALL, f) for f in ("max_grid_count", "max_series_points",
                                                          "max_duration", "max_recipe_steps",
                                                          "max_csv_bytes", "max_simulation_steps")}) as c:
        yield c


@pytest.mark.parametrize("url, body, field, allowed", [
    ("/api/integrals/map", {"grid": {"pad_speed_count": 51}}, "grid.pad_speed_count", "[2, 50]"),
    ("/api/integrals/map", {"grid": {"carrier_speed_count": 51}}, "grid.carrier_speed_count", "[2, 50]"),
    ("/api/kinematics", {"field": {"grid": 51}}, "field.grid", "[3, 50]"),
    ("/api/conditioning", {"window": {"coverage_xi": 101}}, "window.coverage_xi", "[2, 100]"),
    ("/api/conditioning", {"window": {"coverage_y": 51}}, "window.coverage_y", "[2, 50]"),
    ("/api/friction", {"curve": {"points": 301}}, "curve.points", "[2, 300]"),
    ("/api/pattern", {"window": {"points": 301}}, "window.points", "[2, 300]"),
    ("/api/pattern", {"window": {"duration": 100.5}}, "window.duration", "(0, 100] s or null"),
    ("/api/simulate", {"simulation": {"duration": 100.5}}, "simulation.duration", "(0, 100] s"),
    ("/api/simulate", {"simulation": {"recipe": [{**STEP, "duration": 100.5}]}},
     "simulation.recipe[0].duration", "(0, 100] s"),
    ("/api/monitor/synthesize", {"synthesis": {"duration": 100.5}}, "synthesis.duration", "(0, 100] s"),
    ("/api/monitor/analyze", {"synthesis": {"duration": 100.5}}, "synthesis.duration", "(0, 100] s"),
    ("/api/monitor/analyze", {"synthesis": {"duration": 5.0}, "analysis": {"points": 301}},
     "analysis.points", "[2, 300]"),
])
def test_field_limits_are_those_of_the_app(small, url, body, field, allowed):
    item = only_error(small.post(url, json=body))
    assert item["field"] == field and item["allowed"] == allowed
    assert f"outside the allowed range {allowed}" in item["msg"]


def test_event_times_are_limited_by_the_app(small):
    event = {"kind": "friction_step", "time": 100.5, "delta_mu_c": 0.01}
    item = only_error(small.post("/api/monitor/synthesize", json={"synthesis": {"events": [event]}}))
    # pydantic names the member of the event union it tried (friction_step)
    assert item["field"] == "synthesis.events[0].friction_step.time" and item["value"] == 100.5
    assert item["allowed"] == "<= 100.0" and "less than or equal to 100" in item["msg"]


def test_a_field_just_inside_the_app_limit_is_served(small):
    assert small.post("/api/integrals/map", json={"grid": {"pad_speed_count": 50}}).status_code == 200
    assert small.post("/api/friction", json={"curve": {"points": 300}}).status_code == 200
    r = small.post("/api/simulate", json={"simulation": {"duration": 100.0, "dt": 0.5}})
    assert r.status_code == 200 and r.json()["duration"] == 100.0


def test_an_app_may_allow_more_than_the_default_limits():
    n = LIMITS.max_grid_count + 50
    with small_client(max_grid_count=n) as c:
        r = c.post("/api/integrals/map", json={"grid": {"pad_speed_count": n, "carrier_speed_count": 2}})
        assert r.status_code == 200 and len(r.json()["pad_speed"]) == n
        item = only_error(c.post("/api/integrals/map", json={"grid": {"pad_speed_count": n + 1}}))
        assert item["allowed"] == f"[2, {n}]"


def test_two_apps_in_one_process_keep_their_own_limits(small, client):
    body = {"grid": {"pad_speed_count": 51, "carrier_speed_count": 2}}
    for _ in range(2):  # alternately: no limit leaks from one app's request to the other's
        assert client.post("/api/integrals/map", json=body).status_code == 200
        assert small.post("/api/integrals/map", json=body).status_code == 422


@pytest.mark.parametrize("url, body, field", [
    ("/api/simulate", {"simulation": {"recipe": [STEP] * 4}}, "simulation.recipe"),
    ("/api/monitor/synthesize", {"synthesis": {"recipe": [STEP] * 4}}, "synthesis.recipe"),
])
def test_recipe_length_is_that_of_the_app(small, url, body, field):
    item = only_error(small.post(url, json=body))
    assert item["field"] == field and "at most 3 items" in item["msg"]
    assert item["allowed"] == "a list of 1 to 3 items or null"
    body[field.split(".")[0]]["recipe"] = [STEP] * 3
    body[field.split(".")[0]]["dt"] = 0.05
    assert small.post(url, json=body).status_code == 200


@pytest.mark.parametrize("url, group", [("/api/simulate", "simulation"), ("/api/monitor/synthesize",
                                                                          "synthesis")])
def test_samples_of_a_run_are_limited_by_the_app(small, url, group):
    item = only_error(small.post(url, json={group: {"duration": 100.0, "dt": 0.01}}))
    assert item["field"] == f"{group}.dt" and item["value"] == 0.01
    assert "more than 5,000 samples" in item["msg"] and item["allowed"] == ">= 0.02 s for this duration"
    assert small.post(url, json={group: {"duration": 100.0, "dt": 0.025}}).status_code == 200


def test_series_length_of_a_log_is_limited_by_the_app():
    n = 1001
    series = {"t": [0.01 * i for i in range(n)], "roller_torque": [1.0] * n, "pressure": [2e4] * n,
              "pad_speed": [1.0] * n, "carrier_speed": [2.0] * n}
    with small_client(max_simulation_steps=1000) as c:
        item = only_error(c.post("/api/monitor/analyze", json={"series": series}))
    assert item["field"] == "series.t" and item["value"] == n
    assert item["allowed"] == "at most 1,000 samples" and "the limit is 1,000" in item["msg"]


def test_csv_size_message_states_the_app_limit(small):
    text = small.post("/api/monitor/synthesize?format=csv", json={"synthesis": {"duration": 1.0}}).text
    assert len(text.encode()) > 2000
    for kw in ({"content": text, "headers": {"content-type": "text/csv"}}, {"json": {"csv": text}}):
        item = only_error(small.post("/api/monitor/analyze", **kw))
        assert "file too large" in item["msg"] and "at most 2000 bytes" in item["msg"]
        assert item["allowed"].endswith("at most 2,000 bytes")


def test_openapi_schema_states_the_app_limits(small):
    schema = small.get("/openapi.json").json()
    comps = schema["components"]["schemas"]
    assert comps["GridOptions"]["properties"]["pad_speed_count"]["maximum"] == 50
    assert comps["ConditioningWindow"]["properties"]["coverage_xi"]["maximum"] == 100
    assert comps["CurveOptions"]["properties"]["points"]["maximum"] == 300
    assert comps["SimulationOptions"]["properties"]["duration"]["maximum"] == 100.0
    recipe = comps["SimulationOptions"]["properties"]["recipe"]["anyOf"]
    assert [b.get("maxItems") for b in recipe if b.get("type") == "array"] == [3]
    assert comps["RecipeStep"]["properties"]["duration"]["maximum"] == 100.0
    # the monitor's JSON body is documented inline
    body = schema["paths"]["/api/monitor/analyze"]["post"]["requestBody"]["content"]["application/json"]
    analysis = body["schema"]["properties"]["analysis"]
    assert analysis["properties"]["points"]["maximum"] == 300
    # the default app states the default limits
    default_app = create_app(Settings(allowed_hosts=("testserver",), warmup=False))
    default = TestClient(default_app).get("/openapi.json").json()
    assert default["components"]["schemas"]["GridOptions"]["properties"]["pad_speed_count"]["maximum"] \
        == LIMITS.max_grid_count
