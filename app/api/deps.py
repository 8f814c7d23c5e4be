"""Dependencies injected into handlers: loaded state lives on ``app.state``, not in globals."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import Depends, Query, Request
from pydantic import AfterValidator, Field

from app.api.errors import InputError
from app.api.loading import check_all, router_of
from app.graph.region import RegionGraph
from app.routing.router import RegionRouter
from app.synthesis.driver import MaxAccel

INT64_MIN, INT64_MAX = -(2**63), 2**63 - 1
OsmId = Annotated[int, Field(ge=INT64_MIN, le=INT64_MAX)]
"""An OSM id: any 64-bit integer (larger ones are a 422, not an overflow)."""


class ServedRegions(dict[str, RegionGraph]):
    """The regions being served, by name, and the refused ones' reasons (``refused``)."""

    refused: dict[str, str]


async def get_regions(request: Request) -> dict[str, RegionGraph]:
    """The regions being served (``app.state.regions``), each checked intact first.

    On the event loop (async): the check costs nothing while the caches' watch saw no
    change, and a synchronous dependency would hop to a worker thread and back for it
    before the handler's own hop (docs/latency_breakdown.md)."""
    app = request.app
    check_all(app)
    served = ServedRegions(getattr(app.state, "regions", {}))
    served.refused = dict(getattr(app.state, "refused", {}))
    return served


Regions = Annotated[dict[str, RegionGraph], Depends(get_regions)]
"""Handler parameter type: the loaded regions, injected."""

# The driver option, in a body and in a query: a number in m/s² whose default, bounds and
# description are MaxAccel's (app/synthesis/driver.py); validated into a MaxAccel.
_MAX_ACCEL_RANGE = {"ge": MaxAccel.MIN_MPS2, "le": MaxAccel.MAX_MPS2, "allow_inf_nan": False,
                    "description": MaxAccel.DESCRIPTION}  # fmt: skip
MaxAccelBody = Annotated[
    float, Field(validate_default=True, **_MAX_ACCEL_RANGE), AfterValidator(MaxAccel)
]
"""A request body's ``max_accel`` (its default: ``MaxAccel.DEFAULT_MPS2``)."""
MaxAccelQuery = Annotated[float, Query(**_MAX_ACCEL_RANGE), AfterValidator(MaxAccel)]
"""A query's ``max_accel`` (its default: ``MaxAccel.DEFAULT_MPS2``)."""
# Query parameters shared by the endpoints that compute weights (GET /edges, edge energy).
SignalsQuery = Annotated[Literal["red", "green", "expected"], Query(description="signal case")]
PRedQuery = Annotated[
    float, Query(ge=0.0, le=1.0, allow_inf_nan=False, description="probability a signal is red")
]


def region_by_name(regions: dict[str, RegionGraph], name: str, *, field: str = "region",
                   location: str = "query") -> RegionGraph:  # fmt: skip
    """The loaded region ``name``, or a 404 naming the field and the loaded regions (a 503
    with the reason when the region was refused)."""
    region = regions.get(name)
    refused = getattr(regions, "refused", {})
    if region is None:
        if name in refused:
            msg = f"region {name!r} is not served: {refused[name]}"
            raise InputError(field, msg, status_code=503, location=location)
        known = ", ".join(sorted(regions)) or "none"
        raise InputError(
            field,
            f"unknown region {name!r}; loaded regions: {known}",
            status_code=404,
            location=location,
        )
    return region


def region_router(request: Request, region: RegionGraph) -> RegionRouter:
    """:func:`router_of` for a request's app."""
    return router_of(request.app, region)
