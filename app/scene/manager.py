"""All 3D views: the viser server, one :class:`~app.scene.session.SceneSession` per browser tab, and
the animation loop that moves the playing ones.

Each browser tab owns a session under a tab id that the page puts into the
address of its embedded viewer (``/scene/viewer/<tab>``, see
:mod:`app.viser_proxy`); the proxy opens its upstream connection to viser on
``/tab/<id>``, and :class:`SceneManager` hands each viser client that connects
to the session of the tab in that path.
"""

from __future__ import annotations

import contextlib
import io
import logging
import re
import secrets
import threading
import time
import warnings

from cmpmodel.errors import ParameterError

from .guard import proxy_only
from .session import SceneSession

log = logging.getLogger("cmp_explorer.scene")
# a frame may still be queued for a viewer in the moment it disconnects; that is expected
warnings.filterwarnings("ignore", message=r"Queued a \w+ on a closed connection")

#: A tab id: what the page may put into the viewer address.
TAB_ID = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
#: Share of each animation tick that frames may take at most; the rest is left to the API [-].
BUSY_SHARE = 0.6
#: Path under which the proxy connects to viser for a tab (viser sees ``/tab/<id>``).
UPSTREAM_PREFIX = "/tab/"


def _handshake_path(server, client_id: int) -> str:
    """Path of the websocket request a viser client connected with ("" when unknown).

    viser keeps the connection of each client id, whose handshake request
    carries the path, but has no public accessor for it; this reads its private
    ``server._websock_server._live_connections``, here only, so that a viser
    upgrade has one place to change.
    """
    conns = getattr(server._websock_server, "_live_connections", {})
    conn = conns.get(client_id)
    return getattr(getattr(conn, "request", None), "path", "") or ""


class SceneManager:
    """The viser server, one session per tab, and the animation loop that moves the playing ones.

    The viser server starts on first use on ``host:port`` (port 0: a free
    one); its real port is always read back with ``server.get_port()``
    because viser moves to the next port when the one asked for is taken.
    """

    def __init__(self, *, host: str = "127.0.0.1", port: int = 0, frame_rate: float = 30.0,
                 max_sessions: int = 64, idle_seconds: float = 900.0):
        if not (1.0 <= frame_rate <= 120.0):
            raise ParameterError("frame_rate", f"got {frame_rate!r}; allowed: [1, 120] frames per second",
                                 value=frame_rate, allowed="[1, 120] frames per second")
        self.host, self.requested_port = host, port
        self.frame_rate = frame_rate
        self.max_sessions, self.idle_seconds = max_sessions, idle_seconds
        self.server = None
        #: What the proxy sends viser in :data:`~app.scene.guard.PROXY_HEADER` (see :mod:`app.scene.guard`).
        self.proxy_key = secrets.token_urlsafe(32)
        self.sessions: dict[str, SceneSession] = {}
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # -- server lifetime ------------------------------------------------------
    def start(self) -> int:
        """Start viser and the animation loop (once); returns viser's port."""
        with self._lock:
            if self.server is None:
                import viser

                # viser prints a banner (we log); its port answers only requests with our key
                with contextlib.redirect_stdout(io.StringIO()), proxy_only(self.proxy_key):
                    server = viser.ViserServer(host=self.host, port=self.requested_port, verbose=False)
                server.gui.configure_theme(show_logo=False, show_share_button=False, control_width="small")
                server.gui.main_panel.minimize()
                server.initial_camera.position = (0.3, -0.66, 0.48)
                server.initial_camera.look_at = (-0.06, 0.0, -0.07)
                # no shadow maps: a second render pass per frame, costly where WebGL runs in software
                server.scene.configure_default_lights(enabled=True, cast_shadow=False)
                server.on_client_connect(self._on_connect)
                server.on_client_disconnect(self._on_disconnect)
                self.server = server
                log.info("3D view server (viser) on %s:%d", self.host, server.get_port())
                self._thread = threading.Thread(target=self._animate, name="scene-animation", daemon=True)
                self._thread.start()
            return self.server.get_port()

    @property
    def port(self) -> int | None:
        """viser's port, None before :meth:`start`."""
        return None if self.server is None else self.server.get_port()

    def close(self) -> None:
        """Stop the animation loop and the viser server."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
        if self.server is not None:
            with contextlib.redirect_stdout(io.StringIO()):
                self.server.stop()
            self.server = None

    # -- sessions -----------------------------------------------------------------
    def session(self, tab: str) -> SceneSession:
        """The session of a tab, created with default settings on first use."""
        if not TAB_ID.match(tab or ""):
            raise ParameterError("tab", f"got {tab!r}; allowed: 1 to 64 letters, digits, '-' or '_'",
                                 value=tab, allowed="1 to 64 letters, digits, '-' or '_'")
        with self._lock:
            s = self.sessions.get(tab)
            if s is None:
                self._evict()
                s = self.sessions[tab] = SceneSession(tab)
            return s

    def find(self, tab: str) -> SceneSession | None:
        """The session of a tab, None when it has none."""
        with self._lock:
            return self.sessions.get(tab)

    def _evict(self) -> None:
        """Drop idle sessions, then the longest idle ones while there are too many (ValueError if none is)."""
        now = time.monotonic()
        for tab, s in list(self.sessions.items()):
            if not s.connected and now - s.last_seen > self.idle_seconds:
                del self.sessions[tab]
        while len(self.sessions) >= self.max_sessions:
            idle = [s for s in self.sessions.values() if not s.connected]
            if not idle:
                raise ParameterError("tab", f"too many 3D views open (at most {self.max_sessions})")
            del self.sessions[min(idle, key=lambda s: s.last_seen).tab]

    def _tab_of(self, client) -> str:
        """The tab a viser client belongs to, from the path its websocket was opened on.

        The proxy opens the upstream connection on ``/tab/<id>``; a connection
        without the proxy's key never gets here (:mod:`app.scene.guard`). A
        proxied path without a valid tab id gets a tab of its own.
        """
        path = _handshake_path(self.server, client.client_id).partition("?")[0]
        if path.startswith(UPSTREAM_PREFIX) and TAB_ID.match(path[len(UPSTREAM_PREFIX):]):
            return path[len(UPSTREAM_PREFIX):]
        return f"direct-{client.client_id}"

    def _on_connect(self, client) -> None:
        """viser callback: build the scene of the client's tab for it."""
        tab = self._tab_of(client)
        try:
            session = self.session(tab)
        except ValueError as exc:
            log.warning("3D view for %s refused: %s", tab, exc)
            return
        previous = session.client
        session.attach(client)
        log.debug("3D view %s: client %s connected (replaces %s)", tab, client.client_id,
                  None if previous is None else previous.client_id)

    def _on_disconnect(self, client) -> None:
        """viser callback: detach the client from whichever session holds it."""
        with self._lock:
            sessions = list(self.sessions.values())
        for s in sessions:
            s.detach(client)

    # -- animation -------------------------------------------------------------------
    def _animate(self) -> None:
        """Push a frame to each playing session at its update rate, until :meth:`close`.

        Each tick serves the sessions that are due, the longest-waiting first,
        for at most :data:`BUSY_SHARE` of the tick: when many views animate at
        once and their frames cannot all be made, each view gets the same
        lower rate (none starves), and the rest of every tick is left to the
        API, whose requests share the interpreter with this loop.
        """
        period = 1.0 / self.frame_rate
        next_tick = time.monotonic()
        while not self._stop.is_set():
            start = time.monotonic()
            with self._lock:
                due = [s for s in self.sessions.values() if s.connected and s.clock.playing
                       and start - s.last_push >= 1.0 / (s.update_rate or self.frame_rate) - 0.5 * period]
            due.sort(key=lambda s: s.last_push)
            for s in due:
                if time.monotonic() - start > BUSY_SHARE * period:
                    break  # the others are first in line next tick
                try:
                    s.push()
                except Exception:  # one broken view must not stop the others
                    log.exception("3D view %s: frame failed", s.tab)
            next_tick += period
            delay = next_tick - time.monotonic()
            if delay < -period:  # fell behind (a slow frame): do not try to catch up
                next_tick = time.monotonic()
                delay = 0.0
            self._stop.wait(max(delay, 0.0))
