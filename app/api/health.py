"""Liveness: ``GET /health``."""

from __future__ import annotations

from fastapi import APIRouter, Request
from pydantic import BaseModel

from app import __version__

router = APIRouter(tags=["service"])


class Health(BaseModel):
    status: str
    version: str
    regions: list[str]


@router.get("/health", response_model=Health)
def health(request: Request) -> Health:
    """Report that the service is up, its version and the regions it was asked to load."""
    settings = request.app.state.settings
    return Health(status="ok", version=__version__, regions=list(settings.regions))
