"""Dependencies injected into handlers: loaded state lives on ``app.state``, not in globals."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from app.api.errors import InputError
from app.graph.region import RegionGraph


def get_regions(request: Request) -> dict[str, RegionGraph]:
    """The regions loaded at start-up (``app.state.regions``), by name."""
    return getattr(request.app.state, "regions", {})


Regions = Annotated[dict[str, RegionGraph], Depends(get_regions)]
"""Handler parameter type: the loaded regions, injected."""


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


def region_router(request: Request, region: RegionGraph):
    """The routing state of ``region`` (turn graph, snapping index, weight cache),
    built on first use and kept on ``app.state.routers``."""
    from app.routing.planner import RegionRouter

    state = request.app.state
    with state.routers_lock:
        rr = state.routers.get(region.name)
        if rr is None or rr.source is not region:
            rr = RegionRouter(region)
            state.routers[region.name] = rr
    return rr
