"""The FastAPI application: ``app.main:app``.

Routers live in :mod:`app.api`, one module per resource; this module only
assembles them with the middlewares (:mod:`app.api.middleware`: request ids, timings,
access log, metrics, gzip, limits; CORS) and the offline docs. Loaded state (regions, weight caches)
is attached to ``app.state`` at start-up (:mod:`app.api.loading`) and injected into
handlers through :mod:`app.api.deps`, never read from module globals.
"""

from __future__ import annotations

import faulthandler
import logging
import threading
import time
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware

from app import __version__
from app.api import (
    basemap,
    docs,
    energy,
    errors,
    health,
    loading,
    logs,
    osrm,
    osrm_table,
    page,
    profiles,
    regions,
    routes,
    synthesize,
    vehicles,
)
from app.api.middleware import Gzip, Limits, RequestContext
from app.memory import configure_heap
from app.routing.alternatives import warm_up as warm_up_routing
from app.routing.hierarchy import warm_up as warm_up_hierarchy
from app.routing.table import warm_up as warm_up_table
from app.settings import Settings
from app.synthesis.capping import warm_up

log = logging.getLogger("ecoroute.service")


@asynccontextmanager
async def lifespan(app: FastAPI) -> AsyncIterator[None]:
    """Log the effective settings, load the configured regions, start warming them."""
    settings: Settings = app.state.settings
    # A fatal signal (a SIGBUS from a mapped cache file truncated mid-read) still leaves
    # a traceback in the log.
    faulthandler.enable()
    configure_heap()  # before the region's arrays: large ones unmapped when freed
    log.info("starting", extra={"version": __version__, "settings": settings.public()})
    # The synthesis kernels compile (~15 s of CPU) the first time on a machine, else load
    # from numba's cache: before serving, so that no request waits for it.
    t0 = time.perf_counter()
    warm_up()
    warm_up_routing()
    warm_up_hierarchy()
    warm_up_table()
    log.info("synthesis kernels ready", extra={"seconds": round(time.perf_counter() - t0, 2)})
    if not hasattr(app.state, "regions"):
        app.state.regions = loading.load_configured_regions(app)
    log.info(
        "regions",
        extra={"loaded": sorted(app.state.regions), "refused": dict(app.state.refused)},
    )
    loading.watch_caches(app)
    loading.start_warming(app)
    yield


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the application.

    Parameters
    ----------
    settings
        Service settings (regions to load, directories, limits). The default reads the
        environment (``ECOROUTE_*`` variables) and the settings file (:mod:`app.settings`).
    """
    settings = settings or Settings.from_env()
    logs.configure(settings.log_level)
    app = FastAPI(
        title="ecoroute",
        version=__version__,
        description=(
            "Eco-routing for battery electric vehicles: candidate routes ranked by "
            "predicted battery energy from stop-aware synthesized speed profiles.\n\n"
            'Every error has one shape, `{"detail": [{"loc", "msg", "type"}]}`, '
            "whose `loc` names the field."
        ),
        docs_url=None,
        redoc_url=None,
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.routers = {}  # per-region routing state, built on first use (api.deps)
    app.state.routers_lock = threading.Lock()
    app.state.refused = {}
    app.state.warm = {}
    app.state.warm_errors = {}
    app.state.max_edge_features = settings.max_edge_features
    errors.install(app)
    routers = (
        health.router,
        synthesize.router,
        regions.router,
        vehicles.router,
        energy.router,
        routes.router,
        page.router,
        basemap.router,
        profiles.router,
        osrm.router,
        osrm_table.router,
        osrm.other_services,  # last: OSRM's answer for what no router above matched
    )
    for router in routers:
        app.include_router(router)
    docs.install(app)
    # Added innermost first: Limits inside CORS (its 413/503/504 carry CORS headers), Gzip
    # outside both (Limits bounds the answer's own size, whatever the client accepts),
    # RequestContext outermost (ids, timings, metrics and the access log see every answer).
    app.add_middleware(Limits, settings=settings)
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=list(settings.cors_origins),
            allow_methods=["GET", "POST"],
            allow_headers=["*"],
            expose_headers=["X-Request-ID", "Retry-After"],
            max_age=600,
        )
    app.add_middleware(Gzip)
    app.add_middleware(RequestContext, log_requests=settings.access_log)
    return app


app = create_app()
