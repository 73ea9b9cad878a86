"""The 3D view: a viser scene of the polisher for each browser tab, built once, then only moved.

Each browser tab owns a :class:`SceneSession` (its parameters, view options and
clock) under a tab id that the page puts into the address of its embedded
viewer (``/scene/viewer/<tab>``, see :mod:`app.viser_proxy`). When the viewer's
websocket connects, viser gives us a :class:`viser.ClientHandle`; the session
builds its nodes for that client only (``client.scene``) and from then on moves,
recolours and re-shapes those handles, batched in ``client.atomic()``. A slider
event assigns handle properties; it never rebuilds the world.

The scene lives in the tool frame of :mod:`cmpmodel.kinematics`: origin at the
wafer center, the pad surface at z = 0, the pad under the wafer moving in +x,
z up, lengths in metres. Where each thing lives:

========== ==========================================================================
module     what it holds
========== ==========================================================================
layout     where parts are drawn: belt loop, conditioner placement, conditioned trail
meshes     meshes and groove line sets of the parts, in their own frames
colors     palette, colour maps of the wafer field, band colours
field      wafer field: face image, force arrows, stick point; the view options
nodes      one class per part (belt, platen, orbital pad, wafer, carrier, conditioner)
           holding its viser handles, with ``build``, ``apply`` and ``frame``
session    one tab: parameters, view options, clock, and its world once connected
manager    the viser server, the sessions of all tabs, the animation loop
guard      viser's own port answers only requests carrying the proxy's key
========== ==========================================================================

What the view shows, and where it follows the model:

- ``/wafer/face`` is |v_r| (eq. 1 of Yi 2005) or the steady friction-force
  density p h(|v_r|) (eq. 4) over the wafer. On every tool the relative motion
  is a rigid rotation (docs/MODEL.md §6), so the field is that of a linear tool
  with pad speed :attr:`cmpmodel.Params.sliding_speed` and spin
  :attr:`cmpmodel.Params.relative_spin`; on the orbital tool it turns with the
  pad velocity, so ``/wafer`` turns with it. ``/wafer/arrows`` point along the
  friction force the pad exerts on the wafer, -v_r/|v_r|, with lengths
  proportional to the force density; ``/wafer/stick_point`` marks the
  instantaneous center of the relative rotation when it lies on the wafer
  (v_p < omega R on the linear tool).
- The conditioner disk follows :func:`cmpmodel.conditioning.disk_position`
  (eqs. 15-17). Each pad point under the disk center is carried along the belt
  loop at v_p: ``/pad/trajectory`` is the disk-center trail of Fig. 9(b), and
  ``/pad/bands`` its footprint (width 2 r_d), coloured by the forgetting weight
  beta^k of eq. (20), k = the belt cycles since the band was laid; bands older
  than N cycles (eq. 20) are gone. The disk is drawn upstream of the wafer at
  ``v_p t_d`` when that clears the wafer, otherwise just clear of it; the view
  then has a transport delay of that distance over v_p (``visual_delay``).
"""

from . import colors
from .colors import band_colors, colormap
from .field import (
    COLOR_MODES,
    FACE_PIXELS,
    FaceField,
    ViewOptions,
    face_field,
    field_angle,
    force_arrows,
    force_density,
    reference_velocity,
    stick_point,
)
from .layout import (
    MARKER_EVERY,
    MAX_LAPS,
    MAX_TRAIL,
    N_GROOVES,
    PAD_Z,
    TRAIL_SIZES,
    WAFER_Z,
    BeltLayout,
    ConditionerLayout,
    SceneLayout,
    TrailFrame,
    orbital_offset,
    orbital_pad_radius,
    platen_radius,
    trail_frame,
    trail_sampling,
    trail_window,
)
from .manager import TAB_ID, UPSTREAM_PREFIX, SceneManager
from .meshes import (
    boxes_mesh,
    circle_segments,
    disk_mesh,
    groove_colors,
    orbital_grooves,
    platen_grooves,
    ring_mesh,
)
from .nodes import (
    BeltNode,
    CarrierNode,
    ConditionerNode,
    OrbitalPadNode,
    PlatenNode,
    WaferNode,
    World,
)
from .session import SceneClock, SceneSession

# the palette under the names it had when the scene was one module
_BELT, _FRESH = colors.BELT, colors.FRESH

__all__ = [
    "COLOR_MODES", "FACE_PIXELS", "MARKER_EVERY", "MAX_LAPS", "MAX_TRAIL", "N_GROOVES", "PAD_Z", "TAB_ID",
    "TRAIL_SIZES", "UPSTREAM_PREFIX", "WAFER_Z", "BeltLayout", "BeltNode", "CarrierNode", "ConditionerLayout",
    "ConditionerNode", "FaceField", "OrbitalPadNode", "PlatenNode", "SceneClock", "SceneLayout",
    "SceneManager", "SceneSession", "TrailFrame", "ViewOptions", "WaferNode", "World", "band_colors",
    "boxes_mesh", "circle_segments", "colormap", "disk_mesh", "face_field", "field_angle", "force_arrows",
    "force_density", "groove_colors", "orbital_grooves", "orbital_offset", "orbital_pad_radius",
    "platen_grooves", "platen_radius", "reference_velocity", "ring_mesh", "stick_point", "trail_frame",
    "trail_sampling", "trail_window",
]
