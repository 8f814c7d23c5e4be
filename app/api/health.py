"""Operations: ``GET /health`` (liveness), ``GET /ready`` (readiness), ``GET /metrics``."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse, Response
from pydantic import BaseModel, Field

from app import __version__
from app.api import metrics
from app.api.errors import responses
from app.api.loading import check_all

router = APIRouter(tags=["service"])


class Health(BaseModel):
    status: str
    version: str
    regions: list[str] = Field(description="regions the service was asked to load")
    loaded: list[str] = Field(default_factory=list, description="regions being served")
    refused: dict[str, str] = Field(
        default_factory=dict, description="regions not served, with the reason"
    )


class RegionReadiness(BaseModel):
    loaded: bool
    warm: bool = Field(description="its default weight set is computed")


class Ready(BaseModel):
    ready: bool
    regions: dict[str, RegionReadiness]


@router.get("/health", response_model=Health)
def health(request: Request) -> Health:
    """Report that the service is up, its version and the regions it was asked to load."""
    state = request.app.state
    return Health(
        status="ok",
        version=__version__,
        regions=list(state.settings.regions),
        loaded=sorted(getattr(state, "regions", {})),
        refused=dict(getattr(state, "refused", {})),
    )


@router.get("/ready", response_model=Ready, responses=responses(503))
def ready(request: Request) -> Response:
    """200 once every configured region is loaded and its default weight set is warm;
    a 503 naming each region that is not (refused, or still warming) otherwise."""
    state = request.app.state
    settings = state.settings
    check_all(request.app)
    loaded = getattr(state, "regions", {})
    refused = getattr(state, "refused", {})
    warm = getattr(state, "warm", {})
    need_warm = getattr(settings, "warm", False)
    names = sorted(set(settings.regions) | set(loaded) | set(refused))
    problems = []
    out = {}
    for name in names:
        is_warm = bool(warm.get(name)) or not need_warm
        out[name] = RegionReadiness(loaded=name in loaded, warm=name in loaded and is_warm)
        if name in refused:
            problems.append((name, f"refused: {refused[name]}"))
        elif name not in loaded:
            problems.append((name, "not loaded"))
        elif name in getattr(state, "warm_errors", {}):
            problems.append((name, f"warming failed: {state.warm_errors[name]}"))
        elif not is_warm:
            problems.append((name, "weights still warming"))
    if problems:
        detail = [{"loc": ["regions", n], "msg": m, "type": "not_ready"} for n, m in problems]
        return JSONResponse({"detail": detail}, status_code=503)
    return JSONResponse(Ready(ready=True, regions=out).model_dump())


@router.get(
    "/metrics",
    response_class=Response,
    responses={200: {"content": {"text/plain": {}}, "description": "Prometheus text format"}},
)
def get_metrics() -> Response:
    """Requests, latency histograms, weight-set cache hits and builds, rejections
    (Prometheus text exposition format)."""
    body, content_type = metrics.render()
    return Response(body, media_type=content_type)
