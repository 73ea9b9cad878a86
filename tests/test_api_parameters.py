"""API tests through the real app: registry, presets, units, static files and docs."""

from __future__ import annotations

import math
import re

import pytest
from cmp_explorer.main import PLOTLY_JS, create_app
from cmp_explorer.settings import Settings
from fastapi.testclient import TestClient

from cmpmodel import PARAMETERS, PRESETS, Params, units


def test_parameters_lists_every_registry_entry_with_its_metadata(client):
    body = client.get("/api/parameters").json()
    by_path = {p["path"]: p for p in body["parameters"]}
    assert list(by_path) == [s.path for s in PARAMETERS]  # registry order
    for s in PARAMETERS:
        p = by_path[s.path]
        for k in ("group", "key", "unit", "display_unit", "minimum", "maximum", "description", "symbol",
                  "equation", "type", "nullable", "slider_min", "slider_max", "scale", "range_text"):
            assert p[k] == getattr(s, k) if k != "range_text" else s.range_text()
        assert p["default"] == s.default
    assert body["defaults"] == Params().to_dict()
    assert [g["name"] for g in body["groups"]] == ["process", "wafer", "tool", "friction", "conditioner",
                                                   "pattern"]
    assert all(g["description"] for g in body["groups"])


def test_parameters_carry_the_ui_labels_and_front_row(client):
    body = client.get("/api/parameters").json()
    by_path = {p["path"]: p for p in body["parameters"]}
    assert by_path["friction.mu_c"]["label"] == "Coulomb friction"
    assert by_path["process.pad_speed"]["label"] == "Pad speed"
    assert all(p["label"] and p["label"][0].isupper() for p in body["parameters"])
    assert body["front"] and set(body["front"]) <= set(by_path)
    assert body["front"][0] == "process.pad_speed"


def test_request_schema_is_generated_from_the_registry(client):
    # a parameter added to the registry shows up in the OpenAPI contract with its unit and range
    schema = client.get("/openapi.json").json()
    defs = schema["components"]["schemas"]
    for s in PARAMETERS:
        group = defs[s.group.title() + "Group"]
        prop = group["properties"][s.key]
        assert prop["unit"] == s.unit and prop["display_unit"] == s.display_unit
        assert s.description.split(".")[0] in prop["description"]
        if s.type in ("float", "int"):
            bounds = prop if "minimum" in prop else next(a for a in prop["anyOf"] if "minimum" in a)
            assert bounds["minimum"] == s.minimum and bounds["maximum"] == s.maximum
        assert group.get("additionalProperties") is False
    paths = schema["paths"]
    for route in ("/api/torques", "/api/integrals/map", "/api/conditioning", "/api/friction",
                  "/api/kinematics", "/api/pattern", "/api/simulate"):
        assert "post" in paths[route], route


def test_presets_are_the_registry_presets_filled_with_defaults(client):
    body = client.get("/api/presets").json()["presets"]
    assert [p["name"] for p in body] == list(PRESETS)
    for p in body:
        assert p["params"] == PRESETS[p["name"]]["params"]
        assert Params.from_dict(p["full"]) == Params.from_dict(PRESETS[p["name"]]["params"])
        assert p["title"] and p["description"]


@pytest.mark.parametrize("name", list(PRESETS))
def test_every_preset_runs_through_every_endpoint(client, name):
    params = PRESETS[name]["params"]
    for route in ("/api/torques", "/api/integrals/map", "/api/friction", "/api/kinematics",
                  "/api/conditioning", "/api/pattern", "/api/simulate"):
        r = client.post(route, json=params)
        assert r.status_code == 200, (route, r.text)


def test_units_table_is_the_one_of_cmpmodel(client):
    body = client.get("/api/units").json()
    assert set(body["units"]) == set(units.UNITS)
    for sym, (quantity, factor) in units.UNITS.items():
        assert body["units"][sym] == {"quantity": quantity, "factor": factor}
    # the UI converts with these factors: 200 ft/min is 1.016 m/s exactly (0.3048 m per ft)
    assert 200 * body["units"]["ft/min"]["factor"] == pytest.approx(1.016, rel=1e-15)
    assert 20 * body["units"]["rpm"]["factor"] == pytest.approx(20 * 2 * math.pi / 60, rel=1e-15)
    for s in PARAMETERS:
        assert s.unit in body["units"] and s.display_unit in body["units"]


def test_index_page_favicon_and_docs_are_served(client):
    r = client.get("/")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    assert '<script src="/vendor/plotly.min.js"' in r.text
    assert 'rel="icon"' in r.text
    assert client.get("/static/favicon.svg").headers["content-type"].startswith("image/svg")
    assert client.get("/favicon.ico").status_code == 200
    assert client.get("/docs").status_code == 200
    for module in re.findall(r'src="(/static/[^"]+\.js)"', r.text):
        assert client.get(module).status_code == 200


def test_plotly_comes_from_the_installed_package_not_a_cdn(client):
    r = client.get("/vendor/plotly.min.js")
    assert r.status_code == 200
    assert r.content == PLOTLY_JS.read_bytes()
    settings = Settings()
    for f in settings.static_dir.iterdir():
        if f.suffix in (".html", ".js", ".css"):
            text = f.read_text()
            assert not re.search(r"(src|href)=[\"']https?://", text), f.name
            assert "cdn" not in text.lower(), f.name
            assert not re.search(r"(import|fetch)\s*\(?\s*[\"']https?://", text), f.name


def test_numeric_routes_run_in_the_threadpool():
    # plain ``def`` endpoints run in FastAPI's threadpool: one heavy request does not block the others
    import inspect

    from cmp_explorer.main import API_ROUTERS

    api = [r for router in API_ROUTERS for r in router.routes]
    assert len(api) >= 9
    for r in api:
        # (the batch only dispatches: its items are served by their routes, in the threadpool;
        # tests/test_api_batch.py checks that a long batch blocks no other request)
        if r.path == "/batch":
            assert inspect.iscoroutinefunction(r.endpoint)
            continue
        assert not inspect.iscoroutinefunction(r.endpoint), r.path


def test_health_reports_warmup(client):
    body = client.get("/api/health").json()
    assert body["status"] == "ok"
    assert body["warm"] is True  # warm-up skipped in this client: counted as done


def test_warmup_runs_in_the_background_at_startup():
    app = create_app(Settings(allowed_hosts=("testserver",), warmup=True))
    with TestClient(app) as c:
        assert app.state.warmup.done.wait(timeout=900)
        body = c.get("/api/health").json()
    assert body["warm"] is True and body["warmup_error"] is None
    assert body["warmup_seconds"] >= 0
