"""Where the parts of the 3D view are drawn: the belt loop, the conditioner, the conditioned trail, the pads.

Everything is in the tool frame of :mod:`cmpmodel.kinematics`: origin at the
wafer center, the pad surface at z = 0, the pad under the wafer moving in +x,
z up, lengths in metres. The classes here are plain geometry of one parameter
set; :mod:`app.scene.nodes` turns them into viser handles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cmpmodel.belt import BeltLoop, Trail, conditioned_trail, loop_points
from cmpmodel.params import Params

MAX_TRAIL = 1024  # trail samples (band footprints) per client, at most
TRAIL_SIZES = (64, 128, 256, 384, 512, 768, 1024)  # a few array sizes, so a slider rarely resizes them
MAX_LAPS = 8  # belt cycles of bands drawn at most
N_GROOVES = 120  # transverse grooves on the belt
MARKER_EVERY = 10  # every tenth groove is light, so fast motion does not alias
PAD_Z = 0.0  # pad surface
WAFER_Z = 0.006  # wafer face above the pad, clear of the bands (<= 3.6 mm) and their center line (+2 mm)


def quat_z(angle: float) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of the rotation by ``angle`` [rad] about +z."""
    return (math.cos(0.5 * angle), 0.0, 0.0, math.sin(0.5 * angle))


def quat_y(angle) -> np.ndarray:
    """Unit quaternions (..., 4) of rotations by ``angle`` [rad] about +y (the roller axis)."""
    a = 0.5 * np.asarray(angle, dtype=float)
    z = np.zeros_like(a)
    return np.stack([np.cos(a), z, np.sin(a), z], axis=-1)


#: turns a viser cylinder (axis z) so that its axis lies across the belt (y)
ROLLER_WXYZ = (math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0)


# --------------------------------------------------------------------------- belt loop
@dataclass(frozen=True)
class BeltLayout:
    """The belt loop as drawn: top run at z = 0 centred on the wafer, two rollers, length L.

    ``u`` is the arc coordinate along the belt in the direction of motion, from
    the upstream end of the top run (x = -span/2): the top run is
    u in [0, span), the front (downstream) roller [span, span + pi r), the
    bottom run, then the rear roller. A pad point moves as u + v_p t (mod L).
    """

    length: float  # L [m]
    roller_radius: float  # r as drawn [m]
    span: float  # length of the top run (L - 2 pi r) / 2 [m]
    width: float  # across the belt [m]

    @classmethod
    def of(cls, params: Params) -> BeltLayout:
        L = params.tool.belt_length
        # a roller too large for the belt is drawn smaller, so the top run keeps 5 % of L
        r = min(params.tool.roller_radius, 0.45 * L / math.pi)
        sweep = params.half_range + params.conditioner.disk_radius if params.tool.kind == "linear" else 0.0
        reach = max(params.wafer.radius, sweep)
        return cls(length=L, roller_radius=r, span=0.5 * (L - 2.0 * math.pi * r), width=2.3 * reach)

    @property
    def loop(self) -> BeltLoop:
        """The loop as :mod:`cmpmodel.belt` takes it."""
        return BeltLoop(span=self.span, roller_radius=self.roller_radius, top_z=PAD_Z)

    def place(self, u, y, lift=0.0):
        """Points of the belt surface at arc coordinates ``u`` and lateral positions ``y``.

        ``lift`` moves the point off the surface along its outward normal [m].
        Returns positions (..., 3) [m] and the tilt angle theta of the surface
        about +y (the outward normal is (sin theta, 0, cos theta)); the loop is
        the stadium of :mod:`cmpmodel.belt`.
        """
        return loop_points(u, y, self.loop, lift)

    def u_of_x(self, x):
        """Arc coordinate of the top-run point above tool-frame x [m]."""
        return np.asarray(x, dtype=float) + 0.5 * self.span

    def surface(self, n_run: int = 8, n_arc: int = 28) -> tuple[np.ndarray, np.ndarray]:
        """Vertices and faces of the closed belt surface (fixed counts for any L and r)."""
        s, r = self.span, self.roller_radius
        u = np.concatenate([
            np.linspace(0.0, s, n_run, endpoint=False),
            s + np.linspace(0.0, math.pi * r, n_arc, endpoint=False),
            s + math.pi * r + np.linspace(0.0, s, n_run, endpoint=False),
            2 * s + math.pi * r + np.linspace(0.0, math.pi * r, n_arc, endpoint=False)])
        half = 0.5 * self.width
        left, _ = self.place(u, -half)
        right, _ = self.place(u, half)
        vertices = np.concatenate([left, right]).astype(np.float32)
        n = u.size
        i = np.arange(n)
        j = (i + 1) % n
        faces = np.concatenate([np.stack([i, j, i + n], 1), np.stack([j, j + n, i + n], 1)])
        return vertices, faces.astype(np.uint32)

    def grooves(self, t: float, pad_speed: float, lift: float = 0.0008) -> np.ndarray:
        """Transverse groove segments (N_GROOVES, 2, 3) carried by the belt at time t [s]."""
        u = np.arange(N_GROOVES) * (self.length / N_GROOVES) + pad_speed * t
        half = 0.5 * self.width
        ends, _ = self.place(u[:, None], np.array([-half, half]), lift)
        return ends.astype(np.float32)


# --------------------------------------------------------------------------- conditioner
@dataclass(frozen=True)
class ConditionerLayout:
    """Where the conditioner is drawn: sweep limits on the line x = rail_x, upstream of the wafer."""

    rail_x: float  # [m]
    pivot_x: float  # radial-arm pivot [m] (rail_x for the linear conditioner)
    visual_delay: float  # time for a pad point to travel from the disk to the wafer center [s]
    model_delay: float  # the model's transport delay t_d [s]

    @classmethod
    def of(cls, params: Params, belt: BeltLayout) -> ConditionerLayout:
        c, v = params.conditioner, params.process.pad_speed
        psi_max = math.asin(min(params.half_range / c.arm_length, 1.0)) if c.kind == "radial_arm" else 0.0
        bulge = c.arm_length * (1.0 - math.cos(psi_max))
        clear = params.wafer.radius + c.disk_radius + 0.03 + bulge
        wanted = v * c.delay
        distance = wanted if clear <= wanted <= 0.5 * belt.span else clear
        rail_x = -distance - bulge
        return cls(rail_x=rail_x, pivot_x=rail_x - c.arm_length * math.cos(psi_max),
                   visual_delay=(distance / v) if v > 0 else math.inf, model_delay=c.delay)


#: The conditioned trail at one instant (:class:`cmpmodel.belt.Trail`).
TrailFrame = Trail


def trail_window(params: Params) -> tuple[float, int]:
    """Length of the trail history drawn [s] and the number of belt cycles it spans (<= MAX_LAPS)."""
    T_p = params.belt_period
    if not math.isfinite(T_p):
        return 2.0 * params.conditioner.sweep_period, 0
    laps = min(params.cycles + 1, MAX_LAPS)
    return laps * T_p, laps


def trail_sampling(params: Params) -> tuple[float, int]:
    """Spacing of the laying times [s] and the number of trail samples drawn.

    Footprints sit r_d / 2.5 apart along the belt, so they overlap into a band;
    the count is rounded up to one of :data:`TRAIL_SIZES` (at most
    :data:`MAX_TRAIL`, spacing widened if needed).
    """
    window, _ = trail_window(params)
    v = params.process.pad_speed
    ds = params.conditioner.disk_radius / (2.5 * v) if v > 0 else window / 200
    needed = math.ceil(window / ds) + 2
    if needed > MAX_TRAIL:
        ds, needed = window / (MAX_TRAIL - 2), MAX_TRAIL
    return ds, next(n for n in TRAIL_SIZES if n >= needed)


def trail_frame(params: Params, layout: BeltLayout, cond: ConditionerLayout, t: float) -> TrailFrame:
    """The conditioned trail at time t: footprints of the disk laid at s <= t, carried by the belt.

    A pad point under the disk center at time s is at arc coordinate
    u(s) = u(x_c(s)) + v_p (t - s) at time t and carries the lateral position
    y_c(s); its forgetting weight is beta^k with k = floor((t - s) / T_p)
    (eq. 20), and it is drawn while k <= N. Laying times sit on a fixed grid
    (plus s = t), so the trail does not shimmer from frame to frame.
    """
    window, _ = trail_window(params)
    ds, n = trail_sampling(params)
    # newer bands on top: 1.2 mm plus 0.3 mm for each cycle younger than MAX_LAPS
    return conditioned_trail(t, params, layout.loop, rail_x=cond.rail_x, spacing=ds, size=n, window=window,
                             max_laps=MAX_LAPS, lift=(0.0012, 0.0003))


@dataclass(frozen=True)
class SceneLayout:
    """The layouts one parameter set implies: the belt loop and the conditioner placed on it."""

    belt: BeltLayout
    conditioner: ConditionerLayout

    @classmethod
    def of(cls, params: Params) -> SceneLayout:
        belt = BeltLayout.of(params)
        return cls(belt=belt, conditioner=ConditionerLayout.of(params, belt))


# --------------------------------------------------------------------------- rotary and orbital pads
def platen_radius(params: Params) -> float:
    """Radius of the rotary platen as drawn: it carries the wafer at the center offset [m]."""
    R, e = params.wafer.radius, params.tool.center_offset
    return max(e + 1.3 * R, 2.2 * R)


def orbital_pad_radius(params: Params) -> float:
    """Radius of the orbital pad as drawn: it covers the wafer over the whole orbit [m]."""
    return 1.6 * params.wafer.radius + params.tool.orbit_radius


def orbital_offset(params: Params, t: float) -> np.ndarray:
    """Position of the orbital pad center e_o (cos Omega_o t, sin Omega_o t, 0) [m]; its velocity is u(t)."""
    e, w = params.tool.orbit_radius, params.tool.orbit_speed
    return np.array([e * math.cos(w * t), e * math.sin(w * t), 0.0])
