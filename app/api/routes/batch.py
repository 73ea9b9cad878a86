"""``POST /api/batch``: several model requests in one, as a slider step asks for them.

A step of the explorer needs the answers of two to four model routes for the same setting (the
torques, the time series, the conditioning, ...). Sent one by one, each costs the browser a fetch
(about 2 ms of its main thread) and the server its HTTP handling; here they travel together and
each is answered as its own route answers it: the same validation, limits and errors. The items are
computed concurrently and each is sent, a line of JSON with its index, status and body, as soon as
it is answered.
"""

from __future__ import annotations

import asyncio
import json
import logging
from typing import Any, Literal

from fastapi import APIRouter, Request
from fastapi.responses import StreamingResponse
from pydantic import BaseModel, Field

router = APIRouter(prefix="/batch", tags=["batch"])
log = logging.getLogger(__name__)

#: The routes a batch may ask for: those a slider step draws from (POST, a JSON body, a JSON answer).
BATCHABLE = ("/api/torques", "/api/simulate", "/api/conditioning", "/api/kinematics", "/api/friction",
             "/api/integrals/map", "/api/pattern", "/api/sensitivity")
MAX_ITEMS = 8


class BatchItem(BaseModel):
    path: Literal[BATCHABLE] = Field(description="the route asked, e.g. /api/torques")  # type: ignore[valid-type]
    body: dict[str, Any] = Field(default_factory=dict, description="its request body")


class BatchRequest(BaseModel):
    requests: list[BatchItem] = Field(min_length=1, max_length=MAX_ITEMS)


async def _answer(request: Request, item: BatchItem) -> tuple[int, bytes]:
    """The status and JSON body of ``item`` served by the app's routes, as a request of its own from
    the same client (inside the middleware that has let the batch in: its access and size checks)."""
    body = json.dumps(item.body).encode()
    routed = ("route", "endpoint", "path_params")  # (set anew when the item's route is matched)
    scope = {key: value for key, value in request.scope.items() if key not in routed}
    scope.update(path=item.path, raw_path=item.path.encode(), method="POST", query_string=b"",
                 headers=[(b"content-type", b"application/json"), (b"accept", b"application/json"),
                          (b"content-length", str(len(body)).encode())])
    sent = False

    async def receive():
        nonlocal sent
        if not sent:
            sent = True
            return {"type": "http.request", "body": body, "more_body": False}
        await asyncio.Event().wait()  # no more body; the route never asks for it

    status, is_json, chunks = 500, False, []

    async def send(message):
        nonlocal status, is_json
        if message["type"] == "http.response.start":
            status = message["status"]
            is_json = any(k.lower() == b"content-type" and v.startswith(b"application/json")
                          for k, v in message.get("headers", []))
        elif message["type"] == "http.response.body":
            chunks.append(message.get("body", b""))

    try:
        await request.app.router(scope, receive, send)
    except Exception as exc:  # (a fault of one item's route: that item's 500, the others go on)
        log.exception("batch item %s failed", item.path)
        status, is_json = 500, True
        fault = {"loc": [], "field": "", "msg": f"internal error: {exc}"}
        chunks = [json.dumps({"detail": [fault]}).encode()]
    body = b"".join(chunks)
    if not is_json:  # (every route answers JSON; anything else is carried as an error message)
        item_error = {"loc": ["body"], "field": "", "msg": body.decode(errors="replace")}
        body = json.dumps({"detail": [item_error]}).encode()
    elif b"\n" in body:  # (one line per item)
        body = json.dumps(json.loads(body)).encode()
    return status, body


@router.post("", summary="Several model requests in one", response_class=StreamingResponse,
             responses={200: {"description": "one JSON line per item, as each is answered: "
                              "{index, status, body}", "content": {"application/x-ndjson": {}}}})
async def batch(request: Request, payload: BatchRequest) -> StreamingResponse:
    """Each of ``requests`` answered by its route, concurrently. The answer is a line of JSON per item
    (``{"index": i, "status": ..., "body": ...}``) sent as soon as that item is answered, so that what
    is quick to compute is not held back by what is not."""

    async def indexed(i: int, item: BatchItem) -> tuple[int, int, bytes]:
        return (i, *await _answer(request, item))

    async def lines():
        tasks = [asyncio.ensure_future(indexed(i, item)) for i, item in enumerate(payload.requests)]
        try:
            for next_done in asyncio.as_completed(tasks):
                i, status, body = await next_done
                yield b'{"index":%d,"status":%d,"body":%s}\n' % (i, status, body)
        finally:  # the client went away: the items not answered yet are not waited for
            for task in tasks:
                task.cancel()

    return StreamingResponse(lines(), media_type="application/x-ndjson")
