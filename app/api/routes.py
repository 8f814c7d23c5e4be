"""Eco routing over HTTP: ``POST /route``, ``POST /route/evaluate``, ``GET /edges/{u}/{v}/energy``.

Schemas and translation only: the search, synthesis and energy are in
:mod:`app.routing.router`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated, Any, Literal

import numpy as np
import orjson
from fastapi import APIRouter, Path, Query, Request
from fastapi.responses import Response
from pydantic import BaseModel, ConfigDict, Field

from app import deadline, timing
from app.api.deps import (
    INT64_MAX,
    INT64_MIN,
    MaxAccelBody,
    MaxAccelQuery,
    OsmId,
    PRedQuery,
    Regions,
    SignalsQuery,
    region_by_name,
    region_router,
)
from app.api.energy import Strict, vehicle_or_422
from app.api.errors import BODY_ERRORS, COMMON_ERRORS, InputError, responses
from app.api.synthesize import Samples, check_samples
from app.energy import Vehicle
from app.energy.climate import AMBIENT_STEP_C, MAX_PAYLOAD_KG, with_conditions
from app.energy.evaluate import profile_soc
from app.energy.vehicle import load_vehicle
from app.graph.build import STOP_NAMES
from app.graph.region import RegionGraph
from app.routing.charging import route_with_charging
from app.routing.router import (
    J_PER_KWH,
    ROUTE_OVERLAP,
    EvaluatedRoute,
    OffsetError,
    RegionRouter,
    RouteNotFoundError,
    RouteOptions,
    select_routes,
)
from app.routing.snap import MAX_SNAP_M, Snap, SnapError
from app.synthesis.driver import MaxAccel

router = APIRouter(tags=["routing"])
MAX_EVALUATE_NODES = 20_000
EdgeKey = Annotated[int, Field(ge=-(2**31), le=2**31 - 1)]


class LatLon(Strict):
    lat: float = Field(ge=-90, le=90, description="latitude, degrees")
    lon: float = Field(ge=-180, le=180, description="longitude, degrees")


class Options(Strict):
    vehicle: str = Field(default="leaf-2013", description="catalogue vehicle (GET /vehicles)")
    max_accel: MaxAccelBody = MaxAccel.DEFAULT_MPS2
    signals: Literal["red", "green", "expected"] = Field(
        default="expected",
        description="every signal red (25 s stop), all green, or the p_red-weighted expectation",
    )
    p_red: float = Field(default=0.5, ge=0.0, le=1.0, description="probability a signal is red")
    profile: bool = Field(default=False, description="add each route's speed profile samples")
    vehicle_limits: bool = Field(
        default=True,
        description="cap the driver's wish by what the vehicle can deliver (motor torque and "
        "power, battery power, drivetrain losses); false: the Calibrated Hill Model's wish alone",
    )
    region: str | None = Field(default=None, description="region (default: found from the points)")
    soc_start_pct: float | None = Field(
        default=None,
        ge=0.0,
        le=100.0,
        allow_inf_nan=False,
        description="state of charge at the start, % of the vehicle's usable capacity; with it "
        "each route carries soc_arrival_pct, soc_min_pct, reachable and regen_lost_kwh "
        "(default: none, and no battery figures)",
    )
    payload_kg: float = Field(
        default=0.0,
        ge=0.0,
        le=MAX_PAYLOAD_KG,
        allow_inf_nan=False,
        description="load beyond the vehicle file's test mass (passengers, cargo), kg, taken to "
        "the nearest 10 kg: in the synthesis's limits, the weights and every energy",
    )
    ambient_c: float | None = Field(
        default=None,
        ge=-50.0,
        le=60.0,
        allow_inf_nan=False,
        description="outside temperature, °C, to the nearest 1 °C: adds the cabin heating or "
        "cooling (the vehicle file's hvac model) to the accessory load (default: none, the "
        "file's constant accessory)",
    )
    charging: Literal["none", "plan"] = Field(
        default="none",
        description='"plan": when no route keeps soc_reserve_pct from soc_start_pct, add '
        "first a route with charging stops at the region's stations (each route then carries "
        "charge_stops, charge_s and trip_s); needs soc_start_pct",
    )
    charging_objective: Literal["time", "energy"] = Field(
        default="time",
        description="what the charging plan minimises: total trip time (driving and "
        "charging) or the driving energy",
    )
    soc_reserve_pct: float = Field(
        default=10.0,
        ge=0.0,
        le=100.0,
        allow_inf_nan=False,
        description="the least SoC a route may reach and be reachable, % (at most soc_start_pct)",
    )


class RouteRequest(Options):
    origin: LatLon
    destination: LatLon
    k: int = Field(default=3, ge=1, le=10, description="most routes returned")
    max_snap_m: float = Field(
        default=MAX_SNAP_M, gt=0, le=5000, description="snapping limit to the nearest road, m"
    )


class EvaluateRequest(Options):
    nodes: list[OsmId] | None = Field(
        default=None,
        min_length=2,
        max_length=MAX_EVALUATE_NODES,
        description="OSM node ids of the path (of parallel edges, the shortest)",
    )
    edges: list[tuple[OsmId, OsmId, EdgeKey]] | None = Field(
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


# ---------------------------------------------------------------------- answers
class LineString(BaseModel):
    type: Literal["LineString"]
    coordinates: list[list[float]] = Field(description="[lon, lat] vertices, degrees")


class RouteOut(BaseModel):
    """One route. Fields may be added (``extra``), never renamed."""

    model_config = ConfigDict(extra="allow")

    rank: int
    energy_kwh: float = Field(
        description="the ranking energy, kWh: the predictive terminal energy (the wheel power "
        "through the vehicle file's few fitted powertrain coefficients) plus the accessory "
        "load, over the route's synthesized speed profile; expected over the signal cases"
    )
    energy_full_kwh: float = Field(
        description="the full powertrain model's battery terminal energy, kWh (final drive, "
        "motor losses, regeneration limits and friction brakes, battery), accessory "
        "included, over the same profile: the reference physics, to plan a charge by"
    )
    tractive_kwh: float = Field(description="net energy at the wheels, kWh")
    ttt_s: float = Field(description="total travel time, dwell included")
    distance_m: float
    stops: dict[str, int]
    eco: bool
    fastest: bool
    pareto: bool
    additive_energy_kwh: float | None = Field(description="the search weights' estimate")
    additive_ttt_s: float | None
    feasible: bool = Field(
        description="the vehicle can drive the route's profile (false: a grade beyond what it "
        "can climb from rest; such routes rank after every drivable one)"
    )
    message: str = Field(description="why the route is not feasible, else empty")
    limited_s: float = Field(
        default=0.0, description="time the route is driven at the vehicle's limit, s"
    )
    nodes: list[int] = Field(description="OSM node ids of the route's edges, in order")
    edges: list[list[int]] | None = Field(
        default=None, description="[u, v, key] per edge: the path exactly (/route/evaluate)"
    )
    start_offset_m: float | None = Field(
        default=None, description="where on the first edge the route starts, m from its start"
    )
    end_offset_m: float | None = Field(
        default=None, description="where on the last edge it ends, m from its start"
    )
    geometry: LineString
    profile: Samples | None = Field(
        default=None,
        description='with "profile": true (and, with soc_start_pct, soc_pct: the SoC at each '
        "sample, %)",
    )
    soc_arrival_pct: float | None = Field(
        default=None,
        description="with soc_start_pct: state of charge on arrival, % of the usable capacity "
        "(below 0: what the route is short of); expected over the signal cases",
    )
    soc_min_pct: float | None = Field(
        default=None, description="with soc_start_pct: the lowest SoC along the route, %"
    )
    reachable: bool | None = Field(
        default=None,
        description="with soc_start_pct: the SoC stays at or above soc_reserve_pct all the way "
        "(in every signal case); unreachable routes rank after reachable ones",
    )
    regen_lost_kwh: float | None = Field(
        default=None,
        description="with soc_start_pct: regeneration the battery could not take (full, or "
        "beyond its charge-power limit near full), kWh at the terminals",
    )


class SnapEdge(BaseModel):
    u: int
    v: int
    key: int
    offset_m: float


class SnapOut(BaseModel):
    lat: float
    lon: float
    distance_m: float
    edge: SnapEdge
    candidate_edges: int
    node: int | None = Field(
        default=None, description="OSM id of the node the point is taken to be at (within 1 m)"
    )


class Snaps(BaseModel):
    origin: SnapOut
    destination: SnapOut


class FastestOut(BaseModel):
    rank: int | None = Field(description="its rank among the routes, null if not returned")
    ttt_s: float
    energy_kwh: float
    distance_m: float


class OmittedOut(BaseModel):
    requested: int = Field(description="k")
    returned: int
    candidates: int = Field(description="distinct candidate paths re-synthesized")
    shared_over_80_pct: int = Field(
        description="candidates held back for sharing more than 80 % of their length with a "
        "returned route"
    )
    reason: str


class RouteResponse(BaseModel):
    model_config = ConfigDict(extra="allow")

    region: str
    vehicle: str
    signals: str
    routes: list[RouteOut]
    eco_saving_pct: float = Field(
        description="eco route's saving against the fastest (the answer's `fastest`), % of "
        "max(|fastest's energy_kwh|, 0.1 kWh): the floor keeps a near-zero energy (a "
        "descent) from making a tiny difference a huge percentage"
    )
    time_penalty_pct: float = Field(description="eco route's extra time against the fastest, %")
    eco_fastest_shared_pct: float | None = Field(
        default=None,
        description="share of the shorter one's length the eco and the fastest route drive "
        "in common, % (100: the eco route is the fastest)",
    )
    snap: Snaps
    fastest: FastestOut | None = Field(
        default=None,
        description="the least-time route the saving is measured against, whatever k is: "
        "its rank among the routes, or null when it is not one of them (k = 1, or held back "
        "as too similar), with its figures",
    )
    eco_fastest_edges_apart: int | None = Field(
        default=None,
        description="road edges the eco route drives and the fastest does not, or the other "
        "way round (0: the same path; a few: nearly the same route)",
    )
    omitted: OmittedOut | None = Field(
        default=None, description="when fewer than k routes come back: why"
    )


class EvaluateResponse(RouteOut):
    region: str
    vehicle: str
    signals: str


class TurnOut(BaseModel):
    to: int
    to_key: int
    extra_energy_kwh: float
    extra_time_s: float


class EdgeEnergy(BaseModel):
    model_config = ConfigDict(extra="allow")

    u: int
    v: int
    key: int
    length_m: float
    speed_kph: float
    cruise_speed_kph: float
    grade: float
    end_stop: str | None
    energy_kwh: float
    time_s: float
    turns: list[TurnOut]


def trip_vehicle(req: Options) -> Vehicle:
    """The request's vehicle with its payload and ambient temperature, or a 422 naming the
    field."""
    vehicle = vehicle_or_422(req.vehicle)
    try:
        return with_conditions(vehicle, payload_kg=req.payload_kg, ambient_c=req.ambient_c)
    except ValueError as exc:
        raise InputError("ambient_c" if "ambient" in str(exc) else "payload_kg", str(exc)) from exc


def conditions_json(req: Options, vehicle: Vehicle) -> dict[str, Any]:
    """What the answer says of the payload and climate it was computed for (nothing when
    neither was given): the values as applied and the accessory load they make."""
    if not req.payload_kg and req.ambient_c is None:
        return {}
    payload = round(vehicle.glider.mass_kg - load_vehicle(req.vehicle).glider.mass_kg, 1)
    ambient = None
    if req.ambient_c is not None:
        ambient = round(req.ambient_c / AMBIENT_STEP_C) * AMBIENT_STEP_C
    return {"conditions": {"payload_kg": payload, "ambient_c": ambient,
                           "accessory_w": round(vehicle.accessory_w, 1)}}  # fmt: skip


def route_options(req: Options, k: int = 1) -> RouteOptions:
    """The planner's options of a request (``k``: most routes; 1 for one path)."""
    if req.charging == "plan" and req.soc_start_pct is None:
        raise InputError(
            "charging", 'charging "plan" needs soc_start_pct (the charge at the start)'
        )
    if req.soc_start_pct is not None and req.soc_reserve_pct > req.soc_start_pct:
        msg = (
            f"soc_reserve_pct {req.soc_reserve_pct:g} is above soc_start_pct "
            f"{req.soc_start_pct:g}: the route would be unreachable before it starts"
        )
        raise InputError("soc_reserve_pct", msg)
    return RouteOptions(max_accel_mps2=req.max_accel, signals=req.signals, p_red=req.p_red, k=k,
                        vehicle_limits=req.vehicle_limits, soc_start_pct=req.soc_start_pct,
                        soc_reserve_pct=req.soc_reserve_pct)  # fmt: skip


def _check_profiles(request: Request, routes: list[EvaluatedRoute], req: Options) -> None:
    """A 422 on ``profile`` when the routes' profiles would not fit the answer."""
    if req.profile:
        n = sum(len(ev.profile.t_s) for ev in routes if ev.profile is not None)
        check_samples(n, request.app.state.settings.max_response_bytes, field="profile")


KWH_DECIMALS = 3
"""Energies in kWh to the Wh."""
S_DECIMALS = 1
"""Times in s to 0.1 s."""
M_DECIMALS = 1
"""Distances in m to 0.1 m (end offsets, which locate a route on its edges for
``/route/evaluate``, are not rounded)."""
DEG_DECIMALS = 6
"""Coordinates in degrees to 1e-6 (0.11 m of latitude)."""
PCT_DECIMALS = 2
"""Percentages to 0.01 %."""


def route_numbers(ev: EvaluatedRoute) -> dict[str, Any]:
    """A route's energies, times, distance, stops and flags as an answer gives them,
    rounded to what they mean (the constants above)."""
    return {
        "energy_kwh": round(ev.energy_j / J_PER_KWH, KWH_DECIMALS),
        "energy_full_kwh": round(ev.energy_full_j / J_PER_KWH, KWH_DECIMALS),
        "tractive_kwh": round(ev.tractive_j / J_PER_KWH, KWH_DECIMALS),
        "ttt_s": round(ev.ttt_s, S_DECIMALS),
        "distance_m": round(ev.distance_m, M_DECIMALS),
        "stops": ev.stops,
        "eco": ev.flags.get("eco", False),
        "fastest": ev.flags.get("fastest", False),
        "pareto": ev.flags.get("pareto", False),
        "additive_energy_kwh": _finite_or_none(ev.additive_energy_j, J_PER_KWH, KWH_DECIMALS),
        "additive_ttt_s": _finite_or_none(ev.additive_time_s, 1.0, S_DECIMALS),
        "feasible": ev.feasible,
        "message": ev.message,
        "limited_s": round(ev.limited_s, S_DECIMALS),
        **battery_numbers(ev),
    }


def battery_numbers(ev: EvaluatedRoute) -> dict[str, Any]:
    """A route's battery figures (none without a start SoC), rounded."""
    b = ev.battery
    if b is None:
        return {}
    return {
        "soc_arrival_pct": round(b.soc_arrival_pct, PCT_DECIMALS),
        "soc_min_pct": round(b.soc_min_pct, PCT_DECIMALS),
        "reachable": b.reachable,
        "regen_lost_kwh": round(b.regen_lost_j / J_PER_KWH, KWH_DECIMALS),
    }


def _route_json(rr: RegionRouter, ev: EvaluatedRoute, rank: int, with_profile: bool,
                vehicle: Vehicle) -> dict:  # fmt: skip
    """One route of an answer (:func:`route_numbers`, its path and geometry)."""
    coords = rr.path_lonlat(ev.edges, ev.start_offset_m, ev.end_offset_m)
    out: dict[str, Any] = {
        "rank": rank,
        **route_numbers(ev),
        "nodes": rr.node_ids(ev.edges),
        "edges": rr.edge_keys(ev.edges),
        "start_offset_m": ev.start_offset_m,
        "end_offset_m": ev.end_offset_m,
        "geometry": {"type": "LineString", "coordinates": coords.round(DEG_DECIMALS)},
    }
    if ev.charge_stops is not None:
        out.update(charging_numbers(rr, ev))
    if with_profile and ev.profile is not None:
        out["profile"] = Samples.of(ev.profile).model_dump()
        if ev.battery is not None:  # SoC against the same samples
            soc = profile_soc(ev.profile, vehicle, ev.battery.soc_start_pct,
                              ev.soc_resets).soc_pct  # fmt: skip
            out["profile"]["soc_pct"] = soc.round(PCT_DECIMALS).tolist()
    return out


def charging_numbers(rr: RegionRouter, ev: EvaluatedRoute) -> dict[str, Any]:
    """A route's charging stops (``charging: "plan"``), their time and the trip's."""
    stops = []
    for stop in ev.charge_stops:
        st = stop.charger.station
        _, _, number = st.station_id.partition("/")
        stops.append({
            "station": {
                "osm_id": int(number) if st.source == "osm" and number.isdigit() else None,
                "id": st.station_id, "source": st.source, "name": st.name,
                "lat": round(st.lat, DEG_DECIMALS), "lon": round(st.lon, DEG_DECIMALS),
                "power_kw": round(stop.charger.station_w / 1000.0, 1),
                "connector": stop.charger.connector, "snap_m": st.snap_m,
            },
            "soc_arrive_pct": round(stop.soc_arrive_pct, PCT_DECIMALS),
            "soc_depart_pct": round(stop.soc_depart_pct, PCT_DECIMALS),
            "charge_s": round(stop.charge_s, S_DECIMALS),
            "energy_kwh": round(stop.energy_kwh, KWH_DECIMALS),
            "at_edge": stop.at_edge,
            "distance_m": round(stop.at_m, M_DECIMALS),
        })  # fmt: skip
    charge_s = sum(s.charge_s for s in ev.charge_stops)
    return {"charging": bool(ev.flags.get("charging", False)), "charge_stops": stops,
            "charge_s": round(charge_s, S_DECIMALS),
            "trip_s": round(ev.ttt_s + charge_s, S_DECIMALS)}  # fmt: skip


def _finite_or_none(value: float | None, scale: float, decimals: int) -> float | None:
    return None if value is None or not np.isfinite(value) else round(value / scale, decimals)


RouterOf = Callable[[RegionGraph], RegionRouter]
"""The routing state of a region (a request's app's, or a batch worker's)."""


def _snap_both(
    router_for: RouterOf, regions: dict[str, RegionGraph], req: RouteRequest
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
        rr = router_for(regions[name])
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


@dataclass
class PlannedRoute:
    """What ``POST /route`` computes for a request, before it is written as an answer."""

    vehicle: Vehicle
    router: RegionRouter
    origin: Snap
    destination: Snap
    routes: list[EvaluatedRoute]
    summary: dict[str, float]


def plan_route(
    req: RouteRequest, regions: dict[str, RegionGraph], router_for: RouterOf
) -> PlannedRoute:
    """The vehicle, region, snaps and ranked routes of a request, or an
    :class:`~app.api.errors.InputError` naming the field (the HTTP path and ``ecoroute
    batch`` both route through here)."""
    vehicle = trip_vehicle(req)
    with timing.span("snap"):
        rr, so, sd = _snap_both(router_for, regions, req)
    options = route_options(req, req.k)
    try:
        with timing.span("route"):
            if req.charging == "plan":
                routes, summary = route_with_charging(rr, so, sd, vehicle, options,
                                                      objective=req.charging_objective)  # fmt: skip
            else:
                routes, summary = rr.route(so, sd, vehicle, options)
    except RouteNotFoundError as exc:
        raise InputError("destination", str(exc), status_code=404) from exc
    return PlannedRoute(vehicle, rr, so, sd, routes, summary)


SUMMARY_PCT = ("eco_saving_pct", "time_penalty_pct", "eco_fastest_shared_pct")


def summary_json(summary: dict[str, Any], routes: list[EvaluatedRoute], k: int) -> dict:
    """The answer's summary: the percentages, the reference fastest route (returned or
    not), how far apart the eco and the fastest are, and why fewer than ``k`` routes
    came back."""
    out: dict[str, Any] = {key: round(summary[key], PCT_DECIMALS) for key in SUMMARY_PCT
                           if key in summary}  # fmt: skip
    fastest = summary.get("fastest")
    if fastest is not None:
        rank = next((i + 1 for i, ev in enumerate(routes) if ev is fastest), None)
        out["fastest"] = {"rank": rank, "ttt_s": round(fastest.ttt_s, S_DECIMALS),
                          "energy_kwh": round(fastest.energy_j / J_PER_KWH, KWH_DECIMALS),
                          "distance_m": round(fastest.distance_m, M_DECIMALS)}  # fmt: skip
    if "eco_fastest_edges_apart" in summary:
        out["eco_fastest_edges_apart"] = int(summary["eco_fastest_edges_apart"])
    direct = [ev for ev in routes if not ev.flags.get("charging")]
    if len(direct) < k and "candidates" in summary:
        shared = int(summary.get("dropped_shared", 0))
        found = int(summary["candidates"])
        why = []
        if shared:
            why.append(
                f"{shared} more candidate path(s) shared over "
                f"{100 * ROUTE_OVERLAP:.0f} % of their length with a route returned"
            )
        why.append(f"the search found {found} distinct candidate path(s) in all: no further path")
        out["omitted"] = {"requested": k, "returned": len(direct), "candidates": found,
                          "shared_over_80_pct": shared, "reason": "; ".join(why)}  # fmt: skip
    return out


def _snap_json(s: Snap, rr: RegionRouter) -> dict[str, Any]:
    r = rr.region
    e = s.edges[0]
    return {
        "lat": round(s.lat, DEG_DECIMALS),
        "lon": round(s.lon, DEG_DECIMALS),
        "distance_m": round(s.distance_m, M_DECIMALS),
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
    """The response as JSON, serialized by orjson (timed as the ``json`` span).

    The content is plain Python values and numpy arrays (the geometries): orjson writes
    them directly, where FastAPI's generic path would walk every coordinate through
    ``jsonable_encoder`` and ``json.dumps`` (docs/latency_breakdown.md measures both).
    Non-finite numbers (none are expected: fields that can be undefined are None) become
    null, never invalid JSON.
    """
    with timing.span("json"):
        raw = orjson.dumps(content, option=orjson.OPT_SERIALIZE_NUMPY)
    return Response(raw, media_type="application/json")


@router.post(
    "/route",
    summary="Candidate routes ranked by predicted battery energy",
    response_model=RouteResponse,
    responses={**responses(404), **BODY_ERRORS},
)
def post_route(req: RouteRequest, request: Request, regions: Regions) -> Response:
    """Snap origin and destination to the nearest drivable edges, search candidates by
    additive energy and time weights, re-synthesize each end to end and rank them by
    predictive terminal energy (accessory included) beside total travel time."""
    timing.lap("parse")  # reading, parsing and validating the body, up to here
    with timing.span("handler"):  # what follows; its parts are spans of their own
        plan = plan_route(req, regions, lambda region: region_router(request, region))
        rr, so, sd, routes, summary = (plan.router, plan.origin, plan.destination,
                                       plan.routes, plan.summary)  # fmt: skip
        _check_profiles(request, routes, req)
        deadline.check("writing the answer")
        with timing.span("answer"):
            content = {
                "region": rr.region.name,
                "vehicle": req.vehicle,
                **conditions_json(req, plan.vehicle),
                "signals": req.signals,
                "routes": [
                    _route_json(rr, ev, i + 1, req.profile, plan.vehicle)
                    for i, ev in enumerate(routes)
                ],
                **summary_json(summary, routes, req.k),
                "snap": {"origin": _snap_json(so, rr), "destination": _snap_json(sd, rr)},
            }
        return _json(content)


@router.post(
    "/route/evaluate",
    summary="One route object for an exact path of edges or OSM nodes",
    response_model=EvaluateResponse,
    responses={**responses(404), **BODY_ERRORS},
)
def post_route_evaluate(req: EvaluateRequest, request: Request, regions: Regions) -> Response:
    """Evaluate a caller's path exactly as /route evaluates its candidates: its ``edges``
    (``[u, v, key]``, as /route lists them) or its ``nodes`` (consecutive OSM nodes; of
    parallel edges the shortest), from ``start_offset_m`` on the first edge to
    ``end_offset_m`` on the last (default: the whole edges). A /route route sent back with
    its edges and offsets gets the same distance, time and energies."""
    vehicle = trip_vehicle(req)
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
        options = route_options(req)
        ev = rr.evaluate_path(edges, vehicle, options, start_offset_m=req.start_offset_m,
                              end_offset_m=end_m)  # fmt: skip
        ev.additive_energy_j, ev.additive_time_s = rr.additive_cost(
            rr.weights(vehicle, options), edges, req.start_offset_m, end_m
        )
        (ev,) = select_routes([ev], 1, rr.region)
        _check_profiles(request, [ev], req)
        deadline.check("writing the answer")
        return _json({
            "region": rr.region.name,
            "vehicle": req.vehicle,
            **conditions_json(req, vehicle),
            "signals": req.signals,
            **_route_json(rr, ev, 1, req.profile, vehicle),
        })  # fmt: skip
    raise InputError(field, error or "no region is loaded", status_code=404)


@router.get(
    "/edges/{u}/{v}/energy",
    summary="Energy and time of one edge and its turns",
    response_model=EdgeEnergy,
    responses={**responses(404), **COMMON_ERRORS},
)
def get_edge_energy(
    request: Request,
    regions: Regions,
    u: Annotated[int, Path(ge=INT64_MIN, le=INT64_MAX, description="OSM id of the start node")],
    v: Annotated[int, Path(ge=INT64_MIN, le=INT64_MAX, description="OSM id of the end node")],
    region: Annotated[str, Query(description="region name")],
    vehicle: Annotated[str, Query(description="catalogue vehicle")] = "leaf-2013",
    max_accel: MaxAccelQuery = MaxAccel.DEFAULT_MPS2,
    signals: SignalsQuery = "expected",
    p_red: PRedQuery = 0.5,
    key: Annotated[
        int | None,
        Query(ge=-(2**31), le=2**31 - 1, description="parallel edge key (default: any)"),
    ] = None,
) -> dict[str, Any]:
    graph = region_by_name(regions, region)
    veh = vehicle_or_422(vehicle, field="vehicle", location="query")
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
