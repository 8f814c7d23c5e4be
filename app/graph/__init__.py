"""The road graph: OSM + DEM -> eco graph arrays, cached per region in ``graph_cache/``.

Entry points: :func:`load_region` (load, building first if needed) and
:class:`RegionGraph` (the arrays the router searches). See docs/graph.md.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from app.graph.build import (
    MAX_ABS_GRADE,
    STOP_GIVE_WAY,
    STOP_KIND,
    STOP_NAMES,
    STOP_ROUNDABOUT,
    STOP_SIGNAL,
    STOP_STOP,
    STRUCT_BRIDGE,
    STRUCT_NONE,
    STRUCT_TUNNEL,
    STRUCTURE_NAMES,
)
from app.graph.region import RegionGraph
from app.graph.regions import (
    RegionSpec,
    all_regions,
    default_cache_dir,
    default_data_dir,
    get_region,
    region_from_files,
)
from app.graph.stops import STOP_NONE

__all__ = [
    "MAX_ABS_GRADE",
    "STOP_GIVE_WAY",
    "STOP_KIND",
    "STOP_NAMES",
    "STOP_NONE",
    "STOP_ROUNDABOUT",
    "STOP_SIGNAL",
    "STOP_STOP",
    "STRUCTURE_NAMES",
    "STRUCT_BRIDGE",
    "STRUCT_NONE",
    "STRUCT_TUNNEL",
    "RegionGraph",
    "RegionSpec",
    "all_regions",
    "default_cache_dir",
    "default_data_dir",
    "get_region",
    "load_region",
    "region_from_files",
]


def load_region(
    name_or_spec: str | RegionSpec,
    *,
    cache_dir: str | Path | None = None,
    data_dir: str | Path | None = None,
    regions_file: str | Path | None = None,
    rebuild: bool = False,
    verify: bool = True,
    progress: Any = None,
) -> RegionGraph:
    """Load a region from ``graph_cache/``, building it first if missing, stale or damaged.

    Parameters
    ----------
    name_or_spec
        A built-in or configured region name, a region built before into ``cache_dir``
        (e.g. by ``ecoroute build NAME --osm FILE``), or a :class:`RegionSpec`.
    cache_dir
        Cache folder (default ``$ECOROUTE_CACHE_DIR`` or ``<project>/graph_cache``).
    data_dir
        Data folder for built-in regions (default :func:`default_data_dir`).
    rebuild
        Build even when a valid cache entry exists.
    verify
        Check every array's SHA-256 on load (sizes are always checked).
    progress
        Optional callable taking a step description, called during a build.
    """
    from app.graph.cache import cached_regions, cached_spec, load_or_build

    cache = Path(cache_dir) if cache_dir else default_cache_dir()
    if isinstance(name_or_spec, RegionSpec):
        spec = name_or_spec
    else:
        try:
            spec = get_region(
                name_or_spec, Path(data_dir) if data_dir else None, regions_file=regions_file
            )
        except KeyError:
            # A region built from files (`ecoroute build NAME --osm ...`) is known by the
            # spec remembered with its cache.
            spec = cached_spec(cache, name_or_spec)
            if spec is None:
                configured = all_regions(Path(data_dir) if data_dir else None, regions_file)
                known = sorted(set(configured) | set(cached_regions(cache)))
                msg = (f"unknown region {name_or_spec!r}; servable: {', '.join(known)} (built-in, "
                       f"configured, or built in {cache}); build a new one with `ecoroute "
                       f"build {name_or_spec} --osm FILE [--dem FILE] --country CC`")  # fmt: skip
                raise KeyError(msg) from None
    return load_or_build(spec, cache, rebuild=rebuild, verify=verify, progress=progress)
