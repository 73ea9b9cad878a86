"""viser's own port answers the explorer's proxy only.

viser serves its client page and its websocket on a port of its own, bound to
loopback (:data:`app.viser_proxy.VISER_HOST`). Loopback is not a boundary on a
shared machine: any local user, or a page on another origin in a local
browser, could open that port directly and get the scene, or the 818 kB client
page without the explorer's CSP. So every request to viser's port must carry a
key the explorer's proxy knows, a new random one per server start
(:attr:`SceneManager.proxy_key <app.scene.manager.SceneManager.proxy_key>`);
anything else, page or websocket, gets 403 before viser sees it.

viser has no hook for this: it passes its own request handler to
``websockets.asyncio.server.serve`` when it starts. :func:`proxy_only` wraps
that factory while one viser server starts, so that the handler it installs
checks the key first. This module is the one place that knows it.
"""

from __future__ import annotations

import contextlib
import hmac
import http
import threading

#: Header through which the proxy shows viser its key.
PROXY_HEADER = "X-CMP-Scene-Key"

_starting = threading.Lock()  # one viser start at a time patches the factory


def checked(process_request, key: str):
    """A websockets ``process_request`` hook: 403 without ``key``, else what ``process_request`` says."""
    expected = key.encode()

    def hook(connection, request):
        given = request.headers.get(PROXY_HEADER, "").encode()
        if not hmac.compare_digest(given, expected):
            return connection.respond(http.HTTPStatus.FORBIDDEN,
                                      "The 3D view is served through the explorer's own address.\n")
        return None if process_request is None else process_request(connection, request)

    return hook


@contextlib.contextmanager
def proxy_only(key: str):
    """While the block starts a viser server, its port refuses every request without ``key`` (403)."""
    import websockets.asyncio.server as ws_server

    with _starting:
        original = ws_server.serve

        def serve(*args, process_request=None, **kwargs):
            return original(*args, process_request=checked(process_request, key), **kwargs)

        ws_server.serve = serve
        try:
            yield
        finally:
            ws_server.serve = original
