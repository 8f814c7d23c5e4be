"""``POST /route/profiles``: what the map page charts for each route of ``POST /route``.

``POST /route`` with ``"profile": true`` returns each route's raw samples on the 0.1 s
grid (time, distance, speed, acceleration, grade). A chart needs other things beside
the speed: the speed limit, the elevation and the cumulative energy (predictive and
full powertrain) against distance, and where on the map each sample is, at a few
hundred points per route. This endpoint takes the same request as ``POST /route``,
routes it the same way (the same routes in the same order: the search is
deterministic) and returns those series, thinned to ``max_points`` per route.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import orjson
from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse, Response
from pydantic import BaseModel, ConfigDict, Field

from app.api.deps import Regions, region_router
from app.api.errors import BODY_ERRORS, responses
from app.api.routes import RouteRequest, plan_route
from app.energy.evaluate import RunningTotals, profile_soc
from app.energy.vehicle import Vehicle
from app.profile import SpeedProfile
from app.routing.guidance import along_m
from app.routing.router import J_PER_KWH, EvaluatedRoute, RegionRouter
from app.routing.sections import cumulative_energy_j

router = APIRouter(tags=["routing"])


class ProfilesRequest(RouteRequest):
    max_points: int = Field(
        default=1500, ge=50, le=20_000, description="most samples returned per route"
    )


class RouteSeries(BaseModel):
    """One route's chart series, all against the distance ``x_m``. Fields may be added."""

    model_config = ConfigDict(extra="allow")

    rank: int
    signal_case: str = Field(description="the signal case the series are of (red or green)")
    case_weight: float = Field(description="that case's weight in the route's energies")
    samples: int = Field(description="samples of the full profile before thinning")
    x_m: list[float] = Field(description="distance from the origin, m")
    t_s: list[float] = Field(description="time from the origin, s")
    speed_kph: list[float] = Field(description="synthesized speed, km/h")
    limit_kph: list[float] = Field(description="speed limit of the edge under the sample, km/h")
    elevation_m: list[float] = Field(description="height above sea level, m (0 without DEM)")
    energy_kwh: list[float] = Field(description="cumulative predictive + accessory energy, kWh")
    energy_full_kwh: list[float] = Field(
        description="cumulative full-model terminal energy, accessory included, kWh"
    )
    lon: list[float] = Field(description="longitude of each sample, degrees")
    lat: list[float] = Field(description="latitude of each sample, degrees")
    soc_pct: list[float] | None = Field(
        default=None, description="with soc_start_pct: state of charge, % of the usable capacity"
    )
    soc_reserve_pct: float | None = Field(default=None, description="with soc_start_pct")


class RouteProfiles(BaseModel):
    model_config = ConfigDict(extra="allow")

    region: str
    vehicle: str
    signals: str
    routes: list[RouteSeries]


@router.post(
    "/route/profiles",
    summary="Chart series (speed, limit, elevation, cumulative energy) of each route",
    response_class=JSONResponse,
    response_model=RouteProfiles,
    responses={**responses(404), **BODY_ERRORS},
)
def post_route_profiles(req: ProfilesRequest, request: Request, regions: Regions) -> Response:
    """For each route ``POST /route`` returns for the same body, in the same order: against
    distance ``x_m``, the time ``t_s``, the synthesized speed and the edge's speed limit
    (km/h), the elevation (m above sea level; 0 without DEM), the cumulative energy
    ``energy_kwh`` (predictive + accessory, the ranking figure) and ``energy_full_kwh``
    (full powertrain at the terminals, accessory included), and ``lon``/``lat`` of each
    sample. With ``signals: expected`` on a route with signals, the series are those of
    the more likely signal case (``signal_case``, ``case_weight``); the route's energies
    are the weighted mean of both cases."""
    plan = plan_route(req, regions, lambda region: region_router(request, region))
    rr, vehicle, routes = plan.router, plan.vehicle, plan.routes
    body = {
        "region": rr.region.name,
        "vehicle": req.vehicle,
        "signals": req.signals,
        "routes": [
            {"rank": i + 1, **route_series(rr, ev, vehicle, req.signals, req.max_points)}
            for i, ev in enumerate(routes)
        ],
    }
    # orjson writes the numpy series directly (NaN, never expected, would become null).
    return Response(orjson.dumps(body, option=orjson.OPT_SERIALIZE_NUMPY),
                    media_type="application/json")  # fmt: skip


def route_series(
    rr: RegionRouter, ev: EvaluatedRoute, vehicle: Vehicle, signals: str, max_points: int
) -> dict[str, Any]:
    """The chart series of one evaluated route (see :func:`post_route_profiles`)."""
    cases = ev.cases
    weights = [w for w, _ in cases]
    k = int(np.argmax(weights))
    profile: SpeedProfile = cases[k][1]
    # Two cases only with signals="expected" on a route with a signal: red first, then
    # green (RegionRouter._signal_cases); one case is the requested assumption.
    case = ("red", "green")[k] if len(cases) == 2 else signals
    t = profile.t_s - profile.t_s[0]
    x = profile.x_m - profile.x_m[0]
    predictive_j = cumulative_energy_j(profile, vehicle) + vehicle.accessory_w * t
    totals = RunningTotals.of(profile, vehicle)
    full_j = totals.terminal_j
    idx = thin(profile.v_mps, max_points)
    lon, lat = along_line(np.asarray(rr.path_coordinates(ev.edges, ev.start_offset_m,
                                                         ev.end_offset_m)), x[idx])  # fmt: skip
    soc = {}
    if ev.battery is not None:  # the SoC of this case, from the route's start SoC
        soc_pct = profile_soc(profile, vehicle, ev.battery.soc_start_pct, ev.soc_resets,
                              totals=totals).soc_pct  # fmt: skip
        soc = {"soc_pct": soc_pct[idx], "soc_reserve_pct": ev.battery.soc_reserve_pct}
    return {
        "signal_case": case,
        "case_weight": float(weights[k]),
        "samples": len(t),
        "x_m": x[idx],
        "t_s": t[idx],
        "speed_kph": profile.v_mps[idx] * 3.6,
        "limit_kph": _limits_kph(rr, ev, x[idx]),
        "elevation_m": _start_elevation_m(rr, ev) + _elevation(profile)[idx],
        "energy_kwh": predictive_j[idx] / J_PER_KWH,
        "energy_full_kwh": full_j[idx] / J_PER_KWH,
        "lon": lon,
        "lat": lat,
        **soc,
    }


def route_heights(rr: RegionRouter, ev: EvaluatedRoute) -> np.ndarray:
    """(lon, lat, height m) of each vertex of a route's geometry: the height of its
    synthesized profile (the DEM along its edges) at the vertex's distance along it."""
    coords = np.asarray(rr.path_coordinates(ev.edges, ev.start_offset_m, ev.end_offset_m))
    profile = ev.profile
    x = profile.x_m - profile.x_m[0]
    h = _start_elevation_m(rr, ev) + _elevation(profile)
    s = along_m(coords)
    at = s / s[-1] * x[-1] if s[-1] > 0 else np.zeros_like(s)
    return np.column_stack((coords, np.interp(at, x, h)))


def thin(v_mps: np.ndarray, max_points: int) -> np.ndarray:
    """Indices of at most about ``max_points`` samples, evenly spaced in time, always with the
    first and last and every sample where the vehicle is at rest between moving ones
    (a stop's dip to zero must not be thinned away)."""
    n = len(v_mps)
    if n <= max_points:
        return np.arange(n)
    rest = v_mps <= 1e-6
    # First and last sample of each run at rest: where a stop begins and ends.
    edges = np.flatnonzero(np.diff(rest.astype(np.int8)) != 0)
    keep = np.concatenate((edges, edges + 1))
    keep = keep[rest[keep]]
    even = np.linspace(0, n - 1, max(2, max_points - keep.size)).round().astype(np.int64)
    return np.unique(np.concatenate((even, keep, [0, n - 1])))


def along_line(coords: np.ndarray, x_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """lon, lat at distances ``x_m`` along a lon/lat polyline, scaled so its end is at
    ``x_m[-1]`` (the profile's distance is the edges' length; the drawn geometry's
    great-circle length differs from it by rounding only)."""
    s = along_m(coords)
    total = float(x_m[-1]) if len(x_m) and x_m[-1] > 0 else 1.0
    at = x_m / total * s[-1]
    return np.interp(at, s, coords[:, 0]), np.interp(at, s, coords[:, 1])


def _edge_starts_m(rr: RegionRouter, ev: EvaluatedRoute) -> np.ndarray:
    """Distance along the route at which each of its edges begins (the first at 0)."""
    lengths = rr.region.edge_length_m[ev.edges].astype(np.float64)
    lengths[0] -= ev.start_offset_m
    return np.concatenate(([0.0], np.cumsum(lengths[:-1])))


def _limits_kph(rr: RegionRouter, ev: EvaluatedRoute, x_m: np.ndarray) -> np.ndarray:
    """The speed limit of the edge under each distance (the later edge at a boundary)."""
    i = np.searchsorted(_edge_starts_m(rr, ev), x_m, side="right") - 1
    return rr.region.edge_speed_kph[np.asarray(ev.edges)[np.clip(i, 0, len(ev.edges) - 1)]]


def _elevation(profile: SpeedProfile) -> np.ndarray:
    """Height above the start at each sample, m (integrated from the grade if absent)."""
    if profile.elevation_m is not None:
        return profile.elevation_m - profile.elevation_m[0]
    dx = np.diff(profile.x_m)
    g = 0.5 * (profile.grade[1:] + profile.grade[:-1])
    return np.concatenate(([0.0], np.cumsum(g * dx)))


def _start_elevation_m(rr: RegionRouter, ev: EvaluatedRoute) -> float:
    """Height of the route's start: its first edge's tail node (DEM) plus the climb of the
    edge's grade pieces up to the start offset."""
    r = rr.region
    e = ev.edges[0]
    h0 = float(r.node_elev_m[r.edge_u[e]])
    lo, hi = int(r.gp_ptr[e]), int(r.gp_ptr[e + 1])
    if hi == lo or ev.start_offset_m <= 0:
        return h0
    piece = float(r.edge_length_m[e]) / (hi - lo)
    start = r.gp_offset_m[lo:hi]
    covered = np.clip(ev.start_offset_m - start, 0.0, piece)
    return h0 + float(np.dot(r.gp_grade[lo:hi], covered))
