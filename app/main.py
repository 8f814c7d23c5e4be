"""The FastAPI application: ``app.main:app``.

Routers live in :mod:`app.api`, one module per resource; this module only
assembles them. Loaded state (regions, weight caches) is attached to
``app.state`` by :func:`create_app` and injected into handlers through
:mod:`app.api.deps`, never read from module globals.
"""

from __future__ import annotations

import threading

from fastapi import FastAPI

from app import __version__
from app.api import (
    basemap,
    energy,
    errors,
    health,
    page,
    profiles,
    regions,
    routes,
    synthesize,
    vehicles,
)
from app.settings import Settings


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the application.

    Parameters
    ----------
    settings
        Service settings (regions to load, data and cache directories). The
        default reads the environment (``ECOROUTE_*`` variables).
    """
    settings = settings or Settings.from_env()
    app = FastAPI(
        title="ecoroute",
        version=__version__,
        description=(
            "Eco-routing for battery electric vehicles: candidate routes ranked by "
            "predicted battery energy from stop-aware synthesized speed profiles."
        ),
    )
    app.state.settings = settings
    app.state.routers = {}  # per-region routing state, built on first use (api.deps)
    app.state.routers_lock = threading.Lock()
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
    )
    for router in routers:
        app.include_router(router)
    return app


app = create_app()
