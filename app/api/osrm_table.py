"""The OSRM v5 table service, with energy: ``GET /table/v1/{profile}/{coordinates}``.

Matrices from sources to destinations, as OSRM gives them to fleet tools (VROOM,
OR-Tools scripts, routingpy's ``matrix``): ``durations`` (s) and ``distances`` (m), and
ours, ``energies`` (kWh), of each cell's eco route; ``null`` where no route joins the two
points, 0 from a point to itself. One many-to-many search per request
(:mod:`app.routing.table`), never one route query per cell.

Supported: 2–:data:`MAX_TABLE_COORDINATES` coordinates (OSRM's default
``--max-table-size`` is 100 too; more is ``TooBig``), ``sources`` and ``destinations``
(indices separated by ``;``, or ``all``), ``annotations`` (``duration``, the default,
``distance``, ``energy``, comma separated), the profile as in ``/route/v1`` (``driving``
or a catalogue vehicle) and our driver options (``max_accel``, ``signals``, ``p_red``,
``vehicle_limits``, ``payload_kg``, ``ambient_c``, ``region``). Added: ``energies``,
``weight_name: "energy"``, ``resynthesized`` (whether the cells are end-to-end figures or
the search's additive ones) and ``candidates_ranked`` (whether each cell is ``/route/v1``'s
first route: its k = 1 candidates ranked end to end). ``resynthesize=candidates`` ranks
them, ``true`` re-synthesizes each cell's eco path, ``false`` answers with the search's
figures, and ``auto`` (the default) is the first up to :data:`AUTO_CANDIDATES_MAX_S` of
driving in all, the second up to :data:`AUTO_RESYNTHESIS_MAX_S`, the third beyond.
Refused with ``InvalidOptions``: ``fallback_speed`` and ``scale_factor`` (no crow-fly
guesses and no scaled times: an unreachable cell stays ``null``). Ignored as in
``/route/v1``: ``radiuses``, ``bearings``, ``hints``, ``approaches``, ``exclude``,
``snapping``, ``generate_hints``, ``fallback_coordinate``; ``skip_waypoints=true`` leaves out
``sources`` and ``destinations``, as OSRM does.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
from fastapi import APIRouter, Request
from fastapi.responses import Response
from pydantic import ValidationError

from app import timing
from app.api.deps import Regions, region_router
from app.api.errors import COMMON_ERRORS, InputError
from app.api.osrm import (
    OURS,
    OsrmError,
    OsrmErrorOut,
    _answer,
    _body,
    _code,
    _coordinates,
    _snap_name,
    _vehicle,
    query_param,
)
from app.api.routes import (
    DEG_DECIMALS,
    KWH_DECIMALS,
    M_DECIMALS,
    S_DECIMALS,
    RouteRequest,
    route_options,
    trip_vehicle,
)
from app.routing.router import J_PER_KWH
from app.routing.snap import MAX_SNAP_M, SnapError
from app.routing.table import resynthesize, snapped_table

router = APIRouter(tags=["osrm"])

MAX_TABLE_COORDINATES = 100
"""Most coordinates of one table request (OSRM's default ``--max-table-size``)."""
AUTO_CANDIDATES_MAX_S = 2e7
"""``resynthesize=auto`` ranks ``/route/v1``'s candidates per cell when the table's routes
drive at most this long in all, s (docs/table.md: Andorra's 25 × 25, 4.8 · 10^5 s, in
0.1 s; the big region's 100 × 100, 9 · 10^7 s, in 15 s)."""
AUTO_RESYNTHESIS_MAX_S = 2e8
"""... and re-synthesizes the cells' eco paths up to this, s (the big region's 100 × 100 in
about 6 s); beyond, its cells are the search's additive figures."""
ANNOTATIONS = ("duration", "distance", "energy")
RESYNTHESIZE = ("auto", "true", "false", "candidates")
IGNORED = {"radiuses", "bearings", "hints", "approaches", "exclude", "snapping",
           "skip_waypoints", "generate_hints", "fallback_coordinate"}  # fmt: skip
REFUSED = {
    "fallback_speed": "fallback_speed is not supported: a cell no route reaches stays null "
    "(no crow-fly estimate)",
    "scale_factor": "scale_factor is not supported: durations are the routes' own",
}
TABLE_OPTIONS = {"sources", "destinations", "annotations", "resynthesize"}
TABLE_OURS = OURS - {"soc_start_pct", "soc_reserve_pct"}
"""/route/v1's options that change a table (the battery fields do not)."""
_INDEX = re.compile(r"^\d+$")
_INDICES_DOC = "coordinate indices separated by ';', or all (default)"


def _indices(params: dict[str, str], name: str, n: int) -> list[int]:
    """``sources`` / ``destinations``: ``all`` (the default) or indices separated by ``;``."""
    value = params.get(name, "all")
    if value == "all":
        return list(range(n))
    parts = value.split(";")
    if not all(_INDEX.match(p) for p in parts):
        msg = f"{name} must be all or coordinate indices separated by ';', got {value!r}"
        raise OsrmError("InvalidOptions", msg)
    out = [int(p) for p in parts]
    bad = [i for i in out if i >= n]
    if bad:
        msg = f"{name} index {bad[0]} is out of range: {n} coordinates, indices 0 to {n - 1}"
        raise OsrmError("InvalidOptions", msg)
    return out


def _annotations(params: dict[str, str]) -> list[str]:
    asked = params.get("annotations", "duration").split(",")
    bad = [a for a in asked if a not in ANNOTATIONS]
    if bad or not asked:
        msg = f"annotations must be among {', '.join(ANNOTATIONS)}, comma separated, got {bad[0]!r}"
        raise OsrmError("InvalidOptions", msg)
    return asked


def _options(params: dict[str, str], coords, vehicle: str | None) -> RouteRequest:
    """Our driver options, validated as ``/route/v1`` validates them."""
    try:
        return RouteRequest.model_validate(_body(coords[:2], vehicle, params, 1))
    except ValidationError as exc:
        err = exc.errors()[0]
        field = ".".join(str(x) for x in err["loc"])
        raise OsrmError("InvalidOptions", f"{field}: {err['msg']}") from exc


def _router_for(request: Request, regions, req: RouteRequest, coords):
    """The region holding every coordinate (``region`` if given, else the first loaded one
    whose extent contains them all)."""
    names = [req.region] if req.region else sorted(regions)
    if req.region and req.region not in regions:
        msg = f"no region {req.region!r} is loaded (loaded: {', '.join(sorted(regions))})"
        raise OsrmError("InvalidOptions", msg)
    for name in names:
        rr = region_router(request, regions[name])
        if req.region or all(rr.contains(lon, lat) for lon, lat in coords):
            return rr
    msg = ("the coordinates are not all inside one loaded region "
           f"(loaded: {', '.join(sorted(regions)) or 'none'})")  # fmt: skip
    raise OsrmError("NoSegment", msg)


def _snaps(rr, coords, indices: set[int]) -> dict[int, Any]:
    out = {}
    for i in sorted(indices):
        try:
            out[i] = rr.snap(*coords[i], max_distance_m=MAX_SNAP_M)
        except SnapError as exc:
            raise OsrmError("NoSegment", f"coordinate {i}: {exc}") from exc
    return out


def _matrix(values: np.ndarray, decimals: int) -> list[list[float | None]]:
    return [[None if not np.isfinite(x) else round(float(x), decimals) for x in row]
            for row in values]  # fmt: skip


def _waypoint(rr, s) -> dict[str, Any]:
    return {"location": [round(s.lon, DEG_DECIMALS), round(s.lat, DEG_DECIMALS)],
            "distance": round(s.distance_m, M_DECIMALS), "name": _snap_name(rr, s)}  # fmt: skip


@router.get(
    "/table/v1/{profile}/{coordinates}",
    summary="OSRM v5 table service, with energy (durations, distances, energies in kWh)",
    response_class=Response,
    responses={
        200: {
            "content": {"application/json": {"schema": {"type": "object"}}},
            "description": "OSRM's answer: code Ok, durations, distances, energies (kWh), "
            "sources, destinations",
        },
        400: {"model": OsrmErrorOut, "description": "OSRM's error shape (code, message)"},
        **COMMON_ERRORS,
    },
    openapi_extra={"parameters": [
        query_param("sources", _INDICES_DOC, pattern=r"^(all|\d+(;\d+)*)$"),
        query_param("destinations", _INDICES_DOC, pattern=r"^(all|\d+(;\d+)*)$"),
        query_param("annotations", "matrices returned: duration (default), distance, energy (kWh)",
                    pattern=r"^(duration|distance|energy)(,(duration|distance|energy))*$"),
        query_param("resynthesize", "cells as /route/v1's candidates ranked per cell "
                    "(candidates: its first route), their eco paths' end-to-end figures "
                    "(true), the search's additive ones (false), or by the table's driving in "
                    f"all (auto, default): candidates up to {AUTO_CANDIDATES_MAX_S:.0f} s, "
                    f"true up to {AUTO_RESYNTHESIS_MAX_S:.0f} s, false beyond",
                    enum=list(RESYNTHESIZE)),
    ]},
)  # fmt: skip
def get_osrm_table(profile: str, coordinates: str, request: Request, regions: Regions) -> Response:
    """OSRM's ``/table/v1`` with our eco routes' figures (module docstring: what is supported,
    refused, ignored and added)."""
    params = dict(request.query_params)
    try:
        coords = _coordinates(coordinates, MAX_TABLE_COORDINATES, "table")
        vehicle = _vehicle(profile)
        for name, why in REFUSED.items():
            if name in params:
                raise OsrmError("InvalidOptions", why)
        unknown = sorted(set(params) - IGNORED - TABLE_OURS - TABLE_OPTIONS)
        if unknown:
            raise OsrmError("InvalidOptions", f"unknown option(s): {', '.join(unknown)}")
        sources = _indices(params, "sources", len(coords))
        destinations = _indices(params, "destinations", len(coords))
        annotations = _annotations(params)
        mode = params.get("resynthesize", "auto")
        if mode not in RESYNTHESIZE:
            msg = f"resynthesize must be one of {', '.join(RESYNTHESIZE)}, got {mode!r}"
            raise OsrmError("InvalidOptions", msg)
        req = _options(params, coords, vehicle)
        rr = _router_for(request, regions, req, [coords[i] for i in sources + destinations])
        snaps = _snaps(rr, coords, set(sources) | set(destinations))
        trip = trip_vehicle(req)
        options = route_options(req, 1)
        with timing.span("weights"):
            bundle = rr.weights(trip, options)
        with timing.span("table"):
            st = snapped_table(rr, bundle, [snaps[i] for i in sources],
                               [snaps[j] for j in destinations])  # fmt: skip
        mode = chosen_mode(mode, float(np.nansum(st.time_s)))
        if mode != "false":
            with timing.span("synthesis"):
                ranked = bundle if mode == "candidates" else None
                st = resynthesize(rr, st, trip, options, bundle=ranked)
    except OsrmError as exc:
        return _answer({"code": exc.code, "message": exc.message}, 400)
    except InputError as exc:
        return _answer({"code": _code(exc), "message": exc.message}, 400)
    body: dict[str, Any] = {"code": "Ok"}
    if "duration" in annotations:
        body["durations"] = _matrix(st.time_s, S_DECIMALS)
    if "distance" in annotations:
        body["distances"] = _matrix(st.length_m, M_DECIMALS)
    if "energy" in annotations:
        body["energies"] = _matrix(st.energy_j / J_PER_KWH, KWH_DECIMALS)
    if params.get("skip_waypoints") != "true":  # OSRM's option: no sources, destinations
        body["sources"] = [_waypoint(rr, snaps[i]) for i in sources]
        body["destinations"] = [_waypoint(rr, snaps[j]) for j in destinations]
    body["weight_name"] = "energy"
    body["resynthesized"] = st.resynthesized
    body["candidates_ranked"] = st.ranked
    return _answer(body)


def chosen_mode(mode: str, drive_s: float) -> str:
    """What ``resynthesize=mode`` does for a table whose cells drive ``drive_s`` in all:
    ``auto`` ranks the candidates up to :data:`AUTO_CANDIDATES_MAX_S`, re-synthesizes the
    eco paths up to :data:`AUTO_RESYNTHESIS_MAX_S`, and answers additively beyond."""
    if mode != "auto":
        return mode
    if drive_s <= AUTO_CANDIDATES_MAX_S:
        return "candidates"
    return "true" if drive_s <= AUTO_RESYNTHESIS_MAX_S else "false"
