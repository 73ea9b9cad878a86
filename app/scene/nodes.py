"""The parts of one client's scene: each adds its viser nodes once, then re-shapes and moves them.

A part is a dataclass whose init fields are its viser handles, in the order it
adds them; its other fields are what :meth:`~Part.apply` keeps for
:meth:`~Part.frame`. Every part has the same three steps:

- ``build(scene, params, view)`` (a classmethod) adds the nodes, once per client;
- ``apply(params, view, layout)`` re-shapes and recolours for new parameters or
  view options, sending only what changed since the last call;
- ``frame(t)`` moves what moves to scene time t [s], every animation frame.

:class:`World` holds the seven parts of one client and runs each step over all of
them; the session batches every step in ``client.atomic()``. Node tree::

    /pad (/belt /grooves /rollers/front /rollers/rear)   BeltNode: linear tool, belt of length L
    /platen (/disk /grooves)                             PlatenNode: rotary tool, Omega about (0, e)
    /orbital_pad (/disk /grooves /marker) /orbit         OrbitalPadNode: orbital tool on its circle
    /wafer (/face /rim /arrows /stick_point) /legend     WaferNode: relative-velocity field, tool frame
    /carrier (/ring /spokes /spindle /notch)             CarrierNode: turning at omega
    /conditioner (/rail /pivot /arm /post /disk)         ConditionerNode: sweeping with period T_c,
    /pad/trajectory /pad/bands                           and its trail and conditioned bands on the belt
    /lighting/fill                                       LightingNode: environment map or a sky light
"""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from cmpmodel import conditioning
from cmpmodel.params import Params
from cmpmodel.units import from_si

from .colors import BELT, FRESH, SRGB_TO_LINEAR, TRAIL, band_colors
from .field import LEGEND_UNITS, FaceField, ViewOptions, face_field, field_angle, force_arrows, stick_point
from .layout import (
    PAD_Z,
    ROLLER_WXYZ,
    TRAIL_SIZES,
    WAFER_Z,
    BeltLayout,
    ConditionerLayout,
    SceneLayout,
    TrailFrame,
    orbital_offset,
    orbital_pad_radius,
    platen_radius,
    quat_z,
    trail_frame,
)
from .meshes import (
    boxes_mesh,
    circle_segments,
    disk_mesh,
    groove_colors,
    orbital_grooves,
    platen_grooves,
    ring_mesh,
)

if TYPE_CHECKING:
    import viser

#: The room whose reflections light the scene (viser's preset), and how strongly [-].
ENVIRONMENT = "warehouse"
ENVIRONMENT_INTENSITY = 0.45
#: The sky light that stands in for the room without them [-].
FILL_INTENSITY = 1.2


class Changes:
    """The inputs each shape of a part was last built from, so that a re-shape sends only what changed."""

    def __init__(self) -> None:
        self._last: dict[str, Any] = {}

    def __call__(self, key: str, value: Any) -> bool:
        """Whether ``value`` differs from the one last seen under ``key`` (and remember it)."""
        if key in self._last and self._last[key] == value:
            return False
        self._last[key] = value
        return True


def _state(default: Any = None) -> Any:
    """A field that is part state, not a handle (set by ``apply``)."""
    return field(init=False, repr=False, default=default)


def _changes() -> Any:
    """The :class:`Changes` of a part (a field that is not a handle)."""
    return field(init=False, repr=False, default_factory=Changes)


@dataclass
class Part(abc.ABC):
    """A part of the scene; its init fields are its viser handles."""

    @classmethod
    @abc.abstractmethod
    def build(cls, scene: viser.SceneApi, params: Params, view: ViewOptions) -> Part:
        """Add the part's nodes to ``scene`` (a client's ``client.scene``) and hold their handles."""

    @abc.abstractmethod
    def apply(self, params: Params, view: ViewOptions, layout: SceneLayout) -> None:
        """Re-shape and recolour for new parameters or view options (only what they change)."""

    @abc.abstractmethod
    def frame(self, t: float) -> None:
        """Move what moves to scene time t [s] (with the parameters last applied)."""

    def handles(self) -> Iterator[viser.SceneNodeHandle]:
        """The viser handles of this part, in the order they were added."""
        for f in dataclasses.fields(self):
            if f.init:
                yield getattr(self, f.name)


def _fmt(x: float) -> str:
    """A legend number: three significant digits, exponent form from 1e4 on."""
    return f"{x:.3g}" if abs(x) < 1e4 else f"{x:.3e}"


# --------------------------------------------------------------------------- linear tool
@dataclass
class BeltNode(Part):
    """The belt loop of the linear tool: surface, grooves carried at v_p, and the two rollers."""

    pad: viser.FrameHandle  # /pad
    belt: viser.MeshHandle  # /pad/belt
    grooves: viser.LineSegmentsHandle  # /pad/grooves
    front_roller: viser.CylinderHandle  # /pad/rollers/front
    rear_roller: viser.CylinderHandle  # /pad/rollers/rear
    layout: BeltLayout | None = _state()
    pad_speed: float = _state(0.0)  # v_p [m/s]
    shown: bool = _state(False)
    changed: Changes = _changes()

    @classmethod
    def build(cls, scene: viser.SceneApi, params: Params, view: ViewOptions) -> BeltNode:
        belt = BeltLayout.of(params)
        verts, faces = belt.surface()

        def roller(name: str) -> viser.CylinderHandle:
            return scene.add_cylinder(f"/pad/rollers/{name}", radius=belt.roller_radius,
                                      height=belt.width * 1.04, color=(150, 156, 164), radial_segments=40,
                                      wxyz=ROLLER_WXYZ, cast_shadow=False)

        return cls(
            pad=scene.add_frame("/pad", show_axes=False),
            belt=scene.add_mesh_simple("/pad/belt", verts, faces, color=tuple(BELT), side="double",
                                       flat_shading=False, cast_shadow=False),
            grooves=scene.add_line_segments("/pad/grooves", belt.grooves(0.0, 0.0), groove_colors(),
                                            thickness=0.003),
            front_roller=roller("front"), rear_roller=roller("rear"))

    def apply(self, params: Params, view: ViewOptions, layout: SceneLayout) -> None:
        linear = params.tool.kind == "linear"
        for handle in (self.belt, self.grooves, self.front_roller, self.rear_roller):
            handle.visible = linear
        belt = layout.belt
        self.layout, self.pad_speed, self.shown = belt, params.process.pad_speed, linear
        if linear and self.changed("belt", belt):
            self.belt.vertices = belt.surface()[0]
            s2, r = 0.5 * belt.span, belt.roller_radius
            for roller, x in ((self.front_roller, s2), (self.rear_roller, -s2)):
                roller.radius = max(r - 0.004, 0.002)
                roller.height = belt.width * 1.04
                roller.position = (x, 0.0, PAD_Z - r)

    def frame(self, t: float) -> None:
        if self.shown:
            self.grooves.points = self.layout.grooves(t, self.pad_speed)


def _grooved_disk(scene: viser.SceneApi, root: str, groove_points, groove_colors):
    """A hidden frame ``root`` holding a unit-radius pad disk and its grooves (rotary platen, orbital pad).

    Returns the handles (frame, disk, grooves); the disk is drawn at radius 1 [m] until
    :func:`_resize_grooved_disk` sets the pad radius.
    """
    frame = scene.add_frame(root, show_axes=False, visible=False)
    disk = scene.add_cylinder(f"{root}/disk", radius=1.0, height=0.03, color=tuple(BELT),
                              radial_segments=96, position=(0, 0, PAD_Z - 0.015), cast_shadow=False)
    grooves = scene.add_line_segments(f"{root}/grooves", groove_points, groove_colors, thickness=0.003)
    return frame, disk, grooves


def _resize_grooved_disk(disk, grooves, radius: float, groove_pattern) -> None:
    """Set the pad disk to ``radius`` [m] and redraw its grooves ``groove_pattern(radius)``."""
    disk.radius = radius
    points, colors = groove_pattern(radius)
    grooves.points = points
    grooves.colors = colors


# --------------------------------------------------------------------------- rotary tool
@dataclass
class PlatenNode(Part):
    """The rotary platen, centred at (0, e) and turning at Omega (drawn at unit radius, then scaled)."""

    platen: viser.FrameHandle  # /platen
    disk: viser.CylinderHandle  # /platen/disk
    grooves: viser.LineSegmentsHandle  # /platen/grooves
    center_offset: float = _state(0.0)  # e [m]
    platen_speed: float = _state(0.0)  # Omega [rad/s]
    shown: bool = _state(False)
    changed: Changes = _changes()

    @classmethod
    def build(cls, scene: viser.SceneApi, params: Params, view: ViewOptions) -> PlatenNode:
        platen, disk, grooves = _grooved_disk(scene, "/platen", *platen_grooves(1.0))
        return cls(platen=platen, disk=disk, grooves=grooves)

    def apply(self, params: Params, view: ViewOptions, layout: SceneLayout) -> None:
        t = params.tool
        rotary = t.kind == "rotary"
        self.platen.visible = rotary
        self.center_offset, self.platen_speed, self.shown = t.center_offset, t.platen_speed, rotary
        if rotary and self.changed("platen", (t.center_offset, params.wafer.radius)):
            Rp = platen_radius(params)
            _resize_grooved_disk(self.disk, self.grooves, Rp, platen_grooves)

    def frame(self, t: float) -> None:
        if self.shown:
            self.platen.position = (0.0, self.center_offset, 0.0)
            self.platen.wxyz = quat_z(self.platen_speed * t)


# --------------------------------------------------------------------------- orbital tool
@dataclass
class OrbitalPadNode(Part):
    """The orbital pad, translating on its circle of radius e_o at Omega_o; a marker and its orbit."""

    orbital_pad: viser.FrameHandle  # /orbital_pad
    disk: viser.CylinderHandle  # /orbital_pad/disk
    grooves: viser.LineSegmentsHandle  # /orbital_pad/grooves
    marker: viser.IcosphereHandle  # /orbital_pad/marker
    orbit: viser.LineSegmentsHandle  # /orbit: the circle the marker runs on
    params: Params | None = _state()
    shown: bool = _state(False)
    changed: Changes = _changes()

    @classmethod
    def build(cls, scene: viser.SceneApi, params: Params, view: ViewOptions) -> OrbitalPadNode:
        orbital_pad, disk, grooves = _grooved_disk(scene, "/orbital_pad", *orbital_grooves(0.3))
        return cls(
            orbital_pad=orbital_pad, disk=disk, grooves=grooves,
            marker=scene.add_icosphere("/orbital_pad/marker", radius=0.012, color=(255, 140, 26)),
            orbit=scene.add_line_segments("/orbit", circle_segments(0.01), (255, 140, 26), thickness=0.002,
                                          visible=False))

    def apply(self, params: Params, view: ViewOptions, layout: SceneLayout) -> None:
        t = params.tool
        orbital = t.kind == "orbital"
        self.orbital_pad.visible = orbital
        self.orbit.visible = orbital
        self.params, self.shown = params, orbital
        if orbital and self.changed("orbital", (t.orbit_radius, params.wafer.radius)):
            Rpad = orbital_pad_radius(params)
            _resize_grooved_disk(self.disk, self.grooves, Rpad, orbital_grooves)
            self.marker.position = (0.85 * Rpad, 0.0, 0.004)
            self.orbit.points = circle_segments(t.orbit_radius, center=(0.85 * Rpad, 0.0), z=0.004,
                                                n=48).astype(np.float32)

    def frame(self, t: float) -> None:
        if self.shown:
            self.orbital_pad.position = orbital_offset(self.params, t)


# --------------------------------------------------------------------------- wafer
@dataclass
class WaferNode(Part):
    """The wafer and the field of the relative motion on it, in the ``/wafer`` frame, and its legend.

    The frame turns with the pad velocity (:func:`~app.scene.field.field_angle`):
    fixed on the linear and rotary tools, with the orbit on the orbital tool.
    """

    wafer: viser.FrameHandle  # /wafer
    face: viser.ImageHandle  # /wafer/face: |v_r| or p h(|v_r|)
    rim: viser.LineSegmentsHandle  # /wafer/rim
    arrows: viser.ArrowsHandle  # /wafer/arrows: along the friction force on the wafer
    stick_point: viser.IcosphereHandle  # /wafer/stick_point: center of the relative rotation
    legend: viser.LabelHandle  # /legend: what the face colours show, and their range
    params: Params | None = _state()
    shown_field: FaceField | None = _state()  # the field the face shows
    changed: Changes = _changes()

    @classmethod
    def build(cls, scene: viser.SceneApi, params: Params, view: ViewOptions) -> WaferNode:
        face = face_field(params, view.color_by)
        R = params.wafer.radius
        arrows, _ = force_arrows(params)
        return cls(
            wafer=scene.add_frame("/wafer", show_axes=False),
            face=scene.add_image("/wafer/face", face.image, 2 * R, 2 * R, format="png",
                                 position=(0, 0, PAD_Z + WAFER_Z), cast_shadow=False, receive_shadow=False),
            rim=scene.add_line_segments("/wafer/rim", circle_segments(R, z=WAFER_Z + 0.0005, n=96),
                                        (28, 39, 51), thickness=0.003),
            arrows=scene.add_arrows("/wafer/arrows", arrows, (200, 30, 40), shaft_radius=0.0025,
                                    head_radius=0.007, head_length=0.014),
            stick_point=scene.add_icosphere("/wafer/stick_point", radius=0.011, color=(230, 0, 0),
                                            position=(0, 0, WAFER_Z + 0.006), visible=False),
            legend=scene.add_label("/legend", "", position=(0, 0, 0), anchor="top-left"))

    def apply(self, params: Params, view: ViewOptions, layout: SceneLayout) -> None:
        # the face is recoloured only when what it depends on changes
        R = params.wafer.radius
        force = view.color_by == "force"
        field_inputs = (params.sliding_speed, params.relative_spin, R, view.color_by, view.units,
                        params.process.pressure if force else None, params.friction if force else None)
        if self.changed("face", field_inputs):
            face = face_field(params, view.color_by)
            self.face.image = face.image
            self.face.render_width = 2 * R
            self.face.render_height = 2 * R
            self.shown_field = face
            # the page's units (and kPa rather than Pa, which reads better)
            unit = LEGEND_UNITS[view.units].get(face.unit, face.unit)
            lo, hi = (float(from_si(x, unit)) for x in (face.lo, face.hi))
            self.legend.text = f"{face.label}: {_fmt(lo)} – {_fmt(hi)} {unit}"
            self.legend.position = (1.2 * R, -1.25 * R, 0.03)
        if self.changed("arrows", (params.sliding_speed, params.relative_spin, R, params.process.pressure,
                                   params.friction)):
            self.arrows.points = force_arrows(params)[0]
        self.arrows.visible = view.arrows
        if self.changed("rim", R):
            self.rim.points = circle_segments(R, z=WAFER_Z + 0.0005, n=96).astype(np.float32)
        sp = stick_point(params)
        self.stick_point.visible = sp is not None
        if sp is not None:
            self.stick_point.position = (sp[0], sp[1], WAFER_Z + 0.006)
        self.params = params

    def frame(self, t: float) -> None:
        kind = self.params.tool.kind
        if kind == "orbital" or self.changed("angle", kind):  # fixed unless the pad orbits
            self.wafer.wxyz = quat_z(field_angle(self.params, t))


# --------------------------------------------------------------------------- carrier
@dataclass
class CarrierNode(Part):
    """The carrier holding the wafer: retaining ring, spokes, spindle and a notch, turning at omega."""

    carrier: viser.FrameHandle  # /carrier
    ring: viser.MeshHandle  # /carrier/ring
    spokes: viser.MeshHandle  # /carrier/spokes
    spindle: viser.CylinderHandle  # /carrier/spindle
    notch: viser.MeshHandle  # /carrier/notch: shows the wafer turning
    carrier_speed: float = _state(0.0)  # omega [rad/s]
    changed: Changes = _changes()

    @staticmethod
    def notch_boxes(R: float) -> list:
        """The notch at the wafer edge, as :func:`~app.scene.meshes.boxes_mesh` boxes [m]."""
        return [((R - 0.007, 0.0, WAFER_Z + 0.002), (0.014, 0.009, 0.003), 0.0)]

    @staticmethod
    def spoke_boxes(R: float) -> list:
        """Three spokes from the spindle to the ring, as :func:`~app.scene.meshes.boxes_mesh` boxes [m]."""
        L = 1.1 * R
        return [((0.5 * L * math.cos(a), 0.5 * L * math.sin(a), 0.05), (L, 0.018, 0.012), a)
                for a in (0.0, 2 * math.pi / 3, 4 * math.pi / 3)]

    @classmethod
    def build(cls, scene: viser.SceneApi, params: Params, view: ViewOptions) -> CarrierNode:
        R = params.wafer.radius
        rv, rf = ring_mesh(1.0, 1.15, 0.025)
        return cls(
            carrier=scene.add_frame("/carrier", show_axes=False),
            ring=scene.add_mesh_simple("/carrier/ring", rv, rf, color=(205, 210, 216)),
            spokes=scene.add_mesh_simple("/carrier/spokes", *boxes_mesh(cls.spoke_boxes(R)),
                                         color=(224, 123, 57)),
            spindle=scene.add_cylinder("/carrier/spindle", radius=0.02, height=0.16, color=(160, 166, 174),
                                       position=(0, 0, 0.135)),
            notch=scene.add_mesh_simple("/carrier/notch", *boxes_mesh(cls.notch_boxes(R)),
                                        color=(20, 20, 20)))

    def apply(self, params: Params, view: ViewOptions, layout: SceneLayout) -> None:
        R = params.wafer.radius
        if self.changed("wafer", R):
            self.ring.vertices = ring_mesh(R + 0.004, 1.15 * R + 0.004, 0.025)[0]
            self.spokes.vertices = boxes_mesh(self.spoke_boxes(R))[0]
            self.notch.vertices = boxes_mesh(self.notch_boxes(R))[0]
        self.carrier_speed = params.process.carrier_speed

    def frame(self, t: float) -> None:
        self.carrier.wxyz = quat_z(self.carrier_speed * t)


# --------------------------------------------------------------------------- conditioner
@dataclass
class ConditionerNode(Part):
    """The conditioner of the linear tool, its disk at :func:`cmpmodel.conditioning.disk_position`
    (eqs. 15-17), and the trail it leaves on the belt.

    ``/pad/bands`` are the disk footprints laid along the trail, coloured by the
    forgetting weight beta^k of eq. (20); ``/pad/trajectory`` is the disk-center
    line (Fig. 9(b)). Both are carried by the belt (:func:`~app.scene.layout.trail_frame`).
    """

    conditioner: viser.FrameHandle  # /conditioner
    rail: viser.BoxHandle  # /conditioner/rail: linear conditioner
    pivot: viser.CylinderHandle  # /conditioner/pivot: radial arm
    arm: viser.BoxHandle  # /conditioner/arm: radial arm
    post: viser.CylinderHandle  # /conditioner/disk/post
    disk: viser.CylinderHandle  # /conditioner/disk
    bands: viser.BatchedMeshHandle  # /pad/bands
    trajectory: viser.LineSegmentsHandle  # /pad/trajectory
    params: Params | None = _state()
    layout: SceneLayout | None = _state()
    shown: bool = _state(False)
    _drawn: TrailFrame | None = _state()  # the trail last shown

    @classmethod
    def build(cls, scene: viser.SceneApi, params: Params, view: ViewOptions) -> ConditionerNode:
        dv, df = disk_mesh()
        n = TRAIL_SIZES[0]
        return cls(
            conditioner=scene.add_frame("/conditioner", show_axes=False),
            rail=scene.add_box("/conditioner/rail", dimensions=(0.04, 1.0, 0.03), color=(120, 128, 138)),
            pivot=scene.add_cylinder("/conditioner/pivot", radius=0.03, height=0.16, color=(120, 128, 138)),
            arm=scene.add_box("/conditioner/arm", dimensions=(1.0, 0.03, 0.02), color=(140, 148, 158)),
            disk=scene.add_cylinder("/conditioner/disk", radius=1.0, height=0.016, color=(60, 66, 74),
                                    radial_segments=48),
            # a child of the disk, so one pose update a frame moves both
            post=scene.add_cylinder("/conditioner/disk/post", radius=0.012, height=0.14,
                                    color=(110, 116, 124), position=(0.0, 0.0, 0.077)),
            bands=scene.add_batched_meshes_simple(
                "/pad/bands", dv, df, batched_wxyzs=np.tile([1.0, 0, 0, 0], (n, 1)),
                batched_positions=np.zeros((n, 3)), batched_scales=np.zeros(n),
                batched_colors=np.tile(FRESH, (n, 1)).astype(np.uint8), lod="off", side="double",
                cast_shadow=False, receive_shadow=False),
            trajectory=scene.add_line_segments("/pad/trajectory", np.zeros((n // 2 - 1, 2, 3)), tuple(TRAIL),
                                               thickness=0.004))

    def apply(self, params: Params, view: ViewOptions, layout: SceneLayout) -> None:
        c, cond = params.conditioner, layout.conditioner
        linear, arm = params.tool.kind == "linear", c.kind == "radial_arm"
        self.conditioner.visible = linear
        self.bands.visible = linear and c.enabled
        self.trajectory.visible = linear and c.enabled
        self.rail.visible = not arm
        self.pivot.visible = arm
        self.arm.visible = arm
        self.disk.radius = c.disk_radius
        Y = params.half_range
        self.rail.dimensions = (0.04, 2 * (Y + c.disk_radius) + 0.12, 0.03)
        self.rail.position = (cond.rail_x, 0.0, 0.15)
        self.pivot.position = (cond.pivot_x, 0.0, 0.08)
        self.arm.dimensions = (c.arm_length, 0.03, 0.02)
        self.params, self.layout, self.shown = params, layout, linear
        self._drawn = None  # new disk radius or colours: send the bands whole

    def frame(self, t: float) -> None:
        if not self.shown:
            return
        params, cond = self.params, self.layout.conditioner
        c = params.conditioner
        t_disk = t if c.enabled else 0.0  # a disabled conditioner stays parked at -Y
        x_c, y_c = conditioning.disk_position(np.array([t_disk]), params, rail_x=cond.rail_x)
        x_c, y_c = float(x_c[0]), float(y_c[0])
        self.disk.position = (x_c, y_c, PAD_Z + 0.008)
        if c.kind == "radial_arm":
            dx, dy = x_c - cond.pivot_x, y_c
            self.arm.position = (cond.pivot_x + 0.5 * dx, 0.5 * dy, 0.15)
            self.arm.wxyz = quat_z(math.atan2(dy, dx))
        if c.enabled:
            self._trail(trail_frame(params, self.layout.belt, cond, t))

    def _trail(self, tr) -> None:
        """Show the footprints and the disk-center line of a :class:`~app.scene.layout.TrailFrame`."""
        bands = self.bands  # all four arrays in one atomic batch, so a new size arrives whole
        bands.batched_positions = np.where(tr.valid[:, None], tr.positions, 0.0)
        bands.batched_wxyzs = tr.wxyz
        # scales and colours change only when a band is laid, forgotten or ages a cycle: a cheap
        # comparison here spares viser's cast-and-compare of arrays that did not change
        if self._drawn is None or not np.array_equal(self._drawn.valid, tr.valid):
            bands.batched_scales = np.where(tr.valid, self.params.conditioner.disk_radius, 0.0)
        if self._drawn is None or not np.array_equal(self._drawn.weights, tr.weights):
            bands.batched_colors = SRGB_TO_LINEAR[band_colors(tr.weights)]
        self._drawn = tr
        # the disk-center line, every second sample, just above the bands
        keep, theta = tr.valid[::2], tr.theta[::2]
        p = np.where(keep[:, None], tr.positions[::2], tr.positions[0])
        p = p + 0.002 * np.stack([np.sin(theta), np.zeros(theta.size), np.cos(theta)], 1)
        seg = np.stack([p[:-1], p[1:]], axis=1)
        seg[~(keep[:-1] & keep[1:])] = p[0]
        self.trajectory.points = seg.astype(np.float32)


# --------------------------------------------------------------------------- one client's scene
@dataclass
class LightingNode(Part):
    """The light: the reflections of a room (an environment map) with viser's lamps, or the lamps with a
    sky light standing in for the room (``view.environment`` false).

    The environment map is two thirds of the work of a frame where WebGL runs in software (measured
    with SwiftShader: 140 against 48 ms a frame at 1072 x 522 pixels); the page asks for the lamps
    there.
    """

    fill: viser.HemisphereLightHandle
    scene: Any = _state()
    changes: Changes = _changes()

    @classmethod
    def build(cls, scene: viser.SceneApi, params: Params, view: ViewOptions) -> LightingNode:
        node = cls(fill=scene.add_light_hemisphere("/lighting/fill", sky_color=(255, 255, 255),
                                                   ground_color=(150, 150, 160), intensity=FILL_INTENSITY,
                                                   visible=not view.environment))
        node.scene = scene
        return node

    def apply(self, params: Params, view: ViewOptions, layout: SceneLayout) -> None:
        if self.changes("environment", view.environment):
            # one client's environment (its scene API), sent only when it changes: each sends the map
            self.scene.configure_environment_map(hdri=ENVIRONMENT if view.environment else None,
                                                 environment_intensity=ENVIRONMENT_INTENSITY)
            self.fill.visible = not view.environment

    def frame(self, t: float) -> None:
        pass


@dataclass
class World:
    """The parts of one client's scene, built once; every step runs over all of them."""

    belt: BeltNode
    platen: PlatenNode
    orbital_pad: OrbitalPadNode
    wafer: WaferNode
    carrier: CarrierNode
    conditioner: ConditionerNode
    lighting: LightingNode
    layout: SceneLayout | None = _state()  # of the parameters last applied

    @classmethod
    def build(cls, scene: viser.SceneApi, params: Params, view: ViewOptions) -> World:
        """Add every node of the scene to ``scene`` (a client's ``client.scene``)."""
        return cls(belt=BeltNode.build(scene, params, view), platen=PlatenNode.build(scene, params, view),
                   orbital_pad=OrbitalPadNode.build(scene, params, view),
                   wafer=WaferNode.build(scene, params, view), carrier=CarrierNode.build(scene, params, view),
                   conditioner=ConditionerNode.build(scene, params, view),
                   lighting=LightingNode.build(scene, params, view))

    def parts(self) -> tuple[Part, ...]:
        """The parts, in the order they were built."""
        return (self.belt, self.platen, self.orbital_pad, self.wafer, self.carrier, self.conditioner,
                self.lighting)

    def apply(self, params: Params, view: ViewOptions) -> None:
        """Re-shape and recolour every part for new parameters or view options."""
        layout = SceneLayout.of(params)
        for part in self.parts():
            part.apply(params, view, layout)
        self.layout = layout

    def frame(self, t: float) -> None:
        """Move everything that moves to scene time t [s]."""
        for part in self.parts():
            part.frame(t)

    @property
    def conditioner_layout(self) -> ConditionerLayout | None:
        return None if self.layout is None else self.layout.conditioner

    def handles(self) -> Iterator[viser.SceneNodeHandle]:
        """Every viser handle of the scene."""
        for part in self.parts():
            yield from part.handles()
