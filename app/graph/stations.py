"""Charging stations: from the region's OSM and from a user's file, snapped to the graph.

OSM tags read (the OSM wiki's ``amenity=charging_station`` scheme): ``socket:<type>``
(the count of that connector; ``yes`` counts as one), ``socket:<type>:output`` (its
power: ``22 kW``, ``50kW``, ``3.7 kW;22 kW``, ``50000 W``; the largest value is kept),
``capacity`` (vehicles at once), ``access`` (``private`` and ``no`` are left out),
``name``, ``operator``. A station with no ``socket:*`` tag keeps the connectors and
powers it declares elsewhere unknown: it is kept with no connector, which no vehicle
matches. Closed ways (a station mapped as an area) count at their centroid.

A station file (``--stations FILE`` at build time, or ``stations:`` in a regions file) is
CSV with a header (``lat``, ``lon``, ``connectors`` as OSM socket names joined by ``;``,
each with its power as ``name:kW`` or else ``power_kw``; optional ``name``, ``id``,
``capacity``, ``access``, ``operator``) or GeoJSON (Point
features whose properties have the same names). A bad row stops the build with a message
naming the file, the row and the field.

Each station is snapped to the nearest graph node within :data:`MAX_SNAP_M`; farther ones
are dropped and counted in the region's build warnings.
"""

from __future__ import annotations

import csv
import json
import math
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

MAX_SNAP_M = 300.0
"""Farthest a station may be from a road node of the graph and still be used, m."""
DC_CONNECTORS = frozenset({"chademo", "type1_combo", "type2_combo", "tesla_supercharger",
                           "gb_dc", "tesla_supercharger_ccs"})  # fmt: skip
"""OSM socket names of DC fast-charging connectors (the rest charge through the car's AC
on-board charger)."""
_POWER = re.compile(r"([0-9]+(?:[.,][0-9]+)?)\s*(kw|w|kva)?", re.IGNORECASE)


class StationFileError(ValueError):
    """A station file that cannot be read (the message names the file, row and field)."""


@dataclass(frozen=True)
class Station:
    """One charging station. ``sockets``: connector (OSM socket name) → power, kW (NaN:
    not tagged)."""

    station_id: str
    name: str
    lat: float
    lon: float
    sockets: dict[str, float] = field(default_factory=dict)
    capacity: int = 1
    access: str = ""
    operator: str = ""
    source: str = "osm"
    node: int = -1  # graph node it is snapped to
    snap_m: float = math.nan

    def as_json(self) -> dict[str, Any]:
        out = asdict(self)
        out["sockets"] = {k: (None if math.isnan(v) else v) for k, v in self.sockets.items()}
        return out

    @classmethod
    def from_json(cls, raw: dict[str, Any]) -> Station:
        sockets = {k: (math.nan if v is None else float(v)) for k, v in raw["sockets"].items()}
        return cls(**{**raw, "sockets": sockets})


def parse_power_kw(text: str | None) -> float:
    """The largest power in an OSM ``socket:*:output`` value, kW (NaN if none is readable)."""
    if not text:
        return math.nan
    best = math.nan
    for number, unit in _POWER.findall(str(text)):
        value = float(number.replace(",", "."))
        if (unit or "kw").lower() == "w":
            value /= 1000.0
        best = value if math.isnan(best) else max(best, value)
    return best


def _count(text: str | None) -> int:
    if text is None:
        return 0
    if text.strip().lower() == "yes":
        return 1
    try:
        return int(float(text))
    except ValueError:
        return 0


def station_from_tags(station_id: str, lat: float, lon: float, tags: dict[str, str]) -> Station:
    """A station from an OSM object's tags (module docstring)."""
    sockets: dict[str, float] = {}
    for key, value in tags.items():
        parts = key.split(":")
        if len(parts) == 2 and parts[0] == "socket" and _count(value) > 0:
            sockets[parts[1]] = parse_power_kw(tags.get(f"{key}:output"))
    capacity = max(1, _count(tags.get("capacity")))
    return Station(station_id, tags.get("name", ""), lat, lon, sockets, capacity,
                   tags.get("access", ""), tags.get("operator", ""), "osm")  # fmt: skip


def read_osm_stations(paths: tuple[Path, ...]) -> list[Station]:
    """Every ``amenity=charging_station`` node and closed way of the OSM files."""
    import osmium

    found: list[Station] = []

    class Handler(osmium.SimpleHandler):
        def node(self, n) -> None:
            if n.tags.get("amenity") == "charging_station" and n.location.valid():
                found.append(station_from_tags(f"node/{n.id}", n.location.lat, n.location.lon,
                                               dict(n.tags)))  # fmt: skip

        def way(self, w) -> None:
            if w.tags.get("amenity") != "charging_station":
                return
            pts = [(nd.lat, nd.lon) for nd in w.nodes if nd.location.valid()]
            if pts:
                lat, lon = np.mean(pts, axis=0)
                found.append(station_from_tags(f"way/{w.id}", float(lat), float(lon),
                                               dict(w.tags)))  # fmt: skip

    for path in paths:
        Handler().apply_file(str(path), locations=True)
    return found


def _row_station(path: Path, row_no: int, row: dict[str, Any]) -> Station:
    def bad(field_name: str, why: str) -> StationFileError:
        return StationFileError(f"{path}: row {row_no}: {field_name}: {why}")

    def number(key: str, lo: float, hi: float) -> float:
        raw = row.get(key)
        try:
            value = float(raw)
        except (TypeError, ValueError):
            raise bad(key, f"expected a number, got {raw!r}") from None
        if not lo <= value <= hi:
            raise bad(key, f"must be within {lo:g}..{hi:g}, got {value:g}")
        return value

    lat, lon = number("lat", -90.0, 90.0), number("lon", -180.0, 180.0)
    raw_conn = row.get("connectors")
    entries = [c.strip() for c in str(raw_conn or "").split(";") if c.strip()]
    if not entries:
        raise bad(
            "connectors", "expected OSM socket names joined by ';' (e.g. type2;type2_combo:50)"
        )
    sockets: dict[str, float] = {}
    for entry in entries:
        name, _, kw = entry.partition(":")
        if kw:
            try:
                power = float(kw)
            except ValueError:
                raise bad("connectors", f"{entry!r}: the power after ':' is not a number") from None
            if not 0.1 <= power <= 2000.0:
                raise bad("connectors", f"{entry!r}: power must be within 0.1..2000 kW")
        else:
            power = number("power_kw", 0.1, 2000.0)
        sockets[name.strip()] = power
    capacity = row.get("capacity")
    cap = 1 if capacity in (None, "") else int(number("capacity", 1, 1000))
    sid = str(row.get("id") or f"row/{row_no}")
    text = {k: str(row.get(k) or "") for k in ("name", "access", "operator")}
    return Station(sid, text["name"], lat, lon, sockets, cap, text["access"], text["operator"],
                   source=path.name)  # fmt: skip


def read_station_file(path: Path) -> list[Station]:
    """The stations of a CSV or GeoJSON file (module docstring)."""
    text = path.read_text(encoding="utf-8-sig")
    if path.suffix.lower() in (".geojson", ".json"):
        try:
            features = json.loads(text)["features"]
        except (ValueError, KeyError, TypeError) as exc:
            msg = f"{path}: not a GeoJSON FeatureCollection ({exc})"
            raise StationFileError(msg) from exc
        rows = []
        for i, f in enumerate(features, start=1):
            geom = (f or {}).get("geometry") or {}
            if geom.get("type") != "Point" or len(geom.get("coordinates") or []) < 2:
                msg = f"{path}: row {i}: geometry: expected a Point"
                raise StationFileError(msg)
            lon, lat = geom["coordinates"][:2]
            rows.append({**(f.get("properties") or {}), "lat": lat, "lon": lon})
    else:
        rows = list(csv.DictReader(text.splitlines()))
        if not rows:
            msg = f"{path}: no station rows (a CSV needs a header and one row per station)"
            raise StationFileError(msg)
    return [_row_station(path, i, row) for i, row in enumerate(rows, start=1)]


def snap_stations(stations: list[Station], node_lat, node_lon) -> tuple[list[Station], int]:
    """Each station at its nearest node within :data:`MAX_SNAP_M` (by an equirectangular
    projection at the region's latitude: exact to far below a metre at this range), and
    the number dropped as too far."""
    if not stations:
        return [], 0
    from scipy.spatial import cKDTree

    lat0 = math.radians(float(np.mean(node_lat)))
    scale = np.array([111_320.0 * math.cos(lat0), 110_540.0])
    tree = cKDTree(np.column_stack((node_lon, node_lat)) * scale)
    pts = np.array([(s.lon, s.lat) for s in stations]) * scale
    dist, idx = tree.query(pts)
    kept = [
        Station(**{**asdict(s), "node": int(i), "snap_m": round(float(d), 1)})
        for s, d, i in zip(stations, dist, idx, strict=True)
        if d <= MAX_SNAP_M and s.access not in ("private", "no")
    ]
    return kept, len(stations) - len(kept)
