"""The OSRM v5 route service, with energy: ``GET /route/v1/{profile}/{coordinates}``.

Front ends and fleet tools that speak OSRM's HTTP API (Leaflet Routing Machine, routingpy,
...) can call the service as they call OSRM. The answer has OSRM's shape (``code: "Ok"``,
``routes[]`` with ``distance``, ``duration``, ``weight``, ``weight_name``, ``geometry``,
``legs[]``, and ``waypoints[]``) with our figures in it: the routes are our candidates
ranked by energy, ``weight`` is the ranking energy in kWh (``weight_name: "energy"``), and
each route and leg adds ``energy_kwh``, ``energy_full_kwh`` and our flags. Errors carry
OSRM's ``code`` and ``message`` with the HTTP status OSRM uses for them, 400.

Supported: 2–25 coordinates (``lon,lat;lon,lat``; alternatives only between two, as in
OSRM), ``alternatives=false|true|N``, ``geometries=polyline|polyline6|geojson``,
``overview=simplified|full|false``, ``steps=true`` (turn-by-turn steps in OSRM's maneuver
vocabulary, :mod:`app.routing.guidance`), ``annotations`` (per segment: distance,
duration, speed, weight, energy), and ``format=gpx`` (ours: the eco route as GPX 1.1,
track with heights and the snapped points as waypoints) or ``format=geojson`` (every
route a LineString Feature with its figures, and the snapped points), for download; and
our driver and battery options as extra query parameters (``max_accel``, ``signals``,
``p_red``, ``soc_start_pct``, ``soc_reserve_pct``, ``payload_kg``, ``ambient_c``). The
profile names the vehicle: ``driving`` (and ``car``) is the default vehicle, a catalogue
id such as ``zoe-2022`` that vehicle. Ignored, as OSRM options we do not model:
``continue_straight``, ``radiuses``, ``bearings``, ``hints``, ``approaches``, ``exclude``,
``snapping``, ``generate_hints``, ``roundabout_exits``; ``skip_waypoints=true`` leaves out
``waypoints``, as OSRM does.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass
from typing import Any

import numpy as np
import orjson
import polyline
import shapely
from fastapi import APIRouter, Request
from fastapi.responses import Response
from pydantic import BaseModel, Field, ValidationError

from app.api.deps import Regions, region_router
from app.api.errors import COMMON_ERRORS, InputError
from app.api.profiles import route_heights
from app.api.routes import (
    DEG_DECIMALS,
    KWH_DECIMALS,
    M_DECIMALS,
    S_DECIMALS,
    RouteRequest,
    battery_numbers,
    plan_route,
)
from app.energy import Vehicle, list_vehicles
from app.routing import guidance
from app.routing.guidance import Step
from app.routing.router import J_PER_KWH, EvaluatedRoute
from app.routing.snap import MAX_SNAP_M, SnapError, nearest

router = APIRouter(tags=["osrm"])

DEFAULT_PROFILES = ("driving", "car")
"""OSRM profile names that mean the default vehicle."""
MAX_COORDINATES = 25
SIMPLIFY_DEG = 5e-5
"""``overview=simplified``: Douglas–Peucker tolerance, degrees (~5 m)."""
IGNORED = {"continue_straight", "radiuses", "bearings", "hints", "approaches", "exclude",
           "snapping", "skip_waypoints", "generate_hints", "roundabout_exits"}  # fmt: skip
OURS = {"max_accel", "signals", "p_red", "soc_start_pct", "soc_reserve_pct", "payload_kg",
        "ambient_c", "vehicle_limits", "region"}  # fmt: skip
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_COORD = re.compile(rf"^\s*({_NUMBER})\s*,\s*({_NUMBER})\s*$")


class OsrmError(Exception):
    """An OSRM error answer: its ``code`` and ``message`` (HTTP 400, as OSRM)."""

    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        self.code = code
        self.message = message


def _answer(body: dict[str, Any], status: int = 200) -> Response:
    raw = orjson.dumps(body, option=orjson.OPT_SERIALIZE_NUMPY)
    return Response(raw, status_code=status, media_type="application/json")


def _coordinates(text: str, most: int = MAX_COORDINATES, what: str = "route", fewest: int = 2
                 ) -> list[tuple[float, float]]:  # fmt: skip
    """``lon,lat;lon,lat;...``: ``fewest`` to ``most`` points (more is OSRM's ``TooBig``)."""
    parts = text.removesuffix(".json").split(";")
    if len(parts) > most:
        msg = f"too many {what} coordinates: {len(parts)}, at most {most}"
        raise OsrmError("TooBig", msg)
    if len(parts) < fewest:
        msg = f"expected {fewest} to {most} coordinates lon,lat;lon,lat, got {len(parts)}"
        raise OsrmError("InvalidUrl", msg)
    out = []
    for i, part in enumerate(parts):
        m = _COORD.match(part)
        if not m:
            raise OsrmError("InvalidUrl", f"coordinate {i} is not lon,lat: {part!r}")
        lon, lat = float(m.group(1)), float(m.group(2))
        if not (-180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0):
            msg = f"coordinate {i} ({lon}, {lat}) is outside lon -180..180, lat -90..90"
            raise OsrmError("InvalidValue", msg)
        out.append((lon, lat))
    return out


def _alternatives(value: str | None, n_coords: int) -> int:
    """Routes to return: 1, or 1 + the alternatives asked for (``true``: 2)."""
    if value in (None, "false"):
        return 1
    if value == "true":
        k = 3
    elif value.isdigit() and 0 <= int(value) <= 9:
        k = int(value) + 1
    else:
        raise OsrmError("InvalidOptions", f"alternatives must be true, false or 0-9, got {value!r}")
    return 1 if n_coords > 2 else max(k, 1)


def _choice(params: dict[str, str], name: str, allowed: tuple[str, ...], default: str) -> str:
    value = params.get(name, default)
    if value not in allowed:
        msg = f"{name} must be one of {', '.join(allowed)}, got {value!r}"
        raise OsrmError("InvalidOptions", msg)
    return value


def _vehicle(profile: str) -> str | None:
    if profile in DEFAULT_PROFILES:
        return None
    if profile not in list_vehicles():
        msg = (f"unknown profile {profile!r}: use driving, or a vehicle of GET /vehicles "
               f"({', '.join(list_vehicles())})")  # fmt: skip
        raise OsrmError("InvalidValue", msg)
    return profile


def _geometry(lonlat: np.ndarray, geometries: str, overview: str) -> Any:
    if overview == "simplified" and len(lonlat) > 2:
        lonlat = np.asarray(shapely.simplify(shapely.LineString(lonlat), SIMPLIFY_DEG).coords)
    if geometries == "geojson":
        return {"type": "LineString", "coordinates": lonlat.round(DEG_DECIMALS).tolist()}
    precision = 6 if geometries == "polyline6" else 5
    return polyline.encode([(lat, lon) for lon, lat in lonlat.tolist()], precision)


@dataclass
class _Shape:
    """How the answer is written: geometry encoding, overview, steps, annotations."""

    geometries: str = "polyline"
    overview: str = "simplified"
    steps: bool = False
    annotations: tuple[str, ...] = ()


SEGMENT_KWH_DECIMALS = 6
"""Per-segment energies (steps, annotations) are Wh-scale: kWh to the mWh."""
SEGMENT_DECIMALS = 3
"""Annotation distances (m) and durations (s): many segments are a metre or a second
long, and their sum must stay the leg's."""


def _step(rr, step: Step, shape: _Shape) -> dict[str, Any]:
    m = step.maneuver
    maneuver: dict[str, Any] = {"type": m.type, "location": _location(step.lonlat[0]),
                                "bearing_before": m.bearing_before,
                                "bearing_after": m.bearing_after}  # fmt: skip
    if m.modifier:
        maneuver["modifier"] = m.modifier
    if m.exit is not None:
        maneuver["exit"] = m.exit
    energy = round(step.energy_j / J_PER_KWH, SEGMENT_KWH_DECIMALS)
    intersection: dict[str, Any] = {"location": maneuver["location"]}
    if m.bearings is not None:
        intersection.update(bearings=m.bearings, entry=m.entry, **{"in": m.in_index})
        if m.out_index is not None:
            intersection["out"] = m.out_index
    elif m.type == "depart":
        intersection.update(bearings=[m.bearing_after], entry=[True], out=0)
    else:  # arrive
        intersection.update(bearings=[(m.bearing_before + 180) % 360], entry=[True], **{"in": 0})
    passed = [_crossing(rr, c) for c in step.crossings or ()]
    out = {"name": m.name, "ref": m.ref, "mode": "driving", "driving_side": "right",
           "maneuver": maneuver, "distance": round(step.distance_m, M_DECIMALS),
           "duration": round(step.duration_s, S_DECIMALS), "weight": energy,
           "energy_kwh": energy, "geometry": _geometry(step.lonlat, shape.geometries, "full"),
           "intersections": [intersection, *passed]}  # fmt: skip
    if not m.ref:
        del out["ref"]
    return out


def _crossing(rr, c) -> dict[str, Any]:
    """A junction passed within a step, as OSRM's intersection."""
    r = rr.region
    return {"location": _location((r.node_lon[c.node], r.node_lat[c.node])),
            "bearings": c.bearings, "entry": c.entry,
            "in": c.in_index, "out": c.out_index}  # fmt: skip


def _location(lonlat) -> list[float]:
    return [round(float(lonlat[0]), DEG_DECIMALS), round(float(lonlat[1]), DEG_DECIMALS)]


def _leg(ev: EvaluatedRoute, rr, vehicle: Vehicle, shape: _Shape) -> dict[str, Any]:
    energy = round(ev.energy_j / J_PER_KWH, KWH_DECIMALS)
    out = {"distance": round(ev.distance_m, M_DECIMALS), "duration": round(ev.ttt_s, S_DECIMALS),
           "weight": energy, "summary": guidance.summary(rr, ev), "steps": [],
           "energy_kwh": energy,
           "energy_full_kwh": round(ev.energy_full_j / J_PER_KWH, KWH_DECIMALS)}  # fmt: skip
    track = guidance.LegTrack.of(rr, ev, vehicle) if shape.steps or shape.annotations else None
    if shape.steps:
        out["steps"] = [_step(rr, s, shape) for s in guidance.route_steps(rr, ev, vehicle, track)]
    if shape.annotations:
        a = guidance.annotations(rr, ev, vehicle, track)
        kwh = (a["energy_j"] / J_PER_KWH).round(SEGMENT_KWH_DECIMALS)
        fields = {"distance": a["distance_m"].round(SEGMENT_DECIMALS),
                  "duration": a["duration_s"].round(SEGMENT_DECIMALS),
                  "speed": a["speed_mps"].round(1), "weight": kwh, "energy": kwh}  # fmt: skip
        out["annotation"] = {k: fields[k].tolist() for k in shape.annotations}
    return out


def _route(legs: list[EvaluatedRoute], rr, vehicle: Vehicle, shape: _Shape) -> dict[str, Any]:
    parts = [_leg(ev, rr, vehicle, shape) for ev in legs]
    out: dict[str, Any] = {
        "distance": round(sum(p["distance"] for p in parts), M_DECIMALS),
        "duration": round(sum(p["duration"] for p in parts), S_DECIMALS),
        "weight": round(sum(p["weight"] for p in parts), KWH_DECIMALS),
        "weight_name": "energy",
        "legs": parts,
        "energy_kwh": round(sum(p["energy_kwh"] for p in parts), KWH_DECIMALS),
        "energy_full_kwh": round(sum(p["energy_full_kwh"] for p in parts), KWH_DECIMALS),
        "eco": all(ev.flags.get("eco", False) for ev in legs),
        "fastest": all(ev.flags.get("fastest", False) for ev in legs),
        "feasible": all(ev.feasible for ev in legs),
        "message": "; ".join(ev.message for ev in legs if ev.message),
    }
    if len(legs) == 1:
        out.update(battery_numbers(legs[0]))
    if shape.overview != "false":
        lonlat = np.concatenate([rr.path_lonlat(ev.edges, ev.start_offset_m, ev.end_offset_m)
                                 for ev in legs])  # fmt: skip
        out["geometry"] = _geometry(lonlat, shape.geometries, shape.overview)
    return out


ANNOTATIONS = ("distance", "duration", "speed", "weight", "energy")
"""``annotations=true`` gives all of these; OSRM's ``nodes``, ``datasources`` are ignored."""


def _annotations(value: str | None) -> tuple[str, ...]:
    if value in (None, "false"):
        return ()
    if value == "true":
        return ANNOTATIONS
    names = value.split(",")
    bad = [n for n in names if n not in (*ANNOTATIONS, "nodes", "datasources")]
    if bad:
        msg = (f"annotations must be true, false or a list of {', '.join(ANNOTATIONS)}, "
               f"got {', '.join(repr(b) for b in bad)}")  # fmt: skip
        raise OsrmError("InvalidOptions", msg)
    return tuple(n for n in ANNOTATIONS if n in names)


def _body(coords, vehicle: str | None, params: dict[str, str], k: int) -> dict[str, Any]:
    body: dict[str, Any] = {"origin": {"lon": coords[0][0], "lat": coords[0][1]},
                            "destination": {"lon": coords[1][0], "lat": coords[1][1]},
                            "k": k}  # fmt: skip
    if vehicle:
        body["vehicle"] = vehicle
    for name in OURS:
        if name in params:
            body[name] = params[name]
    return body


def _code(exc: InputError) -> str:
    """OSRM's code for one of our errors: a point off the network (or outside every
    region) is ``NoSegment``, no path ``NoRoute``, a bad option ``InvalidOptions``."""
    if exc.status_code == 404:
        if exc.field in ("origin", "destination", "region") and (
            "nearest drivable road" in exc.message or "inside any loaded region" in exc.message
            or "no region" in exc.message
        ):  # fmt: skip
            return "NoSegment"
        return "NoRoute"
    return "InvalidOptions"


def _gpx(rr, legs: list[EvaluatedRoute], snaps, vehicle: str) -> Response:
    """The eco route (its legs in order) as GPX 1.1: one track of the route's geometry with
    each point's height (the synthesized profile's, from the DEM), and the snapped points
    as waypoints (gpxpy writes it)."""
    import gpxpy.gpx

    gpx = gpxpy.gpx.GPX()
    gpx.creator = "ecoroute"
    total_kwh = sum(ev.energy_j for ev in legs) / J_PER_KWH
    track = gpxpy.gpx.GPXTrack(name="eco route", description=(
        f"{vehicle}: {total_kwh:.3f} kWh, {sum(ev.ttt_s for ev in legs) / 60:.1f} min, "
        f"{sum(ev.distance_m for ev in legs) / 1000:.2f} km"))  # fmt: skip
    gpx.tracks.append(track)
    for ev in legs:
        seg = gpxpy.gpx.GPXTrackSegment()
        track.segments.append(seg)
        for lon, lat, ele in route_heights(rr, ev).tolist():
            seg.points.append(gpxpy.gpx.GPXTrackPoint(round(lat, DEG_DECIMALS),
                                                      round(lon, DEG_DECIMALS),
                                                      elevation=round(ele, 1)))  # fmt: skip
    names = ["start", *(f"via {i}" for i in range(1, len(snaps) - 1)), "end"]
    for name, snap in zip(names, snaps, strict=True):
        point = gpxpy.gpx.GPXWaypoint(round(snap.lat, DEG_DECIMALS), round(snap.lon, DEG_DECIMALS),
                                      name=name)  # fmt: skip
        gpx.waypoints.append(point)
    headers = {"Content-Disposition": 'attachment; filename="eco-route.gpx"'}
    return Response(gpx.to_xml(version="1.1"), media_type="application/gpx+xml", headers=headers)


GEOMETRIES = ("polyline", "polyline6", "geojson")
OVERVIEWS = ("simplified", "full", "false")
FORMATS = ("json", "gpx", "geojson")


def query_param(name: str, description: str | None = None, **schema) -> dict[str, Any]:
    """An optional string query parameter for ``openapi_extra``: the OSRM options are
    documented there but read by the handlers themselves, so that a bad value gets OSRM's
    error shape rather than the service's own."""
    out: dict[str, Any] = {"name": name, "in": "query", "required": False,
                           "schema": {"type": "string", **schema}}  # fmt: skip
    if description:
        out["description"] = description
    return out


class OsrmErrorOut(BaseModel):
    code: str = Field(description="OSRM's error code: InvalidUrl, InvalidValue, TooBig, "
                      "InvalidOptions, NoSegment, NoRoute")  # fmt: skip
    message: str


@router.get(
    "/route/v1/{profile}/{coordinates}",
    summary="OSRM v5 route service, with energy (weight: kWh)",
    response_class=Response,
    responses={
        200: {
            "content": {
                "application/json": {"schema": {"type": "object"}},
                "application/gpx+xml": {"schema": {"type": "string"}},
                "application/geo+json": {"schema": {"type": "object"}},
            },
            "description": "OSRM's answer: code Ok, routes, waypoints",
        },
        400: {"model": OsrmErrorOut, "description": "OSRM's error shape (code, message)"},
        **COMMON_ERRORS,
    },
    openapi_extra={
        "parameters": [
            query_param("alternatives", pattern="^(true|false|[0-9])$"),
            query_param("geometries", enum=list(GEOMETRIES)),
            query_param("overview", enum=list(OVERVIEWS)),
            query_param("format", enum=list(FORMATS)),
            query_param("steps", enum=["false", "true"]),
            query_param("annotations", example="duration,distance,speed,energy"),
        ]
    },
)
def get_osrm_route(profile: str, coordinates: str, request: Request, regions: Regions) -> Response:
    """OSRM's ``/route/v1`` answered with our energy-ranked routes (module docstring says
    what is supported, ignored and added)."""
    params = dict(request.query_params)
    try:
        coords = _coordinates(coordinates)
        vehicle = _vehicle(profile)
        k = _alternatives(params.get("alternatives"), len(coords))
        shape = _Shape(
            _choice(params, "geometries", GEOMETRIES, "polyline"),
            _choice(params, "overview", OVERVIEWS, "simplified"),
            _choice(params, "steps", ("false", "true"), "false") == "true",
            _annotations(params.get("annotations")),
        )
        fmt = _choice(params, "format", FORMATS, "json")
        known = {"alternatives", "geometries", "overview", "steps", "format", "annotations"}
        unknown = sorted(set(params) - IGNORED - OURS - known)
        if unknown:
            raise OsrmError("InvalidOptions", f"unknown option(s): {', '.join(unknown)}")
        plans = []
        for a, b in itertools.pairwise(coords):
            try:
                req = RouteRequest.model_validate(_body([a, b], vehicle, params, k))
            except ValidationError as exc:
                err = exc.errors()[0]
                field = ".".join(str(x) for x in err["loc"])
                raise OsrmError("InvalidOptions", f"{field}: {err['msg']}") from exc
            plans.append(plan_route(req, regions, lambda region: region_router(request, region)))
    except OsrmError as exc:
        return _answer({"code": exc.code, "message": exc.message}, 400)
    except InputError as exc:
        return _answer({"code": _code(exc), "message": exc.message}, 400)
    rr = plans[0].router
    if fmt == "gpx":
        return _gpx(rr, [p.routes[0] for p in plans], [plans[0].origin] +
                    [p.destination for p in plans], plans[0].vehicle.name)  # fmt: skip
    if fmt == "geojson":  # every route a Feature, full geometry, figures as properties
        shape.geometries, shape.overview = "geojson", "full"
    vehicle_ = plans[0].vehicle
    if len(plans) == 1:
        routes = [_route([ev], rr, vehicle_, shape) for ev in plans[0].routes]
    else:  # legs joined: each pair's eco route
        routes = [_route([p.routes[0] for p in plans], rr, vehicle_, shape)]
    snaps = [plans[0].origin] + [p.destination for p in plans]
    waypoints = [{"location": [round(s.lon, DEG_DECIMALS), round(s.lat, DEG_DECIMALS)],
                  "distance": round(s.distance_m, M_DECIMALS), "name": _snap_name(rr, s)}
                 for s in snaps]  # fmt: skip
    if fmt == "geojson":
        return _feature_collection(routes, waypoints)
    body = {"code": "Ok", "routes": routes, "waypoints": waypoints}
    if params.get("skip_waypoints") == "true":  # OSRM's option: the answer without them
        del body["waypoints"]
    return _answer(body)


def _snap_name(rr, snap) -> str:
    """The street name (or road number) of the edge a point snapped to."""
    e = int(rr.region.edge_original[snap.edges[0]])
    name, ref = rr.region.edge_label(e)
    return name or ref


def _feature_collection(routes: list[dict], waypoints: list[dict]) -> Response:
    """The routes as a GeoJSON download: a LineString Feature each (its figures as
    properties, rank first), and the snapped points as Point Features."""
    features = [{"type": "Feature", "geometry": r.pop("geometry"),
                 "properties": {"rank": i + 1, **r}} for i, r in enumerate(routes)]  # fmt: skip
    names = ["start", *(f"via {i}" for i in range(1, len(waypoints) - 1)), "end"]
    features += [{"type": "Feature", "geometry": {"type": "Point", "coordinates": w["location"]},
                  "properties": {"waypoint": name, "snap_distance_m": w["distance"]}}
                 for name, w in zip(names, waypoints, strict=True)]  # fmt: skip
    raw = orjson.dumps({"type": "FeatureCollection", "features": features},
                       option=orjson.OPT_SERIALIZE_NUMPY)  # fmt: skip
    headers = {"Content-Disposition": 'attachment; filename="eco-routes.geojson"'}
    return Response(raw, media_type="application/geo+json", headers=headers)


MAX_NEAREST = 100
"""``number`` at most (OSRM's own limit is its server's)."""


@router.get(
    "/nearest/v1/{profile}/{coordinates}",
    summary="OSRM v5 nearest service: the roads nearest a point",
    response_class=Response,
    responses={
        200: {"content": {"application/json": {"schema": {"type": "object"}}},
              "description": "OSRM's answer: code Ok, waypoints nearest first"},
        400: {"model": OsrmErrorOut, "description": "OSRM's error shape (code, message)"},
        **COMMON_ERRORS,
    },
    openapi_extra={"parameters": [{**query_param("number"), "schema": {
        "type": "integer", "minimum": 1, "maximum": MAX_NEAREST}}]},
)  # fmt: skip
def get_osrm_nearest(profile: str, coordinates: str, request: Request, regions: Regions
                     ) -> Response:  # fmt: skip
    """OSRM's ``/nearest/v1``: the ``number`` roads nearest the point, each with its
    snapped ``location``, ``distance`` (m), street ``name`` and ``nodes`` (the OSM ids of
    the road's ends); the point's region is the one whose nearest road is nearest."""
    params = dict(request.query_params)
    try:
        _vehicle(profile)
        coords = _coordinates(coordinates, 1, "nearest", fewest=1)
        number = params.get("number", "1")
        if not number.isdigit() or not 1 <= int(number) <= MAX_NEAREST:
            msg = f"number must be a whole number from 1 to {MAX_NEAREST}, got {number!r}"
            raise OsrmError("InvalidOptions", msg)
        unknown = sorted(set(params) - IGNORED - {"number", "region"})
        if unknown:
            raise OsrmError("InvalidOptions", f"unknown option(s): {', '.join(unknown)}")
        lon, lat = coords[0]
        names = [params["region"]] if "region" in params else sorted(regions)
        found = []
        for name in names:
            if name not in regions:
                raise OsrmError("InvalidValue", f"unknown region {name!r}")
            rr = region_router(request, regions[name])
            if "region" in params or rr.contains(lon, lat):
                try:
                    found.append((rr, nearest(rr.index, lon, lat, int(number))))
                except SnapError as exc:
                    if "region" in params:
                        raise OsrmError("NoSegment", str(exc)) from exc
        if not found:
            msg = f"no road within {MAX_SNAP_M:g} m of {lon}, {lat} in any loaded region"
            raise OsrmError("NoSegment", msg)
    except OsrmError as exc:
        return _answer({"code": exc.code, "message": exc.message}, 400)
    rr, near = min(found, key=lambda f: f[1][0].distance_m)
    r = rr.region
    waypoints = []
    for n in near:
        name, ref = r.edge_label(n.edge)
        waypoints.append({"location": [round(n.lon, DEG_DECIMALS), round(n.lat, DEG_DECIMALS)],
                          "distance": round(n.distance_m, M_DECIMALS), "name": name or ref,
                          "nodes": [int(r.node_osmid[r.edge_u[n.edge]]),
                                    int(r.node_osmid[r.edge_v[n.edge]])]})  # fmt: skip
    return _answer({"code": "Ok", "waypoints": waypoints})


OSRM_SERVICES = ("route", "table", "nearest", "match", "trip", "tile")


other_services = APIRouter(tags=["osrm"])
"""OSRM's answer for its other services and versions: included after every other router,
so that it only takes what none of them matched."""


@other_services.get("/{service}/v{version:int}/{profile}/{coordinates}", include_in_schema=False)
def get_osrm_other(service: str, version: int, profile: str, coordinates: str) -> Response:
    """What OSRM answers for a service or version it does not have here (``match``,
    ``trip`` and ``tile`` are OSRM's but not ours; every one is at version 1)."""
    if service in OSRM_SERVICES and version != 1:
        return _answer({"code": "InvalidVersion", "message": f"version {version} of "
                        f"{service} is not supported: use v1"}, 400)  # fmt: skip
    return _answer({"code": "InvalidService", "message": f"service {service!r} is not "
                    "available: this server has route, table and nearest (v1)"}, 400)  # fmt: skip
