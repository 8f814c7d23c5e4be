"""``GET /regions`` (what is loaded) and ``GET /edges`` (the graph as GeoJSON).

The regions are loaded at start-up by :mod:`app.api.loading`.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

import numpy as np
import orjson
from fastapi import APIRouter, Query, Request
from fastapi.responses import Response
from pydantic import BaseModel, ConfigDict, Field

from app.api.deps import (
    MaxAccelQuery,
    PRedQuery,
    Regions,
    SignalsQuery,
    region_by_name,
    region_router,
)
from app.api.energy import vehicle_or_422
from app.api.errors import COMMON_ERRORS, InputError, responses
from app.graph.build import STOP_NAMES, STRUCTURE_NAMES
from app.graph.region import RegionGraph
from app.routing.router import J_PER_KWH, RouteOptions
from app.synthesis.driver import MaxAccel

MAX_EDGE_FEATURES = 5000
"""Most features one ``GET /edges`` returns; a larger bbox is a 422 stating this cap
(``app.state.max_edge_features`` overrides it)."""


router = APIRouter(tags=["regions"])


class RegionSummary(BaseModel):
    model_config = ConfigDict(extra="allow")

    name: str
    nodes: int
    edges: int
    bbox: list[float] = Field(description="min_lon, min_lat, max_lon, max_lat, degrees")
    has_elevation: bool
    stops: dict[str, int]
    grade: dict[str, float]
    speed_limit_source: dict[str, int]
    speed_source: dict[str, int] = Field(
        description="road edges per speed-limit source (tag, country rule, region mean, table)"
    )
    elevation: dict[str, Any] = Field(
        description="elevation coverage: nodes by height source, the share with a measured "
        "height (coverage), the DEM files, voids filled and left"
    )
    warnings: list[str] = Field(description="what the build found wrong with the input")


class EdgeProperties(BaseModel):
    model_config = ConfigDict(extra="allow")

    u: int
    v: int
    key: int
    length_m: float
    speed_kph: float
    speed_tagged: bool
    speed_source: str | None = Field(default=None, description="where speed_kph comes from")
    grade: float
    rise_m: float
    fall_m: float
    structure: str | None = Field(description="bridge, tunnel or null")
    highway: str
    end_stop: str | None
    energy_kwh: float | None = Field(default=None, description="with vehicle")
    time_s: float | None = Field(default=None, description="with vehicle")
    cruise_speed_kph: float | None = Field(default=None, description="with vehicle")


class EdgeGeometry(BaseModel):
    type: Literal["LineString"]
    coordinates: list[list[float]]


class EdgeFeature(BaseModel):
    type: Literal["Feature"]
    geometry: EdgeGeometry
    properties: EdgeProperties


class EdgeCollection(BaseModel):
    type: Literal["FeatureCollection"]
    features: list[EdgeFeature]


@router.get(
    "/regions",
    summary="Loaded regions with counts, bbox, stops, grades, speed sources, elevation coverage",
    response_model=list[RegionSummary],
)
def list_regions(regions: Regions) -> list[dict[str, Any]]:
    return [regions[name].summary() for name in sorted(regions)]


def parse_bbox(raw: str) -> tuple[float, float, float, float]:
    """``min_lon,min_lat,max_lon,max_lat`` in degrees, or an InputError on ``bbox``."""
    parts = raw.split(",")
    if len(parts) != 4:
        msg = f"bbox must be min_lon,min_lat,max_lon,max_lat (4 numbers), got {raw!r}"
        raise InputError("bbox", msg, location="query")
    try:
        w, s, e, n = (float(p) for p in parts)
    except ValueError:
        msg = f"bbox values must be numbers, got {raw!r}"
        raise InputError("bbox", msg, location="query") from None
    if not all(math.isfinite(x) for x in (w, s, e, n)):
        raise InputError("bbox", f"bbox values must be finite, got {raw!r}", location="query")
    if not (-180 <= w <= 180 and -180 <= e <= 180 and -90 <= s <= 90 and -90 <= n <= 90):
        msg = f"bbox is outside lon [-180, 180] / lat [-90, 90]: {raw!r}"
        raise InputError("bbox", msg, location="query")
    if w > e or s > n:
        msg = f"bbox needs min_lon <= max_lon and min_lat <= max_lat, got {raw!r}"
        raise InputError("bbox", msg, location="query")
    return w, s, e, n


@router.get(
    "/edges",
    summary="Graph edges inside a bbox as a GeoJSON FeatureCollection",
    response_model=EdgeCollection,
    responses={**responses(404), **COMMON_ERRORS},
)
def list_edges(
    request: Request,
    regions: Regions,
    region: Annotated[str, Query(description="region name, as listed by GET /regions")],
    bbox: Annotated[str, Query(description="min_lon,min_lat,max_lon,max_lat (degrees)")],
    vehicle: Annotated[
        str | None, Query(description="adds energy_kwh and time_s per edge for this vehicle")
    ] = None,
    max_accel: MaxAccelQuery = MaxAccel.DEFAULT_MPS2,
    signals: SignalsQuery = "expected",
    p_red: PRedQuery = 0.5,
) -> Any:
    graph = region_by_name(regions, region)
    box = parse_bbox(bbox)
    idx = graph.edges_in_bbox(box)
    cap = int(getattr(request.app.state, "max_edge_features", MAX_EDGE_FEATURES))
    if idx.size > cap:
        msg = (
            f"bbox selects {idx.size} edges, more than the cap of {cap} "
            "features per request; ask for a smaller bbox"
        )
        raise InputError("bbox", msg, location="query")
    features = _features(graph, idx)
    if vehicle is not None:
        veh = vehicle_or_422(vehicle, location="query")
        options = RouteOptions(max_accel_mps2=max_accel, signals=signals, p_red=p_red)
        w = region_router(request, graph).weights(veh, options).weights
        for f, e in zip(features, idx.tolist(), strict=True):
            f["properties"]["energy_kwh"] = float(w.edge_energy_j[e] / J_PER_KWH)
            f["properties"]["time_s"] = float(w.edge_time_s[e])
            f["properties"]["cruise_speed_kph"] = float(w.cruise_speed_mps[e] * 3.6)
    # orjson on the worker thread: 5000 features through FastAPI's encoder take ~10x longer.
    return Response(orjson.dumps({"type": "FeatureCollection", "features": features}),
                    media_type="application/json")  # fmt: skip


def _features(g: RegionGraph, idx: np.ndarray) -> list[dict[str, Any]]:
    a = g.arrays
    hw = g.highway_names
    speed_names = g.meta.get("speed_source_names", [])
    ids = a["node_osmid"]
    ptr, lon, lat = a["geom_ptr"], a["geom_lon"], a["geom_lat"]
    out = []
    for e in idx.tolist():
        lo, hi = int(ptr[e]), int(ptr[e + 1])
        stop = int(a["edge_end_stop"][e])
        out.append(
            {
                "type": "Feature",
                "geometry": {
                    "type": "LineString",
                    "coordinates": np.column_stack([lon[lo:hi], lat[lo:hi]]).tolist(),
                },
                "properties": {
                    "u": int(ids[a["edge_u"][e]]),
                    "v": int(ids[a["edge_v"][e]]),
                    "key": int(a["edge_key"][e]),
                    "length_m": float(a["edge_length_m"][e]),
                    "speed_kph": float(a["edge_speed_kph"][e]),
                    "speed_tagged": bool(a["edge_speed_tagged"][e]),
                    "speed_source": speed_names[int(a["edge_speed_source"][e])],
                    "grade": float(a["edge_grade"][e]),
                    "rise_m": float(a["edge_rise_m"][e]),
                    "fall_m": float(a["edge_fall_m"][e]),
                    "structure": STRUCTURE_NAMES[int(a["edge_structure"][e])],
                    "highway": hw[int(a["edge_highway"][e])],
                    "end_stop": None if stop == 0 else STOP_NAMES[stop],
                },
            }
        )
    return out
