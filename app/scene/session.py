"""One browser tab's 3D view: its parameters, view options and clock, and its scene once a viewer connects.

When the tab's viewer connects, :meth:`SceneSession.attach` builds the
:class:`~app.scene.nodes.World` for that client only (``client.scene``); from
then on every settings change and animation frame moves, recolours and
re-shapes its handles, batched in ``client.atomic()``. A slider event assigns
handle properties; it never rebuilds the world.
"""

from __future__ import annotations

import hashlib
import logging
import math
import threading
import time
from collections import deque
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from cmpmodel.errors import ParameterError
from cmpmodel.params import Params

from .field import ViewOptions, stick_point
from .layout import trail_window
from .nodes import World

log = logging.getLogger("cmp_explorer.scene")


@dataclass
class SceneClock:
    """Scene time: t = t_anchor + slow_motion (wall - wall_anchor) while playing, looping over [0, t_end).

    The page runs the same clock for its scrub bar and the torque-plot cursor
    and re-anchors it from every answer of the scene API.
    """

    playing: bool = True
    slow_motion: float = 0.2
    t_anchor: float = 0.0
    wall_anchor: float = field(default_factory=time.monotonic)
    t_end: float | None = None

    def now(self, wall: float | None = None) -> float:
        """Scene time [s] at monotonic wall-clock time ``wall`` [s] (now when None)."""
        wall = time.monotonic() if wall is None else wall
        t = self.t_anchor + (self.slow_motion * (wall - self.wall_anchor) if self.playing else 0.0)
        if self.t_end:
            t = math.fmod(t, self.t_end)
            if t < 0:
                t += self.t_end
        return max(t, 0.0)

    def set(self, *, playing=None, slow_motion=None, t=None, t_end=..., wall=None) -> None:
        """Play or pause, change the slow-motion factor [-], jump to t [s] or change the loop end [s].

        The clock is re-anchored at ``wall`` [s] so that the scene time does not jump
        unless ``t`` is given; raises ValueError for a value out of its range.
        """
        wall = time.monotonic() if wall is None else wall
        if t_end is not ...:
            if t_end is not None and not (math.isfinite(t_end) and t_end > 0):
                raise ParameterError("time.t_end",
                                     f"got {t_end!r}; allowed: a positive number of seconds or null",
                                     value=t_end, allowed="a positive number of seconds or null")
            self.t_end = t_end
        current = self.now(wall) if t is None else float(t)
        if not math.isfinite(current) or current < 0:
            raise ParameterError("time.t", f"got {t!r}; allowed: a time >= 0 s", value=t,
                                 allowed="a time >= 0 s")
        if slow_motion is not None:
            if not (math.isfinite(slow_motion) and 1e-4 <= slow_motion <= 10.0):
                raise ParameterError("time.slow_motion", f"got {slow_motion!r}; allowed: [0.0001, 10]",
                                     value=slow_motion, allowed="[0.0001, 10]")
            self.slow_motion = float(slow_motion)
        if playing is not None:
            self.playing = bool(playing)
        self.t_anchor, self.wall_anchor = current, wall
        if self.t_end:
            self.t_anchor = self.now(wall)


def _digest(value) -> str:
    """Short SHA-1 of an array's or a byte string's contents (to tell whether a node changed)."""
    if isinstance(value, bytes):
        data = value
    else:
        data = np.ascontiguousarray(np.asarray(value)).tobytes()
    return hashlib.sha1(data).hexdigest()[:12]


def _node_props(handle) -> dict[str, Any]:
    """The properties viser holds for a scene node: what it last sent to the client.

    viser has no public accessor for them; this reads its private ``handle._impl.props``,
    here only, so that a viser upgrade has one place to change.
    """
    return vars(handle._impl.props)


class SceneSession:
    """One browser tab: its parameters, view options and clock, and its world once the viewer connects."""

    def __init__(self, tab: str, params: Params | None = None):
        self.tab = tab
        self.params = params or Params()
        self.view = ViewOptions()
        self.clock = SceneClock()
        self.client = None
        self.world: World | None = None
        self.lock = threading.RLock()
        self.frames = 0
        self.connects = 0
        self.frame_walls: deque[float] = deque(maxlen=90)
        self.frame_seconds: deque[float] = deque(maxlen=90)
        self.last_seen = time.monotonic()
        self.built_at: float | None = None  # time the last world build took [s]
        self._dirty = False
        #: most updates per second the viewer wants (a page that renders slowly asks for fewer); None: all
        self.update_rate: float | None = None
        self.last_push = 0.0

    # -- client lifetime ----------------------------------------------------
    def attach(self, client) -> None:
        """Build the world for a viser client that connected for this tab (the only build per connect)."""
        with self.lock:
            self.client = client
            self.connects += 1
            t0 = time.perf_counter()
            with client.atomic():
                self.world = World.build(client.scene, self.params, self.view)
                self.world.apply(self.params, self.view)
                self.world.frame(self.clock.now())
            client.flush()
            self.built_at = time.perf_counter() - t0
            self.last_seen = time.monotonic()

    def detach(self, client) -> None:
        """Forget the world of a viser client that went away (if it is this tab's)."""
        with self.lock:
            if self.client is client:
                self.client, self.world = None, None
                self.last_seen = time.monotonic()

    @property
    def connected(self) -> bool:
        """Whether a viewer is connected and its world built."""
        return self.client is not None

    # -- settings -------------------------------------------------------------
    def update(self, *, params: Params | None = None, view: dict | None = None, time_: dict | None = None):
        """Apply new settings and, when a viewer is connected, show them at once."""
        with self.lock:
            if params is not None:
                self.params = params
            if view:
                self.view = replace(self.view, **view)
            if time_:
                time_ = dict(time_)
                if "update_rate" in time_:
                    rate = time_.pop("update_rate")
                    if rate is not None and not (math.isfinite(rate) and 0.5 <= rate <= 120.0):
                        allowed = "[0.5, 120] per second or null (the server's rate)"
                        raise ParameterError("time.update_rate", f"got {rate!r}; allowed: {allowed}",
                                             value=rate, allowed=allowed)
                    self.update_rate = None if rate is None else float(rate)
                if time_:
                    self.clock.set(**time_)
            self.last_seen = time.monotonic()
            self._dirty = True
            self.push(flush=True)

    def push(self, flush: bool = False) -> bool:
        """Show the scene at the current scene time (False when no viewer is connected).

        Parameters and view options are re-applied only after they changed; an
        animation frame only moves handles.
        """
        with self.lock:
            world, client = self.world, self.client
            if world is None or client is None:
                return False
            t0 = time.perf_counter()
            try:
                with client.atomic():
                    if self._dirty:
                        world.apply(self.params, self.view)
                        self._dirty = False
                    world.frame(self.clock.now())
            except RuntimeError as exc:  # the client went away mid-update
                log.debug("scene update for %s dropped: %s", self.tab, exc)
                return False
            if flush:
                client.flush()
            self.last_push = time.monotonic()
            self.frames += 1
            self.frame_seconds.append(time.perf_counter() - t0)
            self.frame_walls.append(time.monotonic())
            return True

    def state(self) -> dict[str, Any]:
        """The session as the scene API reports it: clock, view, frame statistics, visual delay."""
        with self.lock:
            walls = list(self.frame_walls)
            span = walls[-1] - walls[0] if len(walls) > 2 else 0.0
            fps = (len(walls) - 1) / span if span > 0 else 0.0
            cost = list(self.frame_seconds)
            cond = self.world.conditioner_layout if self.world is not None else None
            window, laps = trail_window(self.params)
            return {
                "tab": self.tab, "connected": self.connected,
                "client_id": None if self.client is None else self.client.client_id,
                "connects": self.connects, "t": self.clock.now(), "playing": self.clock.playing,
                "slow_motion": self.clock.slow_motion, "t_end": self.clock.t_end,
                "update_rate": self.update_rate,
                "tool_kind": self.params.tool.kind,
                "view": asdict(self.view),
                "frames": self.frames, "frame_rate": fps,
                "frame_ms": 1e3 * float(np.mean(cost)) if cost else None,
                "build_ms": None if self.built_at is None else 1e3 * self.built_at,
                "visual_delay": None if cond is None or not math.isfinite(cond.visual_delay)
                else cond.visual_delay,
                "trail_window": window, "trail_cycles": laps,
                "stick_point": stick_point(self.params),
            }

    def nodes(self) -> dict[str, dict[str, Any]]:
        """What the server holds for each node of this tab's scene (for tests and diagnostics)."""
        with self.lock:
            if self.world is None:
                return {}
            out = {}
            for handle in self.world.handles():
                info: dict[str, Any] = {
                    "type": type(handle).__name__, "visible": bool(handle.visible),
                    "position": [float(x) for x in handle.position],
                    "wxyz": [float(x) for x in handle.wxyz]}
                props = _node_props(handle)
                for key in ("color", "radius", "height", "dimensions", "text"):
                    if key in props:
                        val = props[key]
                        info[key] = list(val) if isinstance(val, tuple) else val
                for key in ("vertices", "points", "colors", "_data", "batched_positions", "batched_colors",
                            "batched_scales"):
                    if key in props:
                        info[f"{key.lstrip('_')}_digest"] = _digest(props[key])
                out[handle.name] = info
            return out
