"""CSV exports of the plot endpoints: SI at full precision by default, rounded to significant digits and
written in the units the page shows when asked (``&digits=``, ``&unit=SI:unit``)."""

from __future__ import annotations

import csv
import io
import math

import numpy as np
import pytest
from cmp_explorer.api.responses import CsvOptions, csv_text

from cmpmodel import units

FT_MIN = units.UNITS["ft/min"][1]
RPM = units.UNITS["rpm"][1]

#: Every CSV the plots export (static/sources.js): url, body.
EXPORTS = [
    ("/api/simulate?format=csv", {"simulation": {"duration": 2.0, "dt": 0.1}}),
    ("/api/integrals/map?format=csv", {"grid": {"pad_speed_count": 4, "carrier_speed_count": 3}}),
    ("/api/friction?format=csv", {"curve": {"points": 9}}),
    ("/api/kinematics?format=csv", {"field": {"grid": 9}}),
    ("/api/conditioning?format=csv", {"window": {"points": 20, "coverage": False, "exact": False}}),
    ("/api/conditioning?format=csv&part=coverage",
     {"window": {"points": 2, "coverage": True, "exact": False}}),
    ("/api/pattern?format=csv", {"pattern": {"enabled": True}, "window": {"points": 12}}),
]


def table(r) -> list[list[str]]:
    assert r.status_code == 200, r.text
    return list(csv.reader(io.StringIO(r.text)))


def significant(text: str) -> int:
    """Significant digits of a number as written ("0.000120" -> 3, "1.5e-07" -> 2)."""
    mantissa = text.lstrip("-").split("e")[0].replace(".", "").lstrip("0")
    return len(mantissa.rstrip("0")) or 1


def test_rounding_removes_float_noise_and_keeps_ten_digits():
    cols = {"x": np.array([0.1 + 0.2, 0.6000000000000001, 1 / 3, -2.5e-9, math.nan]), "n": np.arange(5)}
    full = list(csv.reader(io.StringIO(csv_text(cols, {"x": "m"}))))
    assert full[1][0] == "0.30000000000000004"  # the default: every bit of the double
    rounded = list(csv.reader(io.StringIO(csv_text(cols, {"x": "m"}, CsvOptions(digits=10)))))
    assert [r[0] for r in rounded[1:]] == ["0.3", "0.6", "0.3333333333", "-2.5e-09", ""]
    assert [r[1] for r in rounded[1:]] == ["0", "1", "2", "3", "4"]  # integers as they are


@pytest.mark.parametrize("url,body", EXPORTS)
def test_every_plot_export_names_each_columns_unit_and_rounds_on_request(client, url, body):
    full = table(client.post(url, json=body))
    rounded = table(client.post(url + "&digits=10", json=body))
    assert rounded[0] == full[0]
    for name in full[0]:  # every column says its unit, "[1]" for a pure number
        assert name.endswith("]") and " [" in name, name
    assert len(rounded) == len(full) > 1
    for a, b in zip(full[1:], rounded[1:], strict=True):
        for x, y in zip(a, b, strict=True):
            if x in ("", "true", "false"):
                assert y == x
                continue
            assert significant(y) <= 10, y
            assert float(y) == pytest.approx(float(x), rel=6e-10, abs=1e-300)


def test_the_page_units_convert_the_columns_and_the_header_names_them(client):
    body = {"process": {"pad_speed": 1.016, "carrier_speed": 2.0943951023931953}, "field": {"grid": 9}}
    si = table(client.post("/api/kinematics?format=csv", json=body))
    eng = table(client.post("/api/kinematics?format=csv&digits=10&unit=m/s:ft/min&unit=m:mm", json=body))
    assert si[0] == ["x [m]", "y [m]", "vx [m/s]", "vy [m/s]", "speed [m/s]"]
    assert eng[0] == ["x [mm]", "y [mm]", "vx [ft/min]", "vy [ft/min]", "speed [ft/min]"]
    for a, b in zip(si[1:], eng[1:], strict=True):
        assert float(b[0]) == pytest.approx(float(a[0]) * 1000, rel=1e-9, abs=1e-9)
        assert float(b[4]) == pytest.approx(float(a[4]) / FT_MIN, rel=1e-9)
    # the center of the wafer slides at the pad speed: 200 ft/min, written without float noise
    center = next(r for r in eng[1:] if float(r[0]) == 0 and float(r[1]) == 0)
    assert center[4] == "200.0"
    # the E-integral map: pad speed in ft/min, carrier speed in rpm; E_s, E_r stay SI and say so
    m = table(client.post("/api/integrals/map?format=csv&digits=10&unit=m/s:ft/min&unit=rad/s:rpm",
                          json={"grid": {"pad_speed_count": 3, "carrier_speed_count": 2,
                                         "pad_speed_min": 50 * FT_MIN, "pad_speed_max": 800 * FT_MIN,
                                         "carrier_speed_min": 0.0, "carrier_speed_max": 120 * RPM}}))
    assert m[0] == ["pad_speed [ft/min]", "carrier_speed [rpm]", "E_s [m^3]", "E_r [m^2]"]
    assert [r[0] for r in m[1:4]] == ["50.0", "425.0", "800.0"]
    assert [r[1] for r in m[1::3]] == ["0.0", "120.0"]


def test_a_unit_pair_of_two_quantities_or_an_unknown_unit_is_refused(client):
    for bad in ("m/s:psi", "ft/min:m/s", "m/s", "m/s:furlong"):
        r = client.post(f"/api/friction?format=csv&unit={bad}", json={"curve": {"points": 5}})
        assert r.status_code == 422, bad
        item = r.json()["detail"][0]
        assert item["loc"] == ["query", "unit"] and item["value"] == bad and "ft/min" in item["allowed"]
    assert client.post("/api/friction?format=csv&digits=0", json={}).status_code == 422
    assert client.post("/api/friction?format=csv&digits=18", json={}).status_code == 422
