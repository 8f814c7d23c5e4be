"""Every error in one shape: ``{"detail": [{"loc", "msg", "type"}]}``, never a 500 for input.

FastAPI's validation errors already have this shape; the handlers here give it to
everything else as well (unknown paths and methods, unparseable bodies, the limits of
:mod:`app.api.limits`, a spent time budget, and, should one happen, an internal error),
so a client parses one format whatever the status.
"""

from __future__ import annotations

import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field
from starlette.exceptions import HTTPException as StarletteHTTPException

from app.deadline import DeadlineExceeded
from app.routing.router import InsufficientMemoryError

log = logging.getLogger("ecoroute.errors")


class InputError(ValueError):
    """A request that is well-formed but asks for something impossible or unknown.

    Parameters
    ----------
    field
        Dotted path of the offending field (``"duration_s"``, ``"segments.3.length_m"``).
    message
        What is wrong, with the value.
    status_code
        HTTP status (422 by default; 404 for unknown resources).
    location
        Where the field is: ``"body"``, ``"query"`` or ``"path"``.
    """

    def __init__(
        self, field: str, message: str, *, status_code: int = 422, location: str = "body"
    ) -> None:
        super().__init__(message)
        self.field = field
        self.message = message
        self.status_code = status_code
        self.location = location


class ErrorItem(BaseModel):
    loc: list[str | int] = Field(description="where: body/query/path/header, then the field")
    msg: str = Field(description="what is wrong")
    type: str = Field(description="machine-readable kind (pydantic's, or value_error, ...)")


class ErrorResponse(BaseModel):
    """The body of every 4xx and 5xx answer."""

    detail: list[ErrorItem]


def error_body(loc: list[str | int], msg: str, kind: str) -> dict[str, Any]:
    return {"detail": [{"loc": loc, "msg": msg, "type": kind}]}


def error_response(
    status: int, loc: list[str | int], msg: str, kind: str, headers: dict | None = None
) -> JSONResponse:
    return JSONResponse(status_code=status, content=error_body(loc, msg, kind), headers=headers)


def responses(*codes: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` entries for an endpoint's error statuses."""
    text = {
        400: "body is not parseable JSON",
        404: "unknown region, point off the network, unknown node or edge",
        413: "request body over the size limit",
        415: "the body is not JSON (send content-type: application/json)",
        422: "invalid input (the field is named in loc)",
        503: "server saturated (see Retry-After) or not ready",
        504: "the request's time budget ran out",
    }
    return {c: {"model": ErrorResponse, "description": text.get(c, "error")} for c in codes}


COMMON_ERRORS = responses(413, 422, 503, 504)
"""Statuses every computing endpoint can answer (limits and budget)."""
BODY_ERRORS = responses(400, 413, 415, 422, 503, 504)
"""The same for an endpoint with a JSON body (400: not parseable)."""


def _loc(location: str, field: str) -> list[str | int]:
    parts: list[str | int] = [int(p) if p.isdigit() else p for p in field.split(".") if p]
    return [location, *parts]


def install(app: FastAPI) -> None:
    """Register the handlers that turn every error into the one JSON shape.

    The offending input is not echoed: it may be a 5000-segment list, or a NaN that
    JSON cannot carry (echoing it is how a validation error becomes a 500).
    """

    @app.exception_handler(InputError)
    async def _input_error(_request: Request, exc: InputError) -> JSONResponse:
        return error_response(
            exc.status_code, _loc(exc.location, exc.field), exc.message, "value_error"
        )

    @app.exception_handler(RequestValidationError)
    async def _validation_error(_request: Request, exc: RequestValidationError) -> JSONResponse:
        detail = []
        for e in exc.errors():
            msg = str(e.get("msg", ""))
            ctx = e.get("ctx") or {}
            if e.get("type") == "json_invalid" and ctx.get("error"):
                msg = f"{msg}: {ctx['error']}"
            detail.append({"loc": list(e.get("loc", ())), "msg": msg, "type": e.get("type")})
        return JSONResponse(status_code=422, content={"detail": detail})

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(_request: Request, exc: StarletteHTTPException) -> JSONResponse:
        if isinstance(exc.detail, list):  # already in shape
            return JSONResponse({"detail": exc.detail}, exc.status_code, headers=exc.headers)
        msg = str(exc.detail)
        loc: list[str | int] = []
        kind = "http_error"
        if exc.status_code == 400:
            loc, kind = ["body"], "json_invalid"
            if isinstance(exc.__cause__, RecursionError):
                msg = "the JSON body is nested too deeply to parse"
            elif isinstance(exc.__cause__, UnicodeDecodeError):
                msg = "the body is not valid UTF-8 JSON"
        elif exc.status_code == 404:
            loc = ["path"]
        elif exc.status_code == 405:
            loc = ["method"]
        return error_response(exc.status_code, loc, msg, kind, headers=exc.headers)

    @app.exception_handler(InsufficientMemoryError)
    async def _no_memory(_request: Request, exc: InsufficientMemoryError) -> JSONResponse:
        log.warning(
            "weight set refused for memory",
            extra={
                "region": exc.region,
                "needed_bytes": exc.needed_bytes,
                "available_bytes": exc.available_bytes,
            },
        )
        return error_response(503, ["region"], str(exc), "insufficient_memory")

    @app.exception_handler(DeadlineExceeded)
    async def _deadline(_request: Request, exc: DeadlineExceeded) -> JSONResponse:
        return error_response(504, [], str(exc), "timeout")

    @app.exception_handler(Exception)
    async def _internal(request: Request, exc: Exception) -> JSONResponse:
        log.error(
            "internal error on %s %s", request.method, request.url.path, exc_info=exc,
            extra={"request_id": getattr(request.state, "request_id", None)},
        )  # fmt: skip
        return error_response(500, [], f"internal error ({type(exc).__name__})", "internal")
