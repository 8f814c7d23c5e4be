"""A batch task on a worker: a chunk of pairs routed through the ``POST /route`` path.

One row is one request: its body is validated by the API's own ``RouteRequest`` and
planned by :func:`app.api.routes.plan_route`, the function the HTTP handler calls, so a
row gets the routes, numbers (rounded alike) and errors (the field named alike) that the
same request gets over HTTP. Each worker process loads the region once, from the
memory-mapped cache, on its first task (:func:`worker_router`); a task carries rows and a
:class:`Job`, never the graph.
"""

from __future__ import annotations

import atexit
import gc
import threading
from dataclasses import dataclass, field
from typing import Any

from pydantic import ValidationError

from app.batch.pairs import request_body
from app.memory import configure_heap

ROUTE_FIELDS = ("energy_kwh", "energy_full_kwh", "tractive_kwh", "ttt_s", "distance_m",
                "limited_s", "additive_energy_kwh", "additive_ttt_s", "eco", "fastest",
                "pareto", "feasible", "message", "soc_arrival_pct", "soc_min_pct", "reachable",
                "regen_lost_kwh")  # fmt: skip
"""Per-route numbers and flags of a result row, one list each, in rank order (the
fields of ``POST /route``'s routes of the same names; the battery's are null without a
start SoC)."""


@dataclass(frozen=True)
class Job:
    """What every task of a run shares: the region (a worker loads it by these names
    from its own cache; None: the worker's defaults), the command line's option defaults
    and whether to write geometries."""

    region: str
    cache_dir: str | None = None
    data_dir: str | None = None
    regions_file: str | None = None
    defaults: dict[str, Any] = field(default_factory=dict)
    geometry: bool = False


_routers: dict[tuple, Any] = {}
_routers_lock = threading.Lock()


def worker_router(job: Job):
    """This process's router of the job's region: loaded from the cache on first use
    (memory-mapped; sizes and checksums verified), then kept for every later task."""
    from app.graph import load_region
    from app.routing.router import RegionRouter

    key = (job.region, job.cache_dir, job.data_dir, job.regions_file)
    with _routers_lock:
        rr = _routers.get(key)
        if rr is None:
            region = load_region(job.region, cache_dir=job.cache_dir, data_dir=job.data_dir,
                                 regions_file=job.regions_file)  # fmt: skip
            if not _routers:
                atexit.register(_drop_routers)
                configure_heap()  # as a server's worker (app/memory.py)
            rr = _routers[key] = RegionRouter(region)
        return rr


def _drop_routers() -> None:
    # Close the regions' cache files before the interpreter tears its modules down (their
    # finalizers would run with `os` gone and print an ignored exception per worker).
    _routers.clear()
    gc.collect()


def warm(job: Job) -> dict[str, Any]:
    """Load the region on this worker before the first task (``Client.run``): its load
    error, if any, is the run's one error line rather than every row's."""
    rr = worker_router(job)
    return {"region": rr.region.name, "edges": int(rr.region.n_edges)}


def route_chunk(rows: list[dict[str, Any]], job: Job) -> list[dict[str, Any]]:
    """Result rows of ``rows``, one per row, in order; a row that fails carries its
    error and never stops the others."""
    rr = worker_router(job)
    regions = {rr.region.name: rr.source}
    return [route_row(row, rr, regions, job) for row in rows]


def route_row(row: dict[str, Any], rr, regions: dict, job: Job) -> dict[str, Any]:
    """One row's result: ``status`` 200 and its routes, or the status, field and message
    ``POST /route`` answers the same body with."""
    from app.api.errors import InputError
    from app.routing.router import InsufficientMemoryError

    try:
        return _routed(row, rr, regions, job)
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
        fields = ",".join(".".join(str(p) for p in e["loc"]) for e in errors)
        return error_row(row["id"], 422, fields, "; ".join(e["msg"] for e in errors))
    except InputError as exc:
        return error_row(row["id"], exc.status_code, exc.field, exc.message)
    except InsufficientMemoryError as exc:
        return error_row(row["id"], 503, "region", str(exc))
    except Exception as exc:  # a bug shows on its row; the run goes on
        return error_row(row["id"], 500, "", f"internal error ({type(exc).__name__}: {exc})")


def _routed(row: dict[str, Any], rr, regions: dict, job: Job) -> dict[str, Any]:
    from app.api.routes import (
        M_DECIMALS,
        PCT_DECIMALS,
        SUMMARY_PCT,
        RouteRequest,
        plan_route,
        route_numbers,
    )

    req = RouteRequest.model_validate(request_body(row, rr.region.name, job.defaults))
    plan = plan_route(req, regions, lambda _region: rr)
    numbers = [route_numbers(ev) for ev in plan.routes]
    out: dict[str, Any] = {
        "id": row["id"],
        "status": 200,
        "error": "",
        "error_field": "",
        "region": rr.region.name,
        "vehicle": req.vehicle,
        "signals": req.signals,
        "k": req.k,
        "n_routes": len(plan.routes),
        **{k: round(plan.summary[k], PCT_DECIMALS) for k in SUMMARY_PCT if k in plan.summary},
        "origin_snap_m": round(plan.origin.distance_m, M_DECIMALS),
        "destination_snap_m": round(plan.destination.distance_m, M_DECIMALS),
    }
    for name in ROUTE_FIELDS:
        out[name] = [n.get(name) for n in numbers]
    if job.geometry:
        out["geometry"] = [_wkt(rr, ev) for ev in plan.routes]
    return out


def _wkt(rr, ev) -> str:
    """A route's line as WKT, lon lat, to the API's 1e-6 degree."""
    import shapely

    from app.api.routes import DEG_DECIMALS

    coords = rr.path_lonlat(ev.edges, ev.start_offset_m, ev.end_offset_m)
    return shapely.to_wkt(shapely.linestrings(coords), rounding_precision=DEG_DECIMALS)


def error_row(row_id: Any, status: int, error_field: str, message: str) -> dict[str, Any]:
    """A result row without routes: what went wrong, and where."""
    return {"id": row_id, "status": status, "error": message or "error",
            "error_field": error_field, "n_routes": 0}  # fmt: skip
