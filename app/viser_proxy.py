"""The 3D viewer through the explorer's own port: viser's client page, and its websocket relayed to viser.

viser runs its own HTTP and websocket server on a port of its own
(:class:`app.scene.SceneManager`; its real port is always read back with
``server.get_port()``). The page embeds the viewer from the explorer's port:

- ``GET /scene/viewer/{tab}`` serves the client build shipped inside the
  installed viser package (one self-contained ``index.html``; no CDN).
- ``WS /scene/viewer/{tab}`` is where that client connects (viser's client opens
  its websocket on its own page address). Each connection is relayed frame by
  frame to viser on ``/tab/{tab}``, offering the ``viser-v<version>``
  subprotocol the client asked for: viser reads the client's version from it
  and closes with code 1002 on a mismatch, which is relayed back unchanged.
  The path tells :class:`~app.scene.SceneManager` which tab the new viser
  client belongs to. The relay shows viser the manager's key in a header:
  viser's port refuses (403) every page and websocket request without it
  (:mod:`app.scene.guard`), so the proxy's origin, host and CSP checks cannot
  be side-stepped by opening viser's port directly.

viser's client retries a dropped connection only while its page has the
keyboard focus, which an embedded view never has while someone works the
sliders; the page is therefore served with ``document.hasFocus()`` answering
true, so the view reconnects by itself (every second) after a drop.

Where WebGL runs in software, each frame the viewer draws holds the page's own
thread (the page reads the frame back from the GPU process, 35 to 140 ms here);
the page then opens the viewer with ``?maxfps=10&antialias=0``, and the page is
served with ``requestAnimationFrame`` giving at most that many frames a second
and WebGL contexts without multisampling.

A tab has one live viewer: viser's scene of a tab is drawn for one client, so a
second viewer of the same tab (the page opened twice under one tab id) closes
the first with :data:`REPLACED_CODE` and a reason instead of leaving it to
starve. A view closed that way stops reconnecting by itself (``hasFocus`` is
the browser's own again): it takes the tab back once someone clicks into it,
so two windows do not take it from each other every second.
"""

from __future__ import annotations

import asyncio
import contextlib
import gzip
import logging
from pathlib import Path
from typing import Any

import viser
from fastapi import FastAPI, Request, WebSocket
from fastapi import Path as PathParam
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool
from starlette.websockets import WebSocketDisconnect
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidStatus

from .scene import TAB_ID, UPSTREAM_PREFIX, SceneManager
from .scene.guard import PROXY_HEADER

log = logging.getLogger("cmp_explorer.viser_proxy")

#: The client build of the installed viser package.
VISER_CLIENT = Path(viser.__file__).resolve().parent / "client" / "build" / "index.html"
#: Interface of viser's own server.
VISER_HOST = "127.0.0.1"
#: Subprotocol prefix of viser's websocket; the rest is the client's viser version.
SUBPROTOCOL_PREFIX = "viser-v"
#: Close code of a viewer replaced by a newer viewer of the same tab.
REPLACED_CODE = 4000
REPLACED_REASON = "this 3D view was opened again elsewhere; click into it to take it back"
_EMBED_SHIM = (b"<script>/* embedded 3D view: reconnect after a drop without waiting for focus, except "
               b"after being replaced by another viewer of the tab */(function(){"
               b"var own=Document.prototype.hasFocus,replaced=false;"
               b"Document.prototype.hasFocus=function(){return replaced?own.call(this):true;};"
               b"window.WebSocket=new Proxy(window.WebSocket,{construct:function(T,args){"
               b"var ws=Reflect.construct(T,args);ws.addEventListener('close',function(e){"
               b"replaced=e.code===%d;});return ws;}});})();</script>" % REPLACED_CODE
               # ?maxfps=N: animation frames (in which the viewer draws) at most N a second, the
               # other requests for a frame waiting for the next one due; ?antialias=0: WebGL without
               # multisampling. The page asks for both where WebGL runs in software (static/scene.js).
               + b"<script>/* embedded 3D view: frame cap and antialiasing the page asked for */(function(){"
               b"var q=new URLSearchParams(location.search),fps=Number(q.get('maxfps'));"
               b"if(q.get('antialias')==='0'){var gc=HTMLCanvasElement.prototype.getContext;"
               b"HTMLCanvasElement.prototype.getContext=function(kind,attrs){"
               b"if(/^(experimental-)?webgl/.test(kind))attrs=Object.assign({},attrs,{antialias:false});"
               b"return gc.call(this,kind,attrs);};}"
               b"if(!(fps>0&&fps<60))return;var raf=window.requestAnimationFrame.bind(window),"
               b"gap=1000/fps,last=-1e9,queue=new Map(),next=1,asked=false;"
               b"function tick(t){asked=false;if(t-last<gap-4){asked=true;raf(tick);return;}last=t;"
               b"var due=queue;queue=new Map();due.forEach(function(cb){try{cb(t);}catch(err){"
               b"setTimeout(function(){throw err;});}});}"
               b"window.requestAnimationFrame=function(cb){var id=next++;queue.set(id,cb);"
               b"if(!asked){asked=true;raf(tick);}return id;};"
               b"window.cancelAnimationFrame=function(id){queue.delete(id);};})();</script>")


def client_page() -> bytes:
    """viser's client page with the shims (reconnect, frame cap) as the first scripts of its head."""
    html = VISER_CLIENT.read_bytes()
    head = html.find(b"<head>")
    if head < 0:
        raise RuntimeError(f"{VISER_CLIENT}: no <head> in viser's client page")
    cut = head + len(b"<head>")
    return html[:cut] + _EMBED_SHIM + html[cut:]


class ViserProxy:
    """Serves the viewer page and relays viewer websockets to the viser server of ``manager``."""

    def __init__(self, manager: SceneManager):
        self.manager = manager
        self._page: bytes | None = None
        self._page_gz: bytes | None = None
        self.connections: dict[str, dict[WebSocket, Any]] = {}  # tab -> {viewer socket: viser socket}
        self.relayed: dict[str, int] = {}  # frames relayed to the viewers of each tab

    # -- the page ------------------------------------------------------------
    def page(self, request: Request, tab: str = PathParam(pattern=TAB_ID.pattern)) -> Response:
        """viser's client page for the embedded 3D view of one tab."""
        if self._page is None:
            self._page = client_page()
            self._page_gz = gzip.compress(self._page, compresslevel=6)
        headers = {"Cache-Control": "no-cache", "Vary": "Accept-Encoding"}
        if "gzip" in request.headers.get("accept-encoding", ""):
            headers["Content-Encoding"] = "gzip"
            return Response(self._page_gz, media_type="text/html; charset=utf-8", headers=headers)
        return Response(self._page, media_type="text/html; charset=utf-8", headers=headers)

    # -- the websocket ----------------------------------------------------------
    async def relay(self, websocket: WebSocket, tab: str) -> None:
        """Relay one viewer websocket to viser, both ways, until either side closes."""
        if not TAB_ID.match(tab):
            await websocket.close(code=1008, reason="bad tab id")
            return
        offered = [p for p in websocket.scope.get("subprotocols", []) if p.startswith(SUBPROTOCOL_PREFIX)]
        port = await run_in_threadpool(self.manager.start)
        try:
            upstream = await connect(f"ws://127.0.0.1:{port}{UPSTREAM_PREFIX}{tab}",
                                     subprotocols=offered or None, max_size=None, compression=None,
                                     open_timeout=10, ping_interval=None,
                                     additional_headers={PROXY_HEADER: self.manager.proxy_key})
        except (TimeoutError, OSError, InvalidHandshake, InvalidStatus) as exc:
            log.warning("3D view %s: viser is not reachable on port %s: %s", tab, port, exc)
            await websocket.close(code=1011, reason="3D view server unavailable")
            return
        await websocket.accept(subprotocol=upstream.subprotocol)
        older = list(self.connections.get(tab, {}).items())
        self.connections.setdefault(tab, {})[websocket] = upstream
        for ws, old_upstream in older:  # viser draws the tab for its newest client only
            with contextlib.suppress(Exception):
                await ws.close(code=REPLACED_CODE, reason=REPLACED_REASON)
            with contextlib.suppress(Exception):
                await old_upstream.close()
        to_browser = asyncio.create_task(self._downstream(upstream, websocket, tab))
        to_viser = asyncio.create_task(self._upstream(websocket, upstream))
        try:
            await asyncio.wait({to_browser, to_viser}, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for task in (to_browser, to_viser):
                task.cancel()
            await asyncio.gather(to_browser, to_viser, return_exceptions=True)
            self.connections.get(tab, {}).pop(websocket, None)
            code, reason = upstream.close_code or 1000, upstream.close_reason or ""
            with contextlib.suppress(Exception):
                await upstream.close()
            with contextlib.suppress(Exception):  # already closed when the browser left
                await websocket.close(code=code if code != 1006 else 1011, reason=reason)

    async def _downstream(self, upstream, websocket: WebSocket, tab: str) -> None:
        with contextlib.suppress(ConnectionClosed, WebSocketDisconnect, RuntimeError):
            async for message in upstream:
                if isinstance(message, bytes):
                    await websocket.send_bytes(message)
                else:
                    await websocket.send_text(message)
                self.relayed[tab] = self.relayed.get(tab, 0) + 1

    @staticmethod
    async def _upstream(websocket: WebSocket, upstream) -> None:
        with contextlib.suppress(ConnectionClosed, WebSocketDisconnect, RuntimeError):
            while True:
                message = await websocket.receive()
                if message["type"] == "websocket.disconnect":
                    return
                data = message.get("bytes")
                await upstream.send(data if data is not None else message.get("text", ""))

    async def drop(self, tab: str) -> int:
        """Close the viewer websockets of a tab (the view reconnects by itself); returns how many."""
        pairs = list(self.connections.get(tab, {}).items())
        for ws, upstream in pairs:
            with contextlib.suppress(Exception):
                await ws.close(code=1012, reason="3D view connection reset")
            with contextlib.suppress(Exception):  # viser lets the client go at once
                await upstream.close()
        return len(pairs)


def install(app: FastAPI, manager: SceneManager | None = None) -> ViserProxy:
    """Add the viewer page and websocket to ``app``; the scene manager is ``app.state.scene``."""
    # viser listens on the loopback interface whatever the explorer is bound to: only this proxy, which
    # checks the token, Host and Origin, reaches it
    proxy = ViserProxy(manager or SceneManager(host=VISER_HOST))
    app.state.scene = proxy.manager
    app.state.viser_proxy = proxy
    app.add_api_route("/scene/viewer/{tab}", proxy.page, methods=["GET"], include_in_schema=False)
    app.add_api_websocket_route("/scene/viewer/{tab}", proxy.relay)
    return proxy
