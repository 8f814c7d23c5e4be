"""The two ASGI middlewares around the routers: request context, and limits.

:class:`RequestContext` (outermost) gives every request an id (``X-Request-ID``, the
client's if it sent a sane one), echoes it, counts the request in the metrics and writes
the access-log line. :class:`Limits` (inside CORS, so that its refusals carry CORS
headers) bounds what one request may cost:

- a body over ``max_body_bytes`` is a 413, read no further;
- at most ``max_concurrency`` requests compute at once; up to ``max_queue`` more wait for
  a slot (at most ``queue_timeout_s``), the rest get a 503 with ``Retry-After`` at once;
- every request runs under a time budget of ``request_timeout_s`` (:mod:`app.deadline`):
  the router's loops stop when it is spent and the answer is a 504; should a computation
  not reach a check in time, the client still gets its 504 a second later (the work then
  stops at its next check);
- a response over ``max_response_bytes`` is replaced by a 422 (the endpoints that can
  produce large answers refuse them before computing them; this is the backstop).

The operational endpoints (``/health``, ``/ready``, ``/metrics``, the docs) are outside
the concurrency limit and the budget, so probes answer while the server is saturated.
"""

from __future__ import annotations

import asyncio
import collections
import logging
import re
import time
import uuid
from typing import Any

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app import deadline
from app.api import metrics
from app.api.errors import error_body
from app.settings import Settings

access_log = logging.getLogger("ecoroute.access")
_REQUEST_ID = re.compile(r"[A-Za-z0-9._:@/+=-]{1,128}")
UNLIMITED_PATHS = ("/health", "/ready", "/metrics", "/docs", "/openapi.json", "/map")
WATCHDOG_GRACE_S = 1.0


def _json_response_messages(
    status: int, body: dict[str, Any], headers: dict[str, str] | None = None
) -> list[Message]:
    import orjson

    raw = orjson.dumps(body)
    hdrs = [(b"content-type", b"application/json"), (b"content-length", str(len(raw)).encode())]
    hdrs += [(k.lower().encode(), v.encode()) for k, v in (headers or {}).items()]
    return [
        {"type": "http.response.start", "status": status, "headers": hdrs},
        {"type": "http.response.body", "body": raw},
    ]


async def _send_error(send: Send, status: int, loc: list, msg: str, kind: str, headers=None):
    for message in _json_response_messages(status, error_body(loc, msg, kind), headers):
        await send(message)


async def _drain(receive: Receive) -> None:
    """Read the rest of a request body that will not be used (a refused request's)."""
    from fastapi import HTTPException

    try:
        while True:
            message = await receive()
            if message["type"] != "http.request" or not message.get("more_body", False):
                return
    except HTTPException:  # over the body limit: the connection is closed after the answer
        return


class RequestContext:
    """Request id, metrics and the structured access log."""

    def __init__(self, app: ASGIApp, *, log_requests: bool = True) -> None:
        self.app = app
        self.log_requests = log_requests

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        t0 = time.perf_counter()
        raw_id = dict(scope.get("headers") or ()).get(b"x-request-id", b"").decode("latin-1")
        request_id = raw_id if _REQUEST_ID.fullmatch(raw_id) else uuid.uuid4().hex
        scope.setdefault("state", {})["request_id"] = request_id
        status = 0
        sent = 0

        async def send_with_id(message: Message) -> None:
            nonlocal status, sent
            if message["type"] == "http.response.start":
                status = message["status"]
                message["headers"] = [
                    *message.get("headers", []),
                    (b"x-request-id", request_id.encode()),
                ]
            elif message["type"] == "http.response.body":
                sent += len(message.get("body", b""))
            await send(message)

        try:
            await self.app(scope, receive, send_with_id)
        finally:
            duration = time.perf_counter() - t0
            route = scope.get("route")
            template = getattr(route, "path", None) or "unmatched"
            method = scope.get("method", "")
            metrics.REQUESTS.labels(method=method, route=template, status=str(status)).inc()
            metrics.LATENCY.labels(route=template).observe(duration)
            if self.log_requests:
                client = scope.get("client")
                access_log.info(
                    "request",
                    extra={
                        "request_id": request_id,
                        "method": method,
                        "path": scope.get("path", ""),
                        "route": template,
                        "status": status,
                        "duration_ms": round(duration * 1e3, 2),
                        "bytes": sent,
                        "client": client[0] if client else None,
                    },
                )


class Limits:
    """Body size, concurrency, time budget and response size (module docstring)."""

    def __init__(self, app: ASGIApp, *, settings: Settings) -> None:
        self.app = app
        self.s = settings
        self.active = 0
        self._waiters: collections.deque[asyncio.Future] = collections.deque()

    # ----------------------------------------------------------------- slots
    async def _acquire(self, wait_s: float) -> bool:
        if self.active < self.s.max_concurrency and not self._waiters:
            self.active += 1
            return True
        if len(self._waiters) >= self.s.max_queue or wait_s <= 0:
            return False
        fut = asyncio.get_running_loop().create_future()
        self._waiters.append(fut)
        try:
            await asyncio.wait_for(asyncio.shield(fut), timeout=wait_s)
            return True  # the releaser handed its slot over (active unchanged)
        except (TimeoutError, asyncio.CancelledError) as exc:
            if fut.done() and not fut.cancelled():  # handed over just as we gave up
                self._release()
            else:
                fut.cancel()
            if isinstance(exc, asyncio.CancelledError):
                raise
            return False
        finally:
            try:
                self._waiters.remove(fut)
            except ValueError:
                pass

    def _release(self) -> None:
        while self._waiters:
            fut = self._waiters.popleft()
            if not fut.done():
                fut.set_result(None)
                return
        self.active -= 1

    # ----------------------------------------------------------------- request
    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = dict(scope.get("headers") or ())
        limit = self.s.max_body_bytes
        try:
            declared = int(headers.get(b"content-length", b"-1"))
        except ValueError:
            declared = -1
        if declared > limit:
            metrics.REJECTED.labels(reason="body_too_large").inc()
            msg = f"the request body is {declared} bytes, over the limit of {limit} bytes"
            await _send_error(send, 413, ["body"], msg, "body_too_large")
            return
        received = 0

        async def receive_limited() -> Message:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > limit:
                    from fastapi import HTTPException

                    metrics.REJECTED.labels(reason="body_too_large").inc()
                    msg = f"the request body is over the limit of {limit} bytes"
                    raise HTTPException(413, detail=[
                        {"loc": ["body"], "msg": msg, "type": "body_too_large"}])  # fmt: skip
            return message

        path = scope.get("path", "")
        if path == "/" or path.startswith(UNLIMITED_PATHS):
            await self.app(scope, receive_limited, send)
            return

        arrival = time.monotonic()
        budget_s = self.s.request_timeout_s
        if not await self._acquire(min(self.s.queue_timeout_s, budget_s)):
            metrics.REJECTED.labels(reason="saturated").inc()
            await _drain(receive_limited)  # so the connection can carry the client's retry
            msg = (
                f"the server is busy ({self.s.max_concurrency} requests computing, "
                f"{len(self._waiters)} waiting); retry after {self.s.retry_after_s} s"
            )
            await _send_error(send, 503, [], msg, "saturated",
                              {"retry-after": str(self.s.retry_after_s)})  # fmt: skip
            return
        left_s = budget_s - (time.monotonic() - arrival)
        state = {"started": False, "abandoned": False}
        max_out = self.s.max_response_bytes

        async def send_guarded(message: Message) -> None:
            if state["abandoned"]:
                return
            if message["type"] == "http.response.start":
                size = dict(message.get("headers") or ()).get(b"content-length")
                if size is not None and int(size) > max_out:
                    state["abandoned"] = True  # drop the body that follows
                    metrics.REJECTED.labels(reason="response_too_large").inc()
                    msg = (f"the answer would be {int(size)} bytes, over the limit of "
                           f"{max_out} bytes: ask for less (a smaller bbox, fewer samples, "
                           "no profile)")  # fmt: skip
                    state["started"] = True
                    await _send_error(send, 422, [], msg, "response_too_large")
                    return
                state["started"] = True
            await send(message)

        async def run() -> None:
            metrics.IN_PROGRESS.inc()
            try:
                with deadline.budget(left_s, of_s=budget_s):
                    await self.app(scope, receive_limited, send_guarded)
            finally:
                metrics.IN_PROGRESS.dec()
                self._release()

        task = asyncio.ensure_future(run())
        done, _ = await asyncio.wait({task}, timeout=max(left_s, 0.0) + WATCHDOG_GRACE_S)
        if task in done:
            task.result()
            return
        if state["started"]:  # answering already: let it finish
            await task
            return
        state["abandoned"] = True  # the work stops at its next budget check
        task.add_done_callback(lambda t: t.cancelled() or t.exception())  # retrieved, not logged
        metrics.REJECTED.labels(reason="timeout").inc()
        msg = f"the request's time budget of {budget_s:g} s ran out"
        await _send_error(send, 504, [], msg, "timeout")
