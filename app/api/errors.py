"""Error handling shared by every router: bad input is a 4xx naming the field, never a 500."""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse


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


def _loc(location: str, field: str) -> list[str | int]:
    parts: list[str | int] = [int(p) if p.isdigit() else p for p in field.split(".") if p]
    return [location, *parts]


def install(app: FastAPI) -> None:
    """Register the handlers that turn bad input into a JSON error body.

    Both schema errors and :class:`InputError` come back as
    ``{"detail": [{"loc", "msg", "type"}]}`` (FastAPI's validation shape), so
    clients parse one format. The offending input is not echoed: it may be a
    5000-segment list, or a NaN that JSON cannot carry (echoing it is how a
    validation error becomes a 500).
    """

    @app.exception_handler(InputError)
    async def _input_error(_request: Request, exc: InputError) -> JSONResponse:
        return JSONResponse(
            status_code=exc.status_code,
            content={
                "detail": [
                    {
                        "loc": _loc(exc.location, exc.field),
                        "msg": exc.message,
                        "type": "value_error",
                    }
                ]
            },
        )

    @app.exception_handler(RequestValidationError)
    async def _validation_error(_request: Request, exc: RequestValidationError) -> JSONResponse:
        detail = [
            {"loc": list(e.get("loc", ())), "msg": str(e.get("msg", "")), "type": e.get("type")}
            for e in exc.errors()
        ]
        return JSONResponse(status_code=422, content={"detail": detail})
