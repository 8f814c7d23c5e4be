"""``GET /basemap``: the map page's basemap of a loaded region, as GeoJSON.

The features come from the region's own OSM extract (:mod:`app.graph.basemap`): no tile
server is needed. The gzipped file is built on first request, cached beside the graph
cache and kept in memory; it is sent gzipped to clients that accept it.
"""

from __future__ import annotations

import gzip
from typing import Annotated

from fastapi import APIRouter, Query, Request
from fastapi.responses import Response

from app.api.deps import Regions, region_by_name
from app.api.errors import COMMON_ERRORS, InputError, responses
from app.graph.basemap import load_basemap
from app.graph.regions import RegionSpec, default_cache_dir, get_region

router = APIRouter(tags=["map"])


@router.get(
    "/basemap",
    summary="Basemap of a region from its OSM extract (GeoJSON)",
    response_description=(
        "A FeatureCollection; each feature's `layer` is landuse, water, waterway, building, "
        "railway, road, place or label, and `class` its kind (road class, place kind, ...)"
    ),
    responses={
        200: {"content": {"application/geo+json": {"schema": {"type": "object"}}}},
        **responses(404),
        **COMMON_ERRORS,
    },
)
def get_basemap(
    request: Request,
    regions: Regions,
    region: Annotated[str, Query(description="region name, as listed by GET /regions")],
) -> Response:
    graph = region_by_name(regions, region)
    state = request.app.state
    with state.routers_lock:  # the app's lock for lazily built per-region state
        if not hasattr(state, "basemaps"):
            state.basemaps = {}
    cache = state.basemaps
    data = cache.get(region)
    if data is None:
        settings = state.settings
        try:
            try:
                spec = get_region(
                    region,
                    getattr(settings, "data_dir", None),
                    regions_file=getattr(settings, "regions_file", None),
                )
            except KeyError:  # a region built from files: its spec is kept with its cache
                if graph.meta.get("spec", {}).get("name") != region:
                    raise
                spec = RegionSpec.from_dict(graph.meta["spec"])
            data = load_basemap(spec, getattr(settings, "cache_dir", None) or default_cache_dir())
        except (KeyError, FileNotFoundError) as exc:
            msg = f"no OSM extract to draw region {region!r} from: {exc.args[0]}"
            raise InputError("region", msg, status_code=404, location="query") from exc
        cache[region] = data
    headers = {"Cache-Control": "max-age=3600", "Vary": "Accept-Encoding"}
    if "gzip" in request.headers.get("accept-encoding", ""):
        headers["Content-Encoding"] = "gzip"
        return Response(data, media_type="application/geo+json", headers=headers)
    return Response(gzip.decompress(data), media_type="application/geo+json", headers=headers)
