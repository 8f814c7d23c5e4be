"""A RouteE Compass dataset of a region's road network, built offline, and a Compass app on it.

``python -m benchmarks.compass_andorra [REGION] [--force]`` writes
``graph_cache/compass-REGION/`` (default ``andorra``) and runs one energy-optimal query;
``benchmarks/bench_latency.py`` calls :func:`compass_app` and times queries against it.

The network is the one ``ecoroute`` routes on: the road edges of the project's own build
of the region (``load_region``: the same OSM file, its drive filter, simplification,
largest strongly connected component, and speed limits, tagged or imputed). They are handed
to Compass as an osmnx graph, through Compass's own dataset writer
(``generate_compass_dataset``, phases GRAPH and CONFIG: vertices, edges, geometries, speeds,
headings). The steps that would download are done with local files instead:

- grades: Compass's ``add_grade_to_graph`` fetches USGS tiles (US only); here the same two
  osmnx calls it makes (``add_node_elevations_raster``, ``add_edge_grades``) read the
  region's own SRTM tiles (for Andorra ``dem/N42E001.hgt.zip``);
- powertrain: the 2017 Chevrolet Bolt RouteE Powertrain model and vehicle file that ship
  inside the ``nrel-routee-compass`` wheel, and its default energy configuration
  (``osm_default_energy.toml``) with the vehicle list cut to that one model.

Compass drops parallel edges (it keeps an osmnx edge key of 0 only), as its writer does on
any osmnx graph: 31 of the default (2021) Andorra's 4 078 road edges (14 of 2 785 on
the 2013 extract).

The 0.19.5 wheel on PyPI references three C23 ``strtol`` symbols of glibc >= 2.38
(``__isoc23_strtol`` and kin). On an older glibc (Debian 12 has 2.36) its import fails; then
:func:`import_compass` compiles a three-line forwarding library with ``cc`` into the cache
and loads it first (``RTLD_GLOBAL``). The C23 functions differ from the classic ones only
in also accepting a ``0b`` prefix for base 0 or 2, which Compass's number parsing never
meets.
"""

from __future__ import annotations

import ctypes
import importlib.resources
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

VEHICLE_MODEL = "2017_CHEVROLET_Bolt"
CONFIG_FILE = "osm_default_energy.toml"
# Compass's energy-optimal objective: only the trip's electric energy counts.
ENERGY_WEIGHTS = {"trip_distance": 0.0, "trip_time": 0.0, "trip_energy_electric": 1.0}

_SHIM_C = """#include <stdlib.h>
long __isoc23_strtol(const char *s, char **e, int b) { return strtol(s, e, b); }
long long __isoc23_strtoll(const char *s, char **e, int b) { return strtoll(s, e, b); }
unsigned long long __isoc23_strtoull(const char *s, char **e, int b) { return strtoull(s, e, b); }
"""


def _cache_dir() -> Path:
    from app.graph.regions import default_cache_dir

    return default_cache_dir()


def import_compass() -> Any:
    """``nrel.routee.compass.CompassApp``, loading the glibc shim first when the wheel needs
    it (module docstring)."""
    try:
        from nrel.routee.compass import CompassApp
    except ImportError as exc:
        if "__isoc23_" not in str(exc):
            msg = (
                "RouteE Compass is not installed: pip install -e '.[bench]' "
                "(nrel-routee-compass 0.19.5)"
            )
            raise ImportError(msg) from exc
        shim = _cache_dir() / "compass-glibc-shim" / "libisoc23.so"
        if not shim.is_file():
            shim.parent.mkdir(parents=True, exist_ok=True)
            src = shim.with_suffix(".c")
            src.write_text(_SHIM_C)
            subprocess.run(["cc", "-shared", "-fPIC", "-O2", "-o", str(shim), str(src)], check=True)
        ctypes.CDLL(str(shim), mode=ctypes.RTLD_GLOBAL)
        for name in [m for m in sys.modules if m.startswith("nrel.routee.compass")]:
            del sys.modules[name]  # the failed import left a half-initialised package
        from nrel.routee.compass import CompassApp
    return CompassApp


def _osmnx_graph(region: Any) -> Any:
    """The region's road edges as an osmnx MultiDiGraph (lon/lat, metres, km/h tags)."""
    import networkx as nx
    from shapely.geometry import LineString

    n_road = region.n_road_edges
    names = region.highway_names
    G = nx.MultiDiGraph(crs="epsg:4326")
    G.add_nodes_from(
        (int(i), {"x": float(x), "y": float(y)})
        for i, (x, y) in enumerate(zip(region.node_lon, region.node_lat, strict=True))
    )
    ptr = region.geom_ptr
    for e in range(n_road):
        a, b = int(ptr[e]), int(ptr[e + 1])
        coords = np.column_stack([region.geom_lon[a:b], region.geom_lat[a:b]])
        G.add_edge(
            int(region.edge_u[e]),
            int(region.edge_v[e]),
            key=int(region.edge_key[e]),
            osmid=int(region.edge_osmid[e]),
            length=float(region.edge_length_m[e]),
            highway=names[int(region.edge_highway[e])],
            # The speed ecoroute drives (tagged or imputed by its rules), as a maxspeed tag,
            # so that osmnx's add_edge_speeds (run by Compass's writer) keeps it.
            maxspeed=f"{float(region.edge_speed_kph[e]):.2f}",
            geometry=LineString(coords),
        )
    return G


def build_dataset(region_name: str = "andorra", *, force: bool = False) -> Path:
    """Write the Compass dataset of ``region_name`` into ``graph_cache/compass-NAME/``
    (module docstring) and return the path of its configuration file."""
    import osmnx as ox
    import tomlkit

    from app.graph import load_region
    from app.graph.dem import _gdal_path
    from app.graph.regions import get_region

    out = _cache_dir() / f"compass-{region_name}"
    config = out / CONFIG_FILE
    region = load_region(region_name)
    # The dataset follows the region's build (its cache key): one made from an older
    # build of the name (the 2013 `andorra`) is rebuilt, never compared against.
    if config.is_file() and not force and _built_key(out) == region.meta.get("key"):
        return config
    import_compass()  # fail early, before the work, if Compass cannot load
    from nrel.routee.compass.io.generate_dataset import (
        GeneratePipelinePhase,
        generate_compass_dataset,
    )

    spec = get_region(region_name)
    if not spec.dem_files:
        msg = f"region {region_name!r} has no DEM file: Compass's energy model needs grades"
        raise ValueError(msg)
    G = _osmnx_graph(region)
    rasters = [_gdal_path(p) for p in spec.dem_files]
    G = ox.add_node_elevations_raster(G, rasters[0] if len(rasters) == 1 else rasters, cpus=1)
    G = ox.add_edge_grades(G)

    if out.exists():
        shutil.rmtree(out)
    written: dict[str, int] = {}

    def write_grades(params: Any) -> None:
        # The edges' grades (rise / length, decimal) in the writer's edge order.
        params.edges.grade.to_csv(
            params.output_directory / "edges-grade-enumerated.txt.gz", index=False, header=False
        )
        written["edges"] = len(params.edges)
        written["vertices"] = len(params.vertices)

    generate_compass_dataset(
        G,
        out,
        phases=[GeneratePipelinePhase.GRAPH, GeneratePipelinePhase.CONFIG],
        hooks=[write_grades],
    )

    resources = importlib.resources.files("nrel.routee.compass.resources")
    vehicle = json.loads((resources / "vehicles" / f"{VEHICLE_MODEL}.json").read_text())
    (out / "vehicles").mkdir()
    (out / "vehicles" / f"{VEHICLE_MODEL}.json").write_text(json.dumps(vehicle, indent=2))
    (out / "models").mkdir()
    model = Path(vehicle["model_input_file"]).name
    (out / "models" / model).write_bytes((resources / "models" / model).read_bytes())
    doc = tomlkit.parse((resources / CONFIG_FILE).read_text())
    for m in doc["search"]["traversal"]["models"]:
        if m.get("type") == "energy":
            m["vehicle_input_files"] = [f"vehicles/{VEHICLE_MODEL}.json"]
    config.write_text(tomlkit.dumps(doc))
    built = {"region": region_name, "key": region.meta.get("key"), **written}
    (out / "built.json").write_text(json.dumps(built))
    return config


def _built_key(out: Path) -> str | None:
    """The region cache key a dataset was written from (None: unknown, an older writer)."""
    try:
        return json.loads((out / "built.json").read_text()).get("key")
    except (OSError, ValueError):
        return None


def compass_app(region_name: str = "andorra", *, parallelism: int = 1) -> Any:
    """A CompassApp on the region's dataset (built first if missing)."""
    config = build_dataset(region_name)
    return import_compass().from_config_file(config, parallelism=parallelism)


def energy_query(origin: tuple[float, float], destination: tuple[float, float]) -> dict:
    """Compass's energy-optimal query between two (lon, lat) points, for the Bolt."""
    return {
        "origin_x": origin[0],
        "origin_y": origin[1],
        "destination_x": destination[0],
        "destination_y": destination[1],
        "model_name": VEHICLE_MODEL,
        "weights": ENERGY_WEIGHTS,
    }


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    names = [a for a in argv if not a.startswith("-")]
    name = names[0] if names else "andorra"
    t = time.perf_counter()
    config = build_dataset(name, force="--force" in argv)
    print(f"dataset {config.parent} ({time.perf_counter() - t:.1f} s)")
    t = time.perf_counter()
    app = compass_app(name)
    print(f"CompassApp loaded in {time.perf_counter() - t:.1f} s")
    from app.graph import load_region

    r = load_region(name)
    a, b = 0, r.n_nodes // 2
    q = energy_query(
        (float(r.node_lon[a]), float(r.node_lat[a])), (float(r.node_lon[b]), float(r.node_lat[b]))
    )
    res = app.run(q)
    if "error" in res:
        print("query failed:", res["error"])
    else:
        print("result keys:", sorted(res))
        print(json.dumps(res.get("route", {}).get("traversal_summary"), indent=1, default=str))


if __name__ == "__main__":
    main()
