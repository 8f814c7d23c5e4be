"""Error handling shared by every router: bad input is a 4xx naming the field, never a 500."""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse


class InputError(ValueError):
    """A request that is well-formed JSON but asks for something impossible.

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


def install(app: FastAPI) -> None:
    """Register the handlers that turn :class:`InputError` into a JSON error body.

    The body has FastAPI's validation shape, ``{"detail": [{"loc", "msg", "type"}]}``,
    so clients parse one format for schema and semantic errors alike.
    """

    @app.exception_handler(InputError)
    async def _input_error(_request: Request, exc: InputError) -> JSONResponse:
        loc = [exc.location, *exc.field.split(".")] if exc.field else [exc.location]
        return JSONResponse(
            status_code=exc.status_code,
            content={"detail": [{"loc": loc, "msg": exc.message, "type": "value_error"}]},
        )
