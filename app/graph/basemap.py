"""The map page's basemap, drawn from the region's own OSM extract.

No tile server is reachable where the service runs, so the page draws the region from
the same files the road graph is built from: land use, water, waterways, buildings,
every road by class (footpaths and tracks too) with its name, place names, and road-name
label lines (the named ways of one name merged end to end, oriented west to east so text
along them reads upright). One GeoJSON FeatureCollection per region; each feature's
``layer`` property says which of these it is and ``class`` how to style it.

Read with pyosmium (areas assembled from closed ways and multipolygon relations by its
area handler), simplified with shapely to about a metre, coordinates rounded to 1e-6°
(0.1 m). Built once per set of input files and cached gzipped in
``<cache>/basemap/<region>.<key16>.json.gz`` (written to a temporary file and renamed,
so a reader never sees half a file).
"""

from __future__ import annotations

import gzip
import hashlib
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import orjson
import shapely
from filelock import FileLock

from app.graph.regions import RegionSpec

BASEMAP_VERSION = 3
"""Bump when the features change: the cache key includes it."""

SIMPLIFY_DEG = 1e-5
"""Douglas-Peucker tolerance of drawn geometry, degrees (~1 m)."""
LABEL_SIMPLIFY_DEG = 8e-5
"""Label lines are smoothed harder (~8 m): text set along every bend of a road zigzags."""
MIN_LABEL_M = 60.0
"""Shorter merged runs of a named road get no label line (no zoom fits a name on them)."""

ROAD_CLASS = {
    "motorway": "motorway", "motorway_link": "motorway",
    "trunk": "trunk", "trunk_link": "trunk",
    "primary": "primary", "primary_link": "primary",
    "secondary": "secondary", "secondary_link": "secondary",
    "tertiary": "tertiary", "tertiary_link": "tertiary",
    "unclassified": "minor", "residential": "minor", "living_street": "minor", "road": "minor",
    "busway": "minor",
    "service": "service",
    "track": "track",
    "pedestrian": "path", "footway": "path", "path": "path", "steps": "path",
    "cycleway": "path", "bridleway": "path",
}  # fmt: skip
"""OSM ``highway`` value -> the drawn road class (others, e.g. ``construction``, are left out)."""

ROAD_ORDER = ("path", "track", "service", "minor", "tertiary", "secondary", "primary",
              "trunk", "motorway")  # fmt: skip
"""Draw order of road classes: major roads are drawn last, on top."""

LANDUSE_CLASS = {
    ("landuse", "forest"): "forest", ("natural", "wood"): "forest",
    ("landuse", "residential"): "residential",
    ("landuse", "commercial"): "commercial", ("landuse", "retail"): "commercial",
    ("landuse", "industrial"): "industrial", ("landuse", "quarry"): "industrial",
    ("landuse", "construction"): "industrial", ("landuse", "railway"): "industrial",
    ("landuse", "farmland"): "farmland", ("landuse", "farm"): "farmland",
    ("landuse", "farmyard"): "farmland", ("landuse", "orchard"): "farmland",
    ("landuse", "vineyard"): "farmland", ("landuse", "allotments"): "farmland",
    ("landuse", "meadow"): "grass", ("landuse", "grass"): "grass",
    ("landuse", "village_green"): "grass", ("landuse", "recreation_ground"): "park",
    ("natural", "grassland"): "grass", ("natural", "heath"): "grass",
    ("natural", "scrub"): "grass",
    ("leisure", "park"): "park", ("leisure", "garden"): "park", ("leisure", "pitch"): "park",
    ("leisure", "golf_course"): "park", ("leisure", "stadium"): "park",
    ("landuse", "cemetery"): "cemetery",
    ("natural", "rock"): "rock", ("natural", "bare_rock"): "rock", ("natural", "scree"): "rock",
    ("natural", "wetland"): "wetland", ("natural", "beach"): "beach",
    ("natural", "sand"): "beach",
}  # fmt: skip
"""(key, value) -> land-use class; the first matching key of an area wins."""

WATER_AREA = {("natural", "water"), ("waterway", "riverbank"), ("landuse", "reservoir"),
              ("landuse", "basin"), ("waterway", "dock")}  # fmt: skip
WATERWAY_CLASS = {"river": "river", "canal": "river", "stream": "stream", "ditch": "stream",
                  "drain": "stream"}  # fmt: skip
PLACE_CLASS = ("city", "town", "village", "suburb", "hamlet", "neighbourhood", "locality")
"""Place kinds that get a name on the map, largest first."""


def basemap_key(spec: RegionSpec) -> str:
    """Hash of the input files' contents and :data:`BASEMAP_VERSION`."""
    h = hashlib.sha256(f"ecoroute-basemap|{BASEMAP_VERSION}|".encode())
    h.update(spec.input_digest().encode())
    return h.hexdigest()


def load_basemap(spec: RegionSpec, cache_dir: Path) -> bytes:
    """The region's basemap as gzipped GeoJSON bytes, built first if not cached.

    ``ecoroute build`` writes it beside the region's graph. A cache that cannot be written
    (a read-only volume) still serves: the basemap is built in memory and not kept.
    Raises FileNotFoundError (naming the files) when the region's OSM extract is missing.
    """
    missing = [p for p in spec.osm_files if not p.is_file()]
    if missing:
        msg = f"region {spec.name!r}: OSM extract not found: {', '.join(map(str, missing))}"
        raise FileNotFoundError(msg)
    folder = Path(cache_dir) / "basemap"
    path = folder / f"{spec.name}.{basemap_key(spec)[:16]}.json.gz"
    if path.is_file():
        return path.read_bytes()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        lock = FileLock(str(folder / f"{spec.name}.lock"), timeout=600)
        lock.acquire()
    except OSError:  # read-only: build it for this process only
        return _compressed(spec)
    try:
        if path.is_file():  # another builder finished while this one waited
            return path.read_bytes()
        data = _compressed(spec)
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".tmp-{spec.name}-", dir=folder)
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)
        except OSError:  # full or read-only since: serve it unkept
            return data
        for old in folder.glob(f"{spec.name}.*.json.gz"):
            if old != path:
                old.unlink(missing_ok=True)
        return data
    finally:
        lock.release()


def _compressed(spec: RegionSpec) -> bytes:
    return gzip.compress(orjson.dumps(build_basemap(spec)), compresslevel=6, mtime=0)


def build_basemap(spec: RegionSpec) -> dict[str, Any]:
    """Read ``spec``'s OSM files into the basemap FeatureCollection (see the module doc)."""
    import osmium

    wkb = osmium.geom.WKBFactory()
    areas: list[tuple[float, dict[str, Any], Any]] = []  # (area, properties, geometry)
    lines: list[tuple[int, dict[str, Any], Any]] = []  # (draw rank, properties, geometry)
    places: list[dict[str, Any]] = []
    named: dict[str, list[Any]] = {}
    for path in spec.osm_files:
        fp = osmium.FileProcessor(str(path)).with_locations().with_areas()
        for obj in fp:
            if obj.is_area():
                props = _area_properties(obj.tags)
                if props is not None:
                    geom = _geometry(wkb.create_multipolygon, obj)
                    if geom is not None and not geom.is_empty:
                        areas.append((float(geom.area), props, geom))
            elif obj.is_way():
                line = _line_properties(obj.tags)
                if line is None:
                    continue
                geom = _geometry(wkb.create_linestring, obj)
                if geom is None:
                    continue
                rank, props = line
                lines.append((rank, props, geom))
                if props["layer"] == "road" and props["name"]:
                    named.setdefault(props["name"], []).append(geom)
            elif obj.is_node() and "place" in obj.tags and "name" in obj.tags:
                kind = obj.tags["place"]
                if kind in PLACE_CLASS and obj.location.valid():
                    places.append({
                        "type": "Feature",
                        "geometry": {"type": "Point", "coordinates": _round(
                            [obj.location.lon, obj.location.lat])},
                        "properties": {"layer": "place", "class": kind,
                                       "name": obj.tags["name"]},
                    })  # fmt: skip
    features: list[dict[str, Any]] = []
    # Areas: water above land use, each largest first so small areas stay visible on top.
    areas.sort(key=lambda a: (a[1]["layer"] == "building", a[1]["layer"] == "water", -a[0]))
    for _, props, geom in areas:
        features.append(_feature(shapely.simplify(geom, SIMPLIFY_DEG), props))
    lines.sort(key=lambda x: x[0])
    for _, props, geom in lines:
        features.append(_feature(shapely.simplify(geom, SIMPLIFY_DEG), props))
    places.sort(key=lambda f: PLACE_CLASS.index(f["properties"]["class"]))
    features.extend(places)
    features.extend(_labels(named))
    return {"type": "FeatureCollection", "region": spec.name, "features": features}


def _geometry(make: Any, obj: Any) -> Any:
    """A shapely geometry from pyosmium's WKB, or None when the extract lacks a node of it
    (ways clipped at the extract's border) or the geometry is degenerate."""
    import osmium

    try:
        return shapely.from_wkb(make(obj))
    except (RuntimeError, osmium.InvalidLocationError):
        return None


def _area_properties(tags: Any) -> dict[str, Any] | None:
    if "building" in tags and tags["building"] != "no":
        return {"layer": "building", "class": "building", "name": None}
    for key, value in WATER_AREA:
        if tags.get(key) == value:
            return {"layer": "water", "class": "water", "name": tags.get("name")}
    for key in ("landuse", "natural", "leisure"):
        cls = LANDUSE_CLASS.get((key, tags.get(key)))
        if cls is not None:
            return {"layer": "landuse", "class": cls, "name": tags.get("name")}
    return None


def _line_properties(tags: Any) -> tuple[int, dict[str, Any]] | None:
    """(draw rank, properties) of a way drawn as a line, or None."""
    highway = tags.get("highway")
    if highway in ROAD_CLASS and tags.get("area") != "yes":
        cls = ROAD_CLASS[highway]
        props = {
            "layer": "road",
            "class": cls,
            "name": _name(tags.get("name")) or _name(tags.get("ref")),
            "ref": _name(tags.get("ref")),
            "bridge": tags.get("bridge", "no") not in ("no", "0"),
            "tunnel": tags.get("tunnel", "no") not in ("no", "0"),
            "link": highway.endswith("_link"),
        }
        return 100 + ROAD_ORDER.index(cls), props
    waterway = tags.get("waterway")
    if waterway in WATERWAY_CLASS and tags.get("tunnel") != "culvert":
        return 10, {"layer": "waterway", "class": WATERWAY_CLASS[waterway],
                    "name": tags.get("name")}  # fmt: skip
    if tags.get("natural") == "coastline":
        return 10, {"layer": "waterway", "class": "coastline", "name": None}
    if tags.get("railway") in ("rail", "light_rail", "narrow_gauge", "tram", "miniature"):
        return 90, {"layer": "railway", "class": tags["railway"], "name": tags.get("name")}
    return None


def _name(name: str | None) -> str | None:
    """A road's name or ref, or None for a mapper's placeholder (``ref=FIXME``)."""
    return None if name is None or name.strip().lower() in ("fixme", "fix me", "?") else name


def _labels(named: dict[str, list[Any]]) -> list[dict[str, Any]]:
    """Road-name label lines: each name's ways merged end to end (shapely ``line_merge``),
    smoothed, oriented west to east, with their length in metres (the page shows a
    label only where the zoom makes the line longer than its text)."""
    out = []
    for name, geoms in sorted(named.items()):
        merged = shapely.line_merge(shapely.MultiLineString([shapely.get_coordinates(g)
                                                             for g in geoms]))  # fmt: skip
        parts = getattr(merged, "geoms", [merged])
        for part in parts:
            xy = shapely.get_coordinates(shapely.simplify(part, LABEL_SIMPLIFY_DEG))
            if len(xy) < 2:
                continue
            length_m = _length_m(xy)
            if length_m < MIN_LABEL_M:
                continue
            if xy[-1, 0] < xy[0, 0]:
                xy = xy[::-1]
            out.append({
                "type": "Feature",
                "geometry": {"type": "LineString", "coordinates": _round(xy)},
                "properties": {"layer": "label", "class": "road", "name": name,
                               "length_m": round(length_m, 1)},
            })  # fmt: skip
    return out


def _length_m(xy: np.ndarray) -> float:
    """Length of a lon/lat polyline, m (equirectangular: label lines are short)."""
    lat = np.radians(xy[:, 1])
    dx = np.radians(np.diff(xy[:, 0])) * np.cos((lat[1:] + lat[:-1]) / 2)
    dy = np.diff(lat)
    return float(6_371_008.8 * np.hypot(dx, dy).sum())


def _round(coords: Any) -> list:
    return np.round(np.asarray(coords, dtype=np.float64), 6).tolist()


def _feature(geom: Any, props: dict[str, Any]) -> dict[str, Any]:
    if isinstance(geom, shapely.MultiPolygon) and len(geom.geoms) == 1:
        geom = geom.geoms[0]
    if isinstance(geom, shapely.Polygon):
        coords: Any = [_round(shapely.get_coordinates(r)) for r in (geom.exterior, *geom.interiors)]
        gtype = "Polygon"
    elif isinstance(geom, shapely.MultiPolygon):
        coords = [
            [_round(shapely.get_coordinates(r)) for r in (p.exterior, *p.interiors)]
            for p in geom.geoms
        ]
        gtype = "MultiPolygon"
    else:
        coords, gtype = _round(shapely.get_coordinates(geom)), "LineString"
    return {"type": "Feature", "geometry": {"type": gtype, "coordinates": coords},
            "properties": props}  # fmt: skip
