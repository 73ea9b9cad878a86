"""The 3D view (app/scene/, app/viser_proxy.py, /api/scene): geometry and physics of what it shows,
and the scene through the real app with a headless viewer on the proxied websocket."""

from __future__ import annotations

import contextlib
import math
import re
import time

import msgspec
import numpy as np
import pytest
import viser
import zstandard
from cmp_explorer import scene, viser_proxy
from cmp_explorer.viser_proxy import VISER_CLIENT
from starlette.websockets import WebSocketDisconnect
from viser import _messages

from cmpmodel import Params, conditioning, kinematics

FT_MIN = 0.3048 / 60
RPM = math.pi / 30


# --------------------------------------------------------------------------- belt loop
@pytest.mark.parametrize("L, r", [(2.3, 0.1), (5.0, 0.3), (0.5, 1.0)])
def test_belt_loop_has_the_belt_length_and_is_continuous(L, r):
    belt = scene.BeltLayout.of(Params.from_dict({"tool": {"belt_length": L, "roller_radius": r}}))
    assert belt.span > 0 and belt.roller_radius <= r
    assert 2 * belt.span + 2 * math.pi * belt.roller_radius == pytest.approx(L, rel=1e-12)
    u = np.linspace(0.0, L, 200001)
    p, _ = belt.place(u, 0.0)
    steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
    # arc length of the drawn loop is L, and no step jumps (a closed, continuous loop)
    assert steps.sum() == pytest.approx(L, rel=1e-6)
    assert steps.max() <= (u[1] - u[0]) * (1 + 1e-9)
    assert np.allclose(p[0], p[-1], atol=1e-12)


def test_belt_points_lift_along_the_outward_normal_and_the_top_run_is_the_pad():
    belt = scene.BeltLayout.of(Params())
    s, r = belt.span, belt.roller_radius
    x = np.linspace(-0.4 * s, 0.4 * s, 7)
    p, theta = belt.place(belt.u_of_x(x), 0.05, 0.0)
    assert np.allclose(p, np.stack([x, np.full(7, 0.05), np.zeros(7)], 1)) and np.all(theta == 0)
    u_front = s + np.linspace(0.01, math.pi * r - 0.01, 9)
    q, th = belt.place(u_front, 0.0, 0.003)
    # on the front roller the surface is a circle of radius r about (s/2, -r); lift adds to the radius
    assert np.allclose(np.hypot(q[:, 0] - 0.5 * s, q[:, 2] + r), r + 0.003)
    assert np.all((th > 0) & (th < math.pi))
    bottom, th_b = belt.place(np.array([s + math.pi * r + 0.5 * s]), 0.0, 0.002)
    assert np.allclose(bottom[0], [0.0, 0.0, -2 * r - 0.002]) and th_b[0] == pytest.approx(math.pi)


def test_grooves_move_with_the_pad_speed():
    params = Params()
    belt = scene.BeltLayout.of(params)
    v, dt = params.process.pad_speed, 0.004
    a, b = belt.grooves(1.0, v), belt.grooves(1.0 + dt, v)
    on_top = (np.abs(a[:, 0, 0]) < 0.3 * belt.span) & (a[:, 0, 2] > 0)
    assert on_top.sum() > 10
    assert np.allclose(b[on_top, :, 0] - a[on_top, :, 0], v * dt, atol=1e-6)
    assert np.allclose(b[on_top, :, 1:], a[on_top, :, 1:], atol=1e-6)


# --------------------------------------------------------------------------- conditioner trail
def _trail(params, t):
    belt = scene.BeltLayout.of(params)
    cond = scene.ConditionerLayout.of(params, belt)
    return belt, cond, scene.trail_frame(params, belt, cond, t)


def test_the_trail_starts_under_the_disk_and_is_carried_at_the_pad_speed():
    params = Params()
    belt, cond, tr = _trail(params, 3.3)
    x_c, y_c = conditioning.disk_position(3.3, params, rail_x=cond.rail_x)
    assert tr.valid[0] and tr.laid_at[0] == 3.3
    assert tr.positions[0, :2] == pytest.approx([x_c, y_c], abs=1e-12)
    # a pad point laid at s sits v_p (t - s) downstream of where the disk was (on the top run)
    v = params.process.pad_speed
    x_s, y_s = conditioning.disk_position(tr.laid_at, params, rail_x=cond.rail_x)
    top = tr.valid & (tr.positions[:, 2] > 0) & (np.abs(tr.positions[:, 0]) < 0.45 * belt.span)
    assert top.sum() > 50
    u = np.mod(x_s + 0.5 * belt.span + v * (3.3 - tr.laid_at), belt.length)  # round the loop of length L
    assert np.allclose(tr.positions[top, 0], u[top] - 0.5 * belt.span, atol=1e-9)
    assert np.any(top & (tr.cycles >= 1))  # some of it has been round the belt and is back on top
    assert np.allclose(tr.positions[top, 1], y_s[top], atol=1e-12)
    assert cond.visual_delay == pytest.approx(-cond.rail_x / v)
    # the disk clears the wafer: its rim stays upstream of the wafer rim
    assert cond.rail_x + params.conditioner.disk_radius < -params.wafer.radius


@pytest.mark.parametrize("kind", ["linear", "radial_arm"])
def test_bands_under_the_wafer_are_the_trail_of_fig_9_with_the_weights_of_eq_20(kind):
    # With the transport delay t_d drawn to scale, the pad point crossing the wafer center line at time t
    # in lap k is the point of the model's disk-center trail (Fig. 9, conditioning.pad_trajectory) at pad
    # coordinate xi = x_c(0) + v_p t - k L; it was laid k belt cycles ago and weighs beta^k (eq. 20).
    # For the linear conditioner that is the band offset y_c(t - t_d - k T_p) of eqs. (19)-(20).
    params = Params.from_dict({"conditioner": {"kind": kind, "delay": 0.3, "forgetting": 0.6}})
    T_p, N, t, v = params.belt_period, params.cycles, 8.4, params.process.pad_speed
    belt, cond, tr = _trail(params, t)
    assert cond.model_delay == 0.3 and cond.visual_delay == pytest.approx(0.3)
    assert N >= 2
    s_fine = np.linspace(0.0, t, 200001)
    xi, y_trail = conditioning.pad_trajectory(s_fine, params)
    on_top = tr.valid & (tr.positions[:, 2] > 0) & (np.abs(tr.positions[:, 0]) < 0.45 * belt.span)
    found = 0
    for k in range(N + 1):
        lap = on_top & (tr.cycles == k)
        x, y, w = tr.positions[lap, 0], tr.positions[lap, 1], tr.weights[lap]
        order = np.argsort(x)
        x, y = x[order], y[order]
        i = np.searchsorted(x, 0.0)
        if i == 0 or i == x.size:
            continue
        y0 = y[i - 1] + (y[i] - y[i - 1]) * (0.0 - x[i - 1]) / (x[i] - x[i - 1])
        expected = np.interp(cond.rail_x + v * t - k * belt.length, xi, y_trail)
        assert y0 == pytest.approx(expected, abs=1e-4), k
        if kind == "linear":
            assert y0 == pytest.approx(conditioning.band_offset(t - k * T_p, params), abs=1e-4), k
        assert np.allclose(w, 0.6**k)
        found += 1
    assert found == N + 1
    assert not np.any(tr.valid & (tr.cycles > N))  # older bands are forgotten


def test_forgetting_weights_and_the_window():
    p = Params.from_dict({"conditioner": {"forgetting": 0.0}})
    _, _, tr = _trail(p, 9.0)
    assert np.all(tr.weights[tr.valid & (tr.cycles >= 1)] == 0.0)
    assert np.all(tr.weights[tr.valid & (tr.cycles == 0)] == 1.0)
    # nothing is laid before conditioning starts at t = 0
    _, _, early = _trail(Params(), 0.5)
    assert np.all(early.laid_at[early.valid] >= 0.0) and early.valid.sum() > 10
    window, laps = scene.trail_window(Params())
    assert laps == Params().cycles + 1 and window == pytest.approx(laps * Params().belt_period)
    still = Params.from_dict({"process": {"pad_speed": 0.0}})
    assert scene.trail_window(still) == (2 * still.conditioner.sweep_period, 0)
    _, _, tr0 = _trail(still, 3.0)
    assert np.all(tr0.cycles[tr0.valid] == 0)


# --------------------------------------------------------------------------- wafer field
@pytest.mark.parametrize("tool", [
    {"kind": "linear"}, {"kind": "rotary"}, {"kind": "rotary", "platen_speed": 3.0},
    {"kind": "orbital"}, {"kind": "orbital", "orbit_radius": 0.02, "orbit_speed": 20.0}])
def test_the_wafer_frame_field_turned_by_its_angle_is_the_tool_field(tool):
    params = Params.from_dict({"tool": tool, "process": {"carrier_speed": 3.0}})
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-0.15, 0.15, (2, 50))
    for t in (0.0, 0.37, 1.9):
        a = scene.field_angle(params, t)
        c, s = math.cos(a), math.sin(a)
        # q = R(a) q', v(q) = R(a) v_ref(q')
        xr, yr = c * x + s * y, -s * x + c * y
        vx_ref, vy_ref = scene.reference_velocity(params, xr, yr)
        vx, vy = c * vx_ref - s * vy_ref, s * vx_ref + c * vy_ref
        ex, ey = kinematics.relative_velocity_for(params, x, y, t)
        assert np.allclose(vx, ex, atol=1e-12) and np.allclose(vy, ey, atol=1e-12)


def test_face_image_is_the_speed_field_with_its_minimum_at_the_stick_point():
    params = Params.from_dict({"process": {"carrier_speed": 12.0}})  # v_p < omega R: a stick point
    sp = scene.stick_point(params)
    assert sp is not None
    assert sp[1] == pytest.approx(-kinematics.stick_radius(params.process.pad_speed, 12.0))
    speed = kinematics.relative_speed(sp[0], sp[1], params.process.pad_speed, 12.0)
    assert speed == pytest.approx(0, abs=1e-12)
    face = scene.face_field(params, "speed", n=120)
    lo, hi = kinematics.speed_range(params.process.pad_speed, 12.0, params.wafer.radius)
    assert face.lo == pytest.approx(lo, abs=0.02) and face.hi == pytest.approx(hi, rel=0.02)
    # the darkest pixel (lowest |v_r|) is at the stick point; row 0 is -y, column 0 is -x
    img = face.image.astype(float)
    inside = img[..., 3] == 255
    lum = np.where(inside, img[..., :3].sum(axis=2), np.inf)
    j, i = np.unravel_index(np.argmin(lum), lum.shape)
    px = 2 * params.wafer.radius / 120
    assert (i + 0.5) * px - params.wafer.radius == pytest.approx(sp[0], abs=2 * px)
    assert (j + 0.5) * px - params.wafer.radius == pytest.approx(sp[1], abs=2 * px)
    assert np.all(face.image[0, 0, 3] == 0) and face.image[60, 60, 3] == 255  # clear outside the wafer


def test_no_stick_point_when_the_pad_outruns_the_wafer_edge_or_the_motion_is_uniform():
    assert scene.stick_point(Params()) is None  # 200 ft/min vs omega R = 0.31 m/s
    uniform = Params.from_dict({"tool": {"kind": "rotary", "platen_speed": 2.0},
                                "process": {"carrier_speed": 2.0}})
    assert scene.stick_point(uniform) is None
    face = scene.face_field(uniform, "speed")
    assert face.hi - face.lo < 1e-9  # omega = Omega: uniform |v_r| = Omega e


def test_force_arrows_oppose_the_sliding_and_scale_with_the_force_density():
    params = Params.from_dict({"process": {"carrier_speed": 6.0}})
    arrows, speed = scene.force_arrows(params)
    d = arrows[:, 1, :2] - arrows[:, 0, :2]
    mid = 0.5 * (arrows[:, 1, :2] + arrows[:, 0, :2])
    vx, vy = kinematics.relative_velocity(mid[:, 0], mid[:, 1], params.process.pad_speed, 6.0)
    cos = (d[:, 0] * vx + d[:, 1] * vy) / (np.hypot(*d.T) * np.hypot(vx, vy))
    assert np.allclose(cos, -1.0, atol=1e-5)  # the pad's friction on the wafer opposes v_r (eq. 4)
    density = scene.force_density(params, speed)
    length = np.hypot(*d.T)
    big = density > density.max() / 3
    assert np.allclose(length[big] / length[big].max(), density[big] / density.max(), rtol=1e-5)


def test_force_density_is_pressure_times_the_steady_coefficient():
    p = Params()
    # h(v) = g(v)/theta + sigma2 v, far above the Stribeck velocity g = mu_c (eq. 4)
    assert scene.force_density(p, 1.0) == pytest.approx(p.process.pressure * (0.35 + 0.005 * 1.0), rel=1e-9)


def test_colours():
    assert scene.colormap([0.0])[0].tolist() == [68, 1, 84]  # viridis ends
    assert scene.colormap([1.0])[0].tolist() == [253, 231, 37]
    w = scene.band_colors(np.linspace(0, 1, 5))
    assert w[0].tolist() == scene._BELT.tolist() and w[-1].tolist() == scene._FRESH.tolist()
    assert np.all(np.diff(w[:, 0].astype(int)) > 0)


def test_clock_plays_in_slow_motion_holds_when_paused_and_loops():
    c = scene.SceneClock(playing=True, slow_motion=0.1, t_anchor=0.0, wall_anchor=100.0)
    assert c.now(110.0) == pytest.approx(1.0)
    c.set(playing=False, wall=110.0)
    assert c.now(500.0) == pytest.approx(1.0)
    c.set(playing=True, t_end=3.0, t=2.5, slow_motion=1.0, wall=0.0)
    assert c.now(1.0) == pytest.approx(0.5)
    for bad in ({"slow_motion": 0.0}, {"t": -1.0}, {"t_end": -2.0}):
        with pytest.raises(ValueError, match="time"):
            c.set(**bad)
    with pytest.raises(ValueError, match="view.color_by"):
        scene.ViewOptions(color_by="rainbow")


# --------------------------------------------------------------------------- through the app
def _camera_message() -> bytes:
    cam = _messages.ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.3, -0.7, 0.5), fov=1.0, near=0.01, far=100.0,
        image_height=400, image_width=600, look_at=(0.0, 0.0, 0.0), up_direction=(0.0, 0.0, 1.0))
    return msgspec.msgpack.encode(cam.as_serializable_dict())


def decode_frame(data: bytes) -> list[dict]:
    """Messages of one viser frame: 8-byte sizes, zstd msgpack, then raw binary buffers."""
    size, csize = int.from_bytes(data[:8], "little"), int.from_bytes(data[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(data[16:16 + csize], max_output_size=size)
    return msgspec.msgpack.decode(inner)["messages"]


PROTOCOL = f"viser-v{viser.__version__}"


@contextlib.contextmanager
def viewer(client, tab):
    """A headless viewer of ``tab`` on the proxied websocket, as viser's browser client would connect."""
    with client.websocket_connect(f"/scene/viewer/{tab}", subprotocols=[PROTOCOL]) as ws:
        ws.send_bytes(_camera_message())  # viser registers a client on its first camera message
        _wait(client, tab, lambda s: s["connected"])
        try:
            yield ws
        finally:  # leave as a browser does, and let the relay finish before the session ends
            ws.close()
            _wait(client, tab, lambda s: not s["connected"])
            time.sleep(0.1)


def _wait(client, tab, ok, timeout=30.0):
    deadline = time.monotonic() + timeout
    while True:
        s = client.get(f"/api/scene/{tab}").json()
        if ok(s):
            return s
        assert time.monotonic() < deadline, s
        time.sleep(0.05)


def _nodes(client, tab):
    return client.get(f"/api/scene/{tab}/nodes").json()["nodes"]


def _turned_by(wxyz, angle) -> bool:
    """Whether the quaternion wxyz is a turn about +z by ``angle`` [rad] (modulo 2 pi)."""
    w, x, y, z = wxyz
    turn = math.remainder(2 * math.atan2(z, w) - angle, 2 * math.pi)
    return abs(x) < 1e-9 and abs(y) < 1e-9 and abs(turn) < 1e-6


def _legend_range(nodes) -> tuple[float, float]:
    numbers = re.findall(r"[\d.]+(?:e[+-]\d+)?", nodes["/legend"]["text"].split(":")[1])
    return float(numbers[0]), float(numbers[1])


def _put(client, tab, body):
    r = client.put(f"/api/scene/{tab}", json=body)
    assert r.status_code == 200, r.text
    return r.json()


EXPECTED = ["/pad/belt", "/pad/grooves", "/pad/rollers/front", "/pad/rollers/rear", "/pad/trajectory",
            "/pad/bands", "/platen", "/platen/disk", "/orbital_pad", "/wafer", "/wafer/face", "/wafer/arrows",
            "/wafer/stick_point", "/carrier", "/carrier/ring", "/conditioner/disk", "/conditioner/arm",
            "/conditioner/rail", "/legend", "/lighting/fill"]


def test_viewer_page_is_the_installed_viser_client(client):
    r = client.get("/scene/viewer/tab-1")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    body = r.content
    assert b"hasFocus" in body[:2000]
    assert len(body) == len(VISER_CLIENT.read_bytes()) + len(viser_proxy._EMBED_SHIM)
    # the package's page, untouched after the shim
    assert VISER_CLIENT.read_bytes().split(b"<head>", 1)[1] in body
    assert client.get("/scene/viewer/bad%20tab").status_code == 422


def test_websocket_is_proxied_with_the_viser_subprotocol_and_the_scene_is_built(client):
    _put(client, "tab-a", {"time": {"playing": False, "t": 2.0}})
    with viewer(client, "tab-a") as ws:
        assert ws.accepted_subprotocol == PROTOCOL
        names = set()
        for _ in range(40):  # the scene arrives as viser messages through the proxy
            for m in decode_frame(ws.receive_bytes()):
                names.add(m.get("name"))
            if "/wafer/face" in names and "/pad/bands" in names:
                break
        assert {"/wafer/face", "/pad/bands", "/carrier"} <= names
        nodes = _nodes(client, "tab-a")
        assert set(EXPECTED) <= set(nodes)
        s = client.get("/api/scene/tab-a").json()
        assert s["connected"] and s["t"] == pytest.approx(2.0) and not s["playing"]
        # linear tool at the paper example: belt shown, platen hidden, no stick point (v_p > omega R)
        assert nodes["/pad/belt"]["visible"] and not nodes["/platen"]["visible"]
        assert not nodes["/wafer/stick_point"]["visible"]
        belt = scene.BeltLayout.of(Params())
        assert nodes["/pad/rollers/front"]["position"][0] == pytest.approx(belt.span / 2)


def test_slider_changes_move_or_recolour_the_right_nodes(client):
    tab = "tab-sliders"
    _put(client, tab, {"time": {"playing": False, "t": 3.0}})
    with viewer(client, tab):
        before = _nodes(client, tab)
        # carrier speed: the field recolours, the stick point appears (v_p < omega R), the belt stays
        _put(client, tab, {"process": {"carrier_speed": 12.0}, "time": {"t": 3.0}})
        after = _nodes(client, tab)
        assert after["/wafer/face"]["data_digest"] != before["/wafer/face"]["data_digest"]
        assert after["/wafer/stick_point"]["visible"] and not before["/wafer/stick_point"]["visible"]
        assert after["/wafer/stick_point"]["position"][1] == pytest.approx(-200 * FT_MIN / 12.0)
        assert after["/pad/belt"]["vertices_digest"] == before["/pad/belt"]["vertices_digest"]
        assert after["/carrier"]["wxyz"] != before["/carrier"]["wxyz"]  # turned to omega t
        assert _turned_by(after["/carrier"]["wxyz"], 12.0 * 3.0)
        # belt length: the belt is re-shaped and the rollers move; the wafer field is untouched
        _put(client, tab, {"process": {"carrier_speed": 12.0}, "tool": {"belt_length": 3.5}})
        longer = _nodes(client, tab)
        assert longer["/pad/belt"]["vertices_digest"] != after["/pad/belt"]["vertices_digest"]
        span = scene.BeltLayout.of(Params.from_dict({"tool": {"belt_length": 3.5}})).span
        assert longer["/pad/rollers/front"]["position"][0] == pytest.approx(span / 2)
        assert longer["/wafer/face"]["data_digest"] == after["/wafer/face"]["data_digest"]
        # pressure changes nothing on a speed map; on the force-density map p h(|v_r|) it scales the
        # legend and leaves the (normalized) colours alone
        _put(client, tab, {"process": {"carrier_speed": 12.0, "pressure": 30000.0},
                           "tool": {"belt_length": 3.5}})
        p30 = _nodes(client, tab)
        assert p30["/wafer/face"]["data_digest"] == longer["/wafer/face"]["data_digest"]
        assert p30["/legend"]["text"] == longer["/legend"]["text"]
        force = _put(client, tab, {"view": {"color_by": "force"}})
        assert force["view"]["color_by"] == "force"
        f1 = _nodes(client, tab)
        assert f1["/wafer/face"]["data_digest"] != longer["/wafer/face"]["data_digest"]
        assert "kPa" in f1["/legend"]["text"]
        _put(client, tab, {"process": {"carrier_speed": 12.0, "pressure": 10000.0},
                           "tool": {"belt_length": 3.5}})
        f2 = _nodes(client, tab)
        assert f2["/wafer/face"]["data_digest"] == f1["/wafer/face"]["data_digest"]
        lo1, hi1 = _legend_range(f1)
        lo2, hi2 = _legend_range(f2)
        assert lo2 / lo1 == pytest.approx(1 / 3, rel=5e-3) and hi2 / hi1 == pytest.approx(1 / 3, rel=5e-3)
        _put(client, tab, {"view": {"arrows": False}})
        assert not _nodes(client, tab)["/wafer/arrows"]["visible"]
        # conditioner on a radial arm: the arm and pivot replace the rail
        _put(client, tab, {"conditioner": {"kind": "radial_arm"}})
        arm = _nodes(client, tab)
        assert arm["/conditioner/arm"]["visible"] and not arm["/conditioner/rail"]["visible"]
        # moving the clock moves the disk along its sweep (eq. 16) and carries the bands
        _put(client, tab, {"conditioner": {"kind": "linear"}, "time": {"t": 1.0}})
        n1 = _nodes(client, tab)
        _put(client, tab, {"time": {"t": 2.0}})
        n2 = _nodes(client, tab)
        p = Params()
        cond = scene.ConditionerLayout.of(p, scene.BeltLayout.of(p))
        for n, t in ((n1, 1.0), (n2, 2.0)):
            x, y = conditioning.disk_position(t, p, rail_x=cond.rail_x)
            assert n["/conditioner/disk"]["position"][:2] == pytest.approx([x, y], abs=1e-9)
        assert n1["/pad/bands"]["batched_positions_digest"] != n2["/pad/bands"]["batched_positions_digest"]


def test_the_legend_follows_the_pages_unit_system(client):
    tab = "tab-units"
    _put(client, tab, {"time": {"playing": False, "t": 1.0}})
    with viewer(client, tab):
        si = _nodes(client, tab)["/legend"]["text"]
        state = _put(client, tab, {"view": {"units": "eng"}})
        assert state["view"]["units"] == "eng"
        eng = _nodes(client, tab)["/legend"]["text"]
        assert si.endswith(" m/s") and eng.endswith(" ft/min")
        # the same sliding-speed range, in ft/min (1 ft/min = 0.00508 m/s)
        lo_si, hi_si = _legend_range({"/legend": {"text": si}})
        lo_eng, hi_eng = _legend_range({"/legend": {"text": eng}})
        assert hi_eng == pytest.approx(hi_si / FT_MIN, rel=1e-2)  # legend numbers have 3 digits or so
        assert lo_eng == pytest.approx(lo_si / FT_MIN, rel=1e-2)
        _put(client, tab, {"view": {"color_by": "force"}})
        assert _nodes(client, tab)["/legend"]["text"].endswith(" psi")
    assert client.put(f"/api/scene/{tab}", json={"view": {"units": "imperial"}}).status_code == 422


def _environment_messages(ws, after=8, frames=120) -> list[dict]:
    """The environment-map messages among a playing scene's next viser frames: read until the first
    one and ``after`` frames more (or ``frames`` in all)."""
    found, left = [], after
    for _ in range(frames):
        msgs = decode_frame(ws.receive_bytes())
        found += [m for m in msgs if m.get("type") == "EnvironmentMapMessage"]
        if found or not after:
            left -= 1
            if left < 0:
                break
    return found


def test_the_lighting_is_the_rooms_reflections_or_lamps_only_per_tab(client):
    # the room's reflections (an environment map) by default; a page that draws WebGL in software asks
    # for lamps only (view.environment false), with a sky light in the room's place, for its tab only
    tab = "tab-light"  # (playing: the scene sends frames all the time)
    _put(client, tab, {"time": {"playing": True}})
    with viewer(client, tab) as ws:
        env = _environment_messages(ws)
        assert len(env) == 1 and env[0]["hdri_data"]
        assert env[0]["environment_intensity"] == pytest.approx(0.45)
        assert not _nodes(client, tab)["/lighting/fill"]["visible"]
        state = _put(client, tab, {"view": {"environment": False}})
        assert state["view"]["environment"] is False
        env = _environment_messages(ws)
        assert len(env) == 1 and env[0]["hdri_data"] is None
        assert _nodes(client, tab)["/lighting/fill"]["visible"]
        _put(client, tab, {"view": {"environment": False, "arrows": False}})  # unchanged: not sent again
        assert _environment_messages(ws, after=0, frames=10) == []
        _put(client, tab, {"view": {"environment": True}})
        env = _environment_messages(ws)
        assert len(env) == 1 and env[0]["hdri_data"]
        assert not _nodes(client, tab)["/lighting/fill"]["visible"]
    # a tab that asks for lamps before its viewer connects never gets the map (30 to 130 KB)
    other = "tab-lamps"
    _put(client, other, {"view": {"environment": False}, "time": {"playing": True}})
    with viewer(client, other) as ws:
        env = _environment_messages(ws)
        assert env and all(m["hdri_data"] is None for m in env)
        assert _nodes(client, other)["/lighting/fill"]["visible"]
    r = client.put(f"/api/scene/{other}", json={"view": {"environment": "no"}})
    assert r.status_code == 422 and "environment" in r.text


def test_tool_kinds_switch_what_is_shown_without_rebuilding(client):
    tab = "tab-tools"
    _put(client, tab, {"time": {"playing": False, "t": 0.5}})
    with viewer(client, tab):
        built = client.get(f"/api/scene/{tab}").json()["connects"]
        rotary = _put(client, tab, {"tool": {"kind": "rotary"}, "time": {"t": 0.5}})
        n = _nodes(client, tab)
        assert n["/platen"]["visible"] and not n["/pad/belt"]["visible"] and not n["/conditioner"]["visible"]
        assert n["/platen"]["position"] == pytest.approx([0.0, Params().tool.center_offset, 0.0])
        assert _turned_by(n["/platen"]["wxyz"], Params().tool.platen_speed * 0.5)
        assert n["/platen/disk"]["radius"] > Params().tool.center_offset + Params().wafer.radius
        assert rotary["tool_kind"] == "rotary"
        _put(client, tab, {"tool": {"kind": "orbital"}, "time": {"t": 0.5}})
        n = _nodes(client, tab)
        assert n["/orbital_pad"]["visible"] and not n["/platen"]["visible"]
        t = Params().tool
        assert n["/orbital_pad"]["position"][:2] == pytest.approx(
            [t.orbit_radius * math.cos(t.orbit_speed * 0.5), t.orbit_radius * math.sin(t.orbit_speed * 0.5)])
        assert _turned_by(n["/wafer"]["wxyz"], t.orbit_speed * 0.5 + math.pi / 2)  # with the pad velocity
        assert client.get(f"/api/scene/{tab}").json()["connects"] == built  # handles moved, world not rebuilt


def test_two_tabs_stay_independent(client):
    _put(client, "tab-left", {"time": {"playing": False, "t": 1.0}})
    _put(client, "tab-right", {"process": {"carrier_speed": 12.0}, "time": {"playing": False, "t": 1.0}})
    with viewer(client, "tab-left"), viewer(client, "tab-right"):
        a, b = _nodes(client, "tab-left"), _nodes(client, "tab-right")
        assert a["/wafer/face"]["data_digest"] != b["/wafer/face"]["data_digest"]
        assert b["/wafer/stick_point"]["visible"] and not a["/wafer/stick_point"]["visible"]
        _put(client, "tab-left", {"tool": {"kind": "rotary"}})
        a2, b2 = _nodes(client, "tab-left"), _nodes(client, "tab-right")
        assert a2["/platen"]["visible"] and not b2["/platen"]["visible"]
        assert b2 == b  # nothing of the other tab moved
        sl, sr = client.get("/api/scene/tab-left").json(), client.get("/api/scene/tab-right").json()
        assert sl["client_id"] != sr["client_id"]


def test_scene_comes_back_after_the_websocket_drops(client):
    tab = "tab-drop"
    _put(client, tab, {"process": {"carrier_speed": 10.0}, "time": {"playing": False, "t": 1.5}})
    with viewer(client, tab) as ws:
        before = _nodes(client, tab)
        assert client.delete(f"/api/scene/{tab}/connection").json()["closed"] == 1
        with pytest.raises(WebSocketDisconnect) as closed:
            for _ in range(1000):
                ws.receive_bytes()
        assert closed.value.code == 1012
    _wait(client, tab, lambda s: not s["connected"])
    with viewer(client, tab):  # the viewer reconnects on the same tab
        s = client.get(f"/api/scene/{tab}").json()
        assert s["connects"] == 2 and s["t"] == pytest.approx(1.5)
        after = _nodes(client, tab)
        assert set(after) == set(before)
        # same settings, same scene
        for name in ("/wafer/face", "/pad/belt", "/wafer/stick_point", "/conditioner/disk"):
            assert after[name] == before[name], name


def test_a_client_of_another_viser_version_is_turned_away(client):
    with client.websocket_connect("/scene/viewer/tab-old", subprotocols=["viser-v0.0.1"]) as ws:
        assert ws.accepted_subprotocol == "viser-v0.0.1"
        with pytest.raises(WebSocketDisconnect) as closed:
            ws.receive_bytes()
    assert closed.value.code == 1002  # viser's version check, relayed by the proxy


def test_scene_api_validates_its_input(client):
    r = client.put("/api/scene/tab-v", json={"view": {"color_by": "rainbow"}})
    assert r.status_code == 422
    r = client.put("/api/scene/tab-v", json={"time": {"slow_motion": 0}})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "time.slow_motion"
    r = client.put("/api/scene/tab-v", json={"process": {"pad_speed": -1}})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "process.pad_speed"
    assert client.put("/api/scene/tab%20v", json={}).status_code == 422
    # settings pushed before the viewer connects are kept for it
    s = _put(client, "tab-v", {"tool": {"kind": "orbital"}, "time": {"t_end": 12.0, "slow_motion": 0.5}})
    assert s["tool_kind"] == "orbital" and s["t_end"] == 12.0 and s["slow_motion"] == 0.5
    assert not s["connected"]
    assert _put(client, "tab-v", {"time": {"t_end": None}})["t_end"] is None


def test_a_viewer_that_renders_slowly_gets_fewer_updates(client):
    tab = "tab-rate"
    _put(client, tab, {"time": {"playing": True, "slow_motion": 0.2}})
    with viewer(client, tab):
        s = _put(client, tab, {"time": {"update_rate": 2.0}})
        assert s["update_rate"] == 2.0
        f0 = client.get(f"/api/scene/{tab}").json()["frames"]
        time.sleep(2.0)
        f1 = client.get(f"/api/scene/{tab}").json()["frames"]
        assert 1 <= f1 - f0 <= 7  # about 2 per second, not the server's 25
        assert _put(client, tab, {"time": {"update_rate": None}})["update_rate"] is None
        _put(client, tab, {"time": {"playing": False}})
    r = client.put(f"/api/scene/{tab}", json={"time": {"update_rate": 0}})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "time.update_rate"
