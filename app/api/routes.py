"""Eco routing over HTTP: ``POST /route``, ``POST /route/evaluate``, ``GET /edges/{u}/{v}/energy``.

Schemas and translation only: the search, synthesis and energy are in
:mod:`app.routing.planner`.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

import numpy as np
import orjson
from fastapi import APIRouter, Path, Query, Request
from fastapi.responses import JSONResponse, Response
from pydantic import BaseModel, Field

from app.api.deps import (
    MaxAccelQuery,
    PRedQuery,
    Regions,
    SignalsQuery,
    region_by_name,
    region_router,
)
from app.api.energy import vehicle_or_422
from app.api.errors import InputError
from app.api.synthesize import Samples
from app.graph.build import STOP_NAMES
from app.graph.region import RegionGraph
from app.routing.planner import (
    J_PER_KWH,
    EvaluatedRoute,
    OffsetError,
    RegionRouter,
    RouteNotFoundError,
    RouteOptions,
    select_routes,
)
from app.routing.snap import MAX_SNAP_M, Snap, SnapError

router = APIRouter(tags=["routing"])
MAX_EVALUATE_NODES = 20_000


class LatLon(BaseModel):
    lat: float = Field(ge=-90, le=90, description="latitude, degrees")
    lon: float = Field(ge=-180, le=180, description="longitude, degrees")


class Options(BaseModel):
    vehicle: str = Field(default="leaf-2013", description="catalogue vehicle (GET /vehicles)")
    max_accel: float = Field(
        default=2.5, ge=0.3, le=6.0, description="driver's peak acceleration, m/s²"
    )
    signals: Literal["red", "green", "expected"] = Field(
        default="expected",
        description="every signal red (25 s stop), all green, or the p_red-weighted expectation",
    )
    p_red: float = Field(default=0.5, ge=0.0, le=1.0, description="probability a signal is red")
    profile: bool = Field(default=False, description="add each route's speed profile samples")
    region: str | None = Field(default=None, description="region (default: found from the points)")


class RouteRequest(Options):
    origin: LatLon
    destination: LatLon
    k: int = Field(default=3, ge=1, le=10, description="most routes returned")
    max_snap_m: float = Field(
        default=MAX_SNAP_M, gt=0, le=5000, description="snapping limit to the nearest road, m"
    )


class EvaluateRequest(Options):
    nodes: list[int] | None = Field(
        default=None,
        min_length=2,
        max_length=MAX_EVALUATE_NODES,
        description="OSM node ids of the path (of parallel edges, the shortest)",
    )
    edges: list[tuple[int, int, int]] | None = Field(
        default=None,
        min_length=1,
        max_length=MAX_EVALUATE_NODES,
        description="the path's edges as [u, v, key] (a route's `edges`): exact",
    )
    start_offset_m: float = Field(
        default=0.0,
        allow_inf_nan=False,
        description="where on the first edge the path starts, m from its start",
    )
    end_offset_m: float | None = Field(
        default=None,
        allow_inf_nan=False,
        description="where on the last edge it ends, m from its start (default: its end)",
    )


def _options(req: Options, k: int = 1) -> RouteOptions:
    return RouteOptions(max_accel_mps2=req.max_accel, signals=req.signals, p_red=req.p_red, k=k)


def _route_json(rr: RegionRouter, ev: EvaluatedRoute, rank: int, with_profile: bool) -> dict:
    out: dict[str, Any] = {
        "rank": rank,
        "energy_kwh": ev.energy_j / J_PER_KWH,
        "energy_full_kwh": ev.energy_full_j / J_PER_KWH,
        "tractive_kwh": ev.tractive_j / J_PER_KWH,
        "ttt_s": ev.ttt_s,
        "distance_m": ev.distance_m,
        "stops": ev.stops,
        "eco": ev.flags.get("eco", False),
        "fastest": ev.flags.get("fastest", False),
        "pareto": ev.flags.get("pareto", False),
        "additive_energy_kwh": _finite_or_none(ev.additive_energy_j, J_PER_KWH),
        "additive_ttt_s": _finite_or_none(ev.additive_time_s, 1.0),
        "feasible": ev.feasible,
        "message": ev.message,
        "nodes": rr.node_ids(ev.edges),
        "edges": rr.edge_keys(ev.edges),
        "start_offset_m": ev.start_offset_m,
        "end_offset_m": ev.end_offset_m,
        "geometry": {
            "type": "LineString",
            "coordinates": rr.path_coordinates(ev.edges, ev.start_offset_m, ev.end_offset_m),
        },
    }
    if with_profile and ev.profile is not None:
        out["profile"] = Samples.of(ev.profile).model_dump()
    return out


def _finite_or_none(value: float | None, scale: float) -> float | None:
    return None if value is None or not np.isfinite(value) else value / scale


def _snap_both(
    request: Request, regions: dict[str, RegionGraph], req: RouteRequest
) -> tuple[RegionRouter, Snap, Snap]:
    """Pick the region and snap both points, or a 404 that says what is wrong."""
    names = [req.region] if req.region else sorted(regions)
    if req.region:
        region_by_name(regions, req.region, location="body")
    if not names:
        raise InputError("region", "no region is loaded", status_code=404)
    best: tuple[float, RegionRouter, Snap, Snap] | None = None
    failures = []
    for name in names:
        rr = region_router(request, regions[name])
        if not req.region and not (
            rr.contains(req.origin.lon, req.origin.lat)
            and rr.contains(req.destination.lon, req.destination.lat)
        ):
            continue
        try:
            so = rr.snap(req.origin.lon, req.origin.lat, max_distance_m=req.max_snap_m)
        except SnapError as exc:
            failures.append(("origin", f"origin: {exc} (region {name})"))
            continue
        try:
            sd = rr.snap(req.destination.lon, req.destination.lat, max_distance_m=req.max_snap_m)
        except SnapError as exc:
            failures.append(("destination", f"destination: {exc} (region {name})"))
            continue
        score = so.distance_m + sd.distance_m
        if best is None or score < best[0]:
            best = (score, rr, so, sd)
    if best is None:
        if failures:
            field, msg = failures[0]
            raise InputError(field, msg, status_code=404)
        msg = (
            "origin and destination are not both inside any loaded region "
            f"(loaded: {', '.join(sorted(regions))})"
        )
        raise InputError("origin", msg, status_code=404)
    return best[1], best[2], best[3]


def _snap_json(s: Snap, rr: RegionRouter) -> dict[str, Any]:
    r = rr.region
    e = s.edges[0]
    return {
        "lat": s.lat,
        "lon": s.lon,
        "distance_m": s.distance_m,
        "edge": {
            "u": int(r.node_osmid[r.edge_u[e]]),
            "v": int(r.node_osmid[r.edge_v[e]]),
            "key": int(r.edge_key[e]),
            "offset_m": s.offsets_m[0],
        },
        "candidate_edges": len(s.edges),
        "node": None if s.node is None else int(r.node_osmid[s.node]),
    }


def _json(content: dict[str, Any]) -> Response:
    """The response as JSON, serialized by orjson.

    The content is plain Python values already: FastAPI's generic path would walk every
    coordinate of three route geometries through ``jsonable_encoder`` (~1.5 ms of a
    ~10 ms Monaco request) and then ``json.dumps`` them (~2.5 ms on Andorra); orjson
    writes the same JSON in ~0.2 ms. Non-finite numbers (none are expected: fields that
    can be undefined are None) become null, never invalid JSON.
    """
    return Response(orjson.dumps(content), media_type="application/json")


@router.post(
    "/route",
    summary="Candidate routes ranked by predicted battery energy",
    response_class=JSONResponse,
)
def post_route(req: RouteRequest, request: Request, regions: Regions) -> Response:
    """Snap origin and destination to the nearest drivable edges, search candidates by
    additive energy and time weights, re-synthesize each end to end and rank them by
    predictive terminal energy (accessory included) beside total travel time."""
    vehicle = vehicle_or_422(req.vehicle)
    rr, so, sd = _snap_both(request, regions, req)
    try:
        routes, summary = rr.route(so, sd, vehicle, _options(req, req.k))
    except RouteNotFoundError as exc:
        raise InputError("destination", str(exc), status_code=404) from exc
    return _json({
        "region": rr.region.name,
        "vehicle": vehicle.name,
        "signals": req.signals,
        "routes": [_route_json(rr, ev, i + 1, req.profile) for i, ev in enumerate(routes)],
        **summary,
        "snap": {"origin": _snap_json(so, rr), "destination": _snap_json(sd, rr)},
    })  # fmt: skip


@router.post(
    "/route/evaluate",
    summary="One route object for an exact path of OSM nodes",
    response_class=JSONResponse,
)
def post_route_evaluate(req: EvaluateRequest, request: Request, regions: Regions) -> Response:
    """Evaluate a caller's path exactly as /route evaluates its candidates: its ``edges``
    (``[u, v, key]``, as /route lists them) or its ``nodes`` (consecutive OSM nodes; of
    parallel edges the shortest), from ``start_offset_m`` on the first edge to
    ``end_offset_m`` on the last (default: the whole edges). A /route route sent back with
    its edges and offsets gets the same distance, time and energies."""
    vehicle = vehicle_or_422(req.vehicle)
    if (req.nodes is None) == (req.edges is None):
        raise InputError("nodes", "give the path as either nodes or edges (exactly one)")
    field = "nodes" if req.edges is None else "edges"
    names = [req.region] if req.region else sorted(regions)
    if req.region:
        region_by_name(regions, req.region, location="body")
    error = None
    for name in names:
        rr = region_router(request, regions[name])
        try:
            edges = rr.edges_from_nodes(req.nodes) if req.edges is None else (
                rr.edges_from_keys(req.edges))  # fmt: skip
        except LookupError as exc:
            error = error or str(exc)
            continue
        last_m = float(rr.region.edge_length_m[edges[-1]])
        end_m = last_m if req.end_offset_m is None else req.end_offset_m
        try:
            rr.check_offsets(edges, req.start_offset_m, end_m)
        except OffsetError as exc:
            raise InputError(exc.field, str(exc)) from exc
        options = _options(req)
        ev = rr.evaluate_path(edges, vehicle, options, start_offset_m=req.start_offset_m,
                              end_offset_m=end_m)  # fmt: skip
        ev.additive_energy_j, ev.additive_time_s = rr.additive_cost(
            rr.weights(vehicle, options), edges, req.start_offset_m, end_m
        )
        (ev,) = select_routes([ev], 1, rr.region.edge_length_m)
        return _json({
            "region": rr.region.name,
            "vehicle": vehicle.name,
            "signals": req.signals,
            **_route_json(rr, ev, 1, req.profile),
        })  # fmt: skip
    raise InputError(field, error or "no region is loaded", status_code=404)


@router.get("/edges/{u}/{v}/energy", summary="Energy and time of one edge and its turns")
def get_edge_energy(
    request: Request,
    regions: Regions,
    u: Annotated[int, Path(description="OSM id of the edge's start node")],
    v: Annotated[int, Path(description="OSM id of the edge's end node")],
    region: Annotated[str, Query(description="region name")],
    vehicle: Annotated[str, Query(description="catalogue vehicle")] = "leaf-2013",
    max_accel: MaxAccelQuery = 2.5,
    signals: SignalsQuery = "expected",
    p_red: PRedQuery = 0.5,
    key: Annotated[int | None, Query(description="parallel edge key (default: any)")] = None,
) -> dict[str, Any]:
    graph = region_by_name(regions, region)
    veh = vehicle_or_422(vehicle, field="vehicle")
    rr = region_router(request, graph)
    r = rr.region
    e = rr.find_edge(u, v, key)
    if e is None:
        msg = f"no edge {u} -> {v}" + ("" if key is None else f" with key {key}")
        raise InputError("u", msg + f" in region {region!r}", status_code=404, location="path")
    w = rr.weights(veh, RouteOptions(max_accel_mps2=max_accel, signals=signals, p_red=p_red))
    ww = w.weights
    turns = np.flatnonzero(r.turn_from_edge[rr.turn_ids] == e)
    stop = int(r.edge_end_stop[e])
    return {
        "u": u,
        "v": v,
        "key": int(r.edge_key[e]),
        "length_m": float(r.edge_length_m[e]),
        "speed_kph": float(r.edge_speed_kph[e]),
        "cruise_speed_kph": float(ww.cruise_speed_mps[e] * 3.6),
        "grade": float(r.edge_grade[e]),
        "end_stop": None if stop == 0 else STOP_NAMES[stop],
        "energy_kwh": float(ww.edge_energy_j[e] / J_PER_KWH),
        "time_s": float(ww.edge_time_s[e]),
        "turns": [
            {
                "to": int(r.node_osmid[r.edge_v[r.turn_to_edge[rr.turn_ids[t]]]]),
                "to_key": int(r.edge_key[r.turn_to_edge[rr.turn_ids[t]]]),
                "extra_energy_kwh": float(ww.turn_energy_j[rr.turn_ids[t]] / J_PER_KWH),
                "extra_time_s": float(ww.turn_time_s[rr.turn_ids[t]]),
            }
            for t in turns.tolist()
        ],
    }
