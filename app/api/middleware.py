"""The ASGI middlewares around the routers: request context, compression, and limits.

:class:`RequestContext` (outermost) gives every request an id (``X-Request-ID``, the
client's if it sent a sane one), echoes it, counts the request in the metrics, sends the
request's timed phases back in ``Server-Timing`` (:mod:`app.timing`) and writes the
access-log line. :class:`Gzip` compresses an answer of at least ``minimum_size`` bytes
for a client that accepts gzip. :class:`Limits` (inside CORS, so that its refusals carry CORS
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
import zlib
from typing import Any

from starlette.datastructures import Headers, MutableHeaders
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app import deadline, timing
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


_BODY_METHODS = ("POST", "PUT", "PATCH")


def _is_json(content_type: bytes) -> bool:
    """``application/json`` or a ``+json`` type, parameters (charset) aside."""
    kind = content_type.split(b";")[0].strip().lower()
    return kind == b"application/json" or kind.endswith(b"+json")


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
        spans = timing.Spans()
        spans.t0 = t0

        async def send_with_id(message: Message) -> None:
            nonlocal status, sent
            if message["type"] == "http.response.start":
                status = message["status"]
                # The answer's phases, and all the application's time up to its headers
                # (with Gzip holding the headers until the body is compressed: nearly all).
                spans["app"] = time.perf_counter() - t0
                message["headers"] = [
                    *message.get("headers", []),
                    (b"x-request-id", request_id.encode()),
                    (b"server-timing", timing.server_timing(spans).encode()),
                ]
                del spans["app"]
            elif message["type"] == "http.response.body":
                sent += len(message.get("body", b""))
            await send(message)

        try:
            with timing.record(spans):
                await self.app(scope, receive, send_with_id)
        except Exception:
            # Raised past this middleware: the server's error handler outside it answers
            # 500, which this one never sees being sent; log and count what the client gets.
            if status == 0:
                status = 500
            raise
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
                        "timings_ms": {k: round(1e3 * v, 2) for k, v in spans.items()},
                    },
                )


GZIP_TYPES = ("application/json", "text/", "application/javascript", "image/svg+xml",
              "application/geo+json")  # fmt: skip
"""Content types worth compressing (prefixes)."""


class Gzip:
    """Gzip the answer when the request's ``Accept-Encoding`` allows it.

    An answer in one body (every JSON answer) is compressed whole when it has at least
    ``minimum_size`` bytes, its ``Content-Length`` set to the compressed size and the
    compression timed into the request's ``gzip`` span; a streamed one (static files) is
    compressed as it goes. Already encoded answers and types in no :data:`GZIP_TYPES`
    pass unchanged. ``level``: zlib's 1-9 (docs/latency_breakdown.md: its cost), and
    ``large_level`` for a body of at least ``large_size`` bytes (a k = 3 answer across a
    10^6-edge region is ~230 kB; level 1 takes less than half of level 5's time for ~10 %
    more bytes: docs/latency_breakdown.md).
    """

    def __init__(self, app: ASGIApp, *, minimum_size: int = 1024, level: int = 5,
                 large_size: int = 64 << 10, large_level: int = 1) -> None:  # fmt: skip
        self.app = app
        self.minimum_size = minimum_size
        self.level = level
        self.large_size = large_size
        self.large_level = large_level

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or not _accepts_gzip(Headers(scope=scope)):
            await self.app(scope, receive, send)
            return
        start: Message | None = None
        stream = None  # a zlib compressor, for a streamed answer

        async def send_gzip(message: Message) -> None:
            nonlocal start, stream
            if message["type"] == "http.response.start":
                start = message  # held until the first body says how large the answer is
                return
            if message["type"] != "http.response.body" or (start is None and stream is None):
                await send(message)
                return
            body = message.get("body", b"")
            more = message.get("more_body", False)
            if start is not None:
                headers = MutableHeaders(raw=start["headers"])
                ctype = headers.get("content-type", "")
                eligible = "content-encoding" not in headers and ctype.startswith(GZIP_TYPES)
                first, start = start, None
                if not more:  # the whole answer in one body
                    if eligible and len(body) >= self.minimum_size:
                        t0 = time.perf_counter()
                        level = self.level if len(body) < self.large_size else self.large_level
                        c = zlib.compressobj(level, zlib.DEFLATED, 31)  # 31: gzip
                        body = c.compress(body) + c.flush()
                        timing.add("gzip", time.perf_counter() - t0)
                        _gzip_headers(headers, len(body))
                    await send(first)
                    await send({"type": "http.response.body", "body": body})
                    return
                if eligible:
                    stream = zlib.compressobj(self.level, zlib.DEFLATED, 31)
                    _gzip_headers(headers, None)
                await send(first)
            if stream is not None:
                body = stream.compress(body) + (b"" if more else stream.flush())
            await send({"type": "http.response.body", "body": body, "more_body": more})

        await self.app(scope, receive, send_gzip)


def _accepts_gzip(headers: Headers) -> bool:
    """Whether ``Accept-Encoding`` lists gzip with a non-zero quality."""
    for part in headers.get("accept-encoding", "").lower().split(","):
        name, _, params = part.strip().partition(";")
        if name.strip() == "gzip":
            q = params.strip()
            return not (q.startswith("q=") and q[2:].strip() in ("0", "0.0", "0.00", "0.000"))
    return False


def _gzip_headers(headers: MutableHeaders, length: int | None) -> None:
    headers["content-encoding"] = "gzip"
    headers.add_vary_header("Accept-Encoding")
    if length is None:
        del headers["content-length"]
    else:
        headers["content-length"] = str(length)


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
        content_type = headers.get(b"content-type")
        if (
            scope.get("method") in _BODY_METHODS
            and content_type is not None
            and not _is_json(content_type)
        ):
            await _drain(receive)
            shown = content_type.decode("latin-1").split(";")[0].strip()
            msg = (f"the request body must be JSON (content-type: application/json), "
                   f"not {shown!r}")  # fmt: skip
            await _send_error(send, 415, ["header", "content-type"], msg, "unsupported_media_type")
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
