"""``GET /map``: the map page, ``GET /map/lrm``: Leaflet Routing Machine and
``GET /map/maplibre``: MapLibre GL Directions on our OSRM route service, their scripts and
styles under ``/static/``, ``/favicon.ico``; ``GET /`` redirects to the map page.

Everything the page loads is served from the package (``app/api/static``; the map and
chart libraries are vendored from npm into ``static/vendor`` by ``scripts/vendor-js.sh``),
so it works offline and loads nothing from a CDN. The optional OpenStreetMap raster
layer, off by default, is the only thing a browser would fetch from elsewhere.
"""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter
from fastapi.responses import FileResponse, HTMLResponse, RedirectResponse

from app.api.errors import InputError

router = APIRouter(tags=["map"])
STATIC = Path(__file__).with_name("static")
PAGE = STATIC / "map.html"
LRM_PAGE = STATIC / "lrm.html"
MAPLIBRE_PAGE = STATIC / "maplibre.html"
MEDIA_TYPES = {
    ".js": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".png": "image/png",
    ".ico": "image/x-icon",
    ".json": "application/json",
    ".txt": "text/plain; charset=utf-8",
    ".html": "text/html; charset=utf-8",
}
NO_CACHE = {"Cache-Control": "no-cache"}  # revalidate (ETag) so an upgrade is seen at once


@router.get("/map", response_class=HTMLResponse, summary="Map page: route, compare, inspect")
def map_page() -> FileResponse:
    return FileResponse(PAGE, media_type=MEDIA_TYPES[".html"], headers=NO_CACHE)


@router.get(
    "/map/lrm",
    response_class=HTMLResponse,
    summary="Leaflet Routing Machine on /route/v1: our routes in a third-party OSRM client",
)
def lrm_page() -> FileResponse:
    """Leaflet Routing Machine's own OSRM router pointed at ``GET /route/v1`` (``?o=lat,lon
    &d=lat,lon&vehicle=`` and our options as query parameters; docs/frontends.md)."""
    return FileResponse(LRM_PAGE, media_type=MEDIA_TYPES[".html"], headers=NO_CACHE)


@router.get(
    "/map/maplibre",
    response_class=HTMLResponse,
    summary="MapLibre GL Directions on /route/v1: our routes in a WebGL OSRM client",
)
def maplibre_page() -> FileResponse:
    """MapLibre GL Directions pointed at ``GET /route/v1`` on a MapLibre GL JS map of the
    region's ``/basemap`` (needs WebGL; ``?o=lat,lon&d=lat,lon&vehicle=`` and our options as
    query parameters; docs/frontends.md)."""
    return FileResponse(MAPLIBRE_PAGE, media_type=MEDIA_TYPES[".html"], headers=NO_CACHE)


@router.get("/static/{path:path}", include_in_schema=False)
def static_file(path: str) -> FileResponse:
    """A file of ``app/api/static`` (never one outside it)."""
    root = STATIC.resolve()
    target = (root / path).resolve()
    if root not in target.parents or not target.is_file() or target.suffix not in MEDIA_TYPES:
        raise InputError("path", f"no static file {path!r}", status_code=404, location="path")
    return FileResponse(target, media_type=MEDIA_TYPES[target.suffix], headers=NO_CACHE)


@router.get("/favicon.ico", include_in_schema=False)
def favicon() -> FileResponse:
    return FileResponse(STATIC / "favicon.ico", media_type=MEDIA_TYPES[".ico"])


@router.get("/", include_in_schema=False)
def root() -> RedirectResponse:
    return RedirectResponse("/map")
