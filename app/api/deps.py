"""Dependencies injected into handlers: loaded state lives on ``app.state``, not in globals."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import Depends, Query, Request

from app.api.errors import InputError
from app.graph.region import RegionGraph
from app.routing.planner import RegionRouter


def get_regions(request: Request) -> dict[str, RegionGraph]:
    """The regions loaded at start-up (``app.state.regions``), by name."""
    return getattr(request.app.state, "regions", {})


Regions = Annotated[dict[str, RegionGraph], Depends(get_regions)]
"""Handler parameter type: the loaded regions, injected."""

# Query parameters shared by the endpoints that compute weights (GET /edges, edge energy).
MaxAccelQuery = Annotated[float, Query(ge=0.3, le=6.0, description="peak acceleration, m/s²")]
SignalsQuery = Annotated[Literal["red", "green", "expected"], Query(description="signal case")]
PRedQuery = Annotated[float, Query(ge=0.0, le=1.0, description="probability a signal is red")]


def region_by_name(regions: dict[str, RegionGraph], name: str, *, field: str = "region",
                   location: str = "query") -> RegionGraph:  # fmt: skip
    """The loaded region ``name``, or a 404 naming the field and the loaded regions."""
    region = regions.get(name)
    if region is None:
        known = ", ".join(sorted(regions)) or "none"
        raise InputError(
            field,
            f"unknown region {name!r}; loaded regions: {known}",
            status_code=404,
            location=location,
        )
    return region


def region_router(request: Request, region: RegionGraph) -> RegionRouter:
    """The routing state of ``region`` (turn graph, snapping index, weight cache),
    built on first use and kept on ``app.state.routers``."""
    state = request.app.state
    with state.routers_lock:
        rr = state.routers.get(region.name)
        if rr is None or rr.source is not region:
            rr = RegionRouter(region)
            state.routers[region.name] = rr
    return rr
