"""Dependencies injected into handlers: loaded state lives on ``app.state``, not in globals."""

from __future__ import annotations

from fastapi import Request

from app.api.errors import InputError
from app.graph.region import RegionGraph


def get_regions(request: Request) -> dict[str, RegionGraph]:
    """The regions loaded at start-up (``app.state.regions``), by name."""
    return getattr(request.app.state, "regions", {})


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
