"""Built-up areas: which roads lie inside a town, where the legal urban speed limit applies.

The law draws the line at the town signs; OSM rarely says on which side of them a
road is. Evidence used, in order (docs/graph.md measures it): an explicit context tag
on the way (``source:maxspeed``, ``maxspeed:type``, ``zone:maxspeed``, ``zone:traffic``
= ``CC:urban``/``CC:rural``/...), then buildings along the road (within
:data:`BUILDING_DISTANCE_M` on at least half of it), built-up land use or settlement
polygons (``landuse=residential|commercial|retail|industrial``, ``place=*`` areas),
then ``highway=residential``/``living_street`` (a street of a residential area by the
OSM definition). Everything else is outside.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

BUILDING_DISTANCE_M = 80.0
URBAN_MIN_SHARE = 0.5
SAMPLE_M = 25.0
BUILT_UP_LANDUSE = frozenset({"residential", "commercial", "retail", "industrial"})
SETTLEMENT_PLACES = frozenset(
    {"city", "town", "village", "hamlet", "suburb", "quarter", "neighbourhood", "city_block"}
)
RESIDENTIAL_HIGHWAYS = frozenset({"residential", "living_street"})
CONTEXT_KEYS = ("source:maxspeed", "maxspeed:type", "zone:maxspeed", "zone:traffic", "maxspeed")

_CONTEXT = re.compile(r"^[a-z]{2}(?:-[a-z0-9]+)?:(.+)$", re.IGNORECASE)


@dataclass(frozen=True)
class BuiltUp:
    """What an extract says about where its towns are.

    Attributes
    ----------
    building_lonlat
        (n, 2) lon/lat of every vertex of every ``building=*`` way.
    areas
        Union of built-up land-use and settlement polygons (shapely), or None.
    """

    building_lonlat: np.ndarray
    areas: object | None


def tagged_context(tags: dict[str, str]) -> str | None:
    """``"urban"`` or ``"rural"`` when a way's tags state its speed context, else None.

    Zones (``DE:zone30``) and living streets are urban; motorways, trunk roads and
    the GB national limits (``nsl_*``) are outside built-up areas.
    """
    for key in CONTEXT_KEYS:
        m = _CONTEXT.match(tags.get(key, "").strip())
        if not m:
            continue
        kind = m.group(1).lower()
        if "urban" in kind or kind.startswith("zone") or "living" in kind:
            return "urban"
        if any(w in kind for w in ("rural", "motorway", "trunk", "nsl", "motorroad")):
            return "rural"
    return None


def read_built_up(paths: tuple[Path, ...]) -> BuiltUp:
    """Buildings and built-up polygons of the OSM files (pyosmium, multipolygons assembled)."""
    import osmium
    import shapely
    from shapely import wkb

    factory = osmium.geom.WKBFactory()
    vertices: list[tuple[float, float]] = []
    polygons = []
    for path in paths:
        for obj in osmium.FileProcessor(str(path)).with_areas():
            if obj.is_way() and "building" in obj.tags:
                vertices.extend((n.lon, n.lat) for n in obj.nodes if n.location.valid())
            elif obj.is_area():
                tags = obj.tags
                landuse, place = tags.get("landuse"), tags.get("place")
                if landuse in BUILT_UP_LANDUSE or place in SETTLEMENT_PLACES:
                    try:
                        polygons.append(wkb.loads(factory.create_multipolygon(obj), hex=True))
                    except RuntimeError:  # a ring osmium could not close: skip it
                        continue
    areas = shapely.union_all(polygons) if polygons else None
    if areas is not None:
        shapely.prepare(areas)
    return BuiltUp(np.asarray(vertices, dtype=np.float64).reshape(-1, 2), areas)


def built_up_share(built: BuiltUp, lines_lonlat: list[np.ndarray], lat0_deg: float) -> np.ndarray:
    """Per road (a (k, 2) lon/lat polyline each), the share of points every SAMPLE_M along
    it that lie within BUILDING_DISTANCE_M of a building vertex or inside a built-up area."""
    import shapely
    from scipy.spatial import cKDTree

    n = len(lines_lonlat)
    if n == 0:
        return np.zeros(0)
    kx, ky = 111_320.0 * np.cos(np.radians(lat0_deg)), 110_540.0  # m per degree, locally
    counts = np.array([len(c) for c in lines_lonlat])
    xy = np.vstack(lines_lonlat) * (kx, ky)
    lines = shapely.linestrings(xy, indices=np.repeat(np.arange(n), counts))
    length = shapely.length(lines)
    k = np.maximum(2, np.ceil(length / SAMPLE_M).astype(np.int64) + 1)
    owner = np.repeat(np.arange(n), k)
    frac = (np.arange(int(k.sum())) - np.repeat(np.cumsum(k) - k, k)) / (k[owner] - 1)
    px, py = shapely.get_coordinates(
        shapely.line_interpolate_point(lines[owner], frac, normalized=True)
    ).T
    inside = np.zeros(len(px), dtype=bool)
    if len(built.building_lonlat):
        tree = cKDTree(built.building_lonlat * (kx, ky))
        dist, _ = tree.query(np.column_stack([px, py]), distance_upper_bound=BUILDING_DISTANCE_M)
        inside |= np.isfinite(dist)
    if built.areas is not None:
        inside |= shapely.contains_xy(built.areas, px / kx, py / ky)
    return np.bincount(owner, weights=inside, minlength=n) / k
