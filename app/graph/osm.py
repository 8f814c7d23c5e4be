"""Reading OSM extracts: drivable ways, their nodes, the nodes' traffic-control tags and
the turn-restriction relations.

The reader is pyosmium (libosmium): one streaming API for PBF, XML and
``.osm.gz``/``.osm.bz2``, which keeps every way's ordered node list and every
node's raw tags (needed for stop signs and their ``direction``), where pyrosm
splits ways into segment frames and osmnx reads only uncompressed XML.
osmnx then builds the graph from a filtered OSM XML written here, so its own
oneway, length and simplification rules apply unchanged.
"""

from __future__ import annotations

import re
from array import array
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

# Node tags kept from the raw file (traffic control and where it applies).
NODE_TAG_KEYS = (
    "highway",
    "direction",
    "traffic_signals:direction",
    "stop:direction",
    "give_way:direction",
    "crossing",
    "stop",
    "junction",
)
# Way tags handed to osmnx (its settings.useful_tags_way plus what the builder reads).
WAY_TAG_KEYS = (
    "highway",
    "oneway",
    "junction",
    "maxspeed",
    "maxspeed:forward",
    "maxspeed:backward",
    "maxspeed:type",
    "source:maxspeed",
    "zone:maxspeed",
    "bridge",
    "tunnel",
    "layer",
    "name",
    "ref",
    "lanes",
    "access",
    "service",
)


def drive_filter() -> list[tuple[str, str | None, str | None]]:
    """osmnx's ``network_type="drive"`` way filter as (key, op, regex) triples.

    The filter string is osmnx's own (an Overpass query fragment), parsed here so
    local files get exactly the network that ``graph_from_place(..., "drive")``
    would download: op None = key must exist, ``"~"`` must match, ``"!~"`` must not.
    """
    from osmnx import _overpass  # the filter definition is private in osmnx 2

    text = _overpass._get_network_filter("drive")
    return [
        (k, op or None, rx if op else None)
        for k, op, rx in re.findall(r'\["([^"]+)"(?:(!?~)"([^"]*)")?\]', text)
    ]


def _compile_filter(
    rules: list[tuple[str, str | None, str | None]],
) -> Callable[[dict[str, str]], bool]:
    compiled = [(k, op, re.compile(rx) if rx is not None else None) for k, op, rx in rules]

    def ok(tags: dict[str, str]) -> bool:
        for key, op, rx in compiled:
            val = tags.get(key)
            if op is None:
                if val is None:
                    return False
            elif op == "~":
                if val is None or not rx.search(val):
                    return False
            elif val is not None and rx.search(val):  # "!~": absent or not matching
                return False
        return True

    return ok


# Way tags the builder reads besides WAY_TAG_KEYS (the speed context of untagged roads,
# app.graph.speed.speed_context and app.graph.urban.CONTEXT_KEYS). Only these are kept: a
# way's full tags cost ~2 KB, the most of a large region's reading memory.
WAY_TAGS_READ = (
    *WAY_TAG_KEYS, "motorroad", "expressway", "dual_carriageway", "zone:traffic",
)  # fmt: skip
# Node highway values whose tags are kept (the stops of app.graph.build); crossings are
# kept as ids alone.
STOP_HIGHWAY_VALUES = ("traffic_signals", "stop", "give_way", "mini_roundabout")


class SortedIds:
    """A set of OSM ids as one sorted int64 array (a Python set of millions of ids is
    ~60 bytes each)."""

    def __init__(self, ids) -> None:
        self.ids = np.unique(np.asarray(ids, dtype=np.int64))

    def __contains__(self, x: object) -> bool:
        i = int(np.searchsorted(self.ids, x))  # type: ignore[call-overload]
        return i < len(self.ids) and int(self.ids[i]) == x

    def __len__(self) -> int:
        return len(self.ids)


@dataclass
class OsmData:
    """Drivable ways and the nodes they reference, from one or more files."""

    ways: dict[int, tuple[array, dict[str, str]]] = field(default_factory=dict)
    """way id -> (node refs as an ``array("q")``, tags: the WAY_TAGS_READ keys only), in file
    order. (Python lists of ints were ~40 bytes per reference, arrays are 8: at 10^6 road
    edges, ~0.2 GiB of the build's peak.)"""
    node_id: np.ndarray = field(default_factory=lambda: np.empty(0, np.int64))
    """Every node a drivable way references, once, in file order (the first file's first)."""
    node_lon: np.ndarray = field(default_factory=lambda: np.empty(0))
    node_lat: np.ndarray = field(default_factory=lambda: np.empty(0))
    node_tags: dict[int, dict[str, str]] = field(default_factory=dict)
    """NODE_TAG_KEYS tags of the nodes whose ``highway`` is a stop (STOP_HIGHWAY_VALUES)."""
    crossing_ids: np.ndarray = field(default_factory=lambda: np.empty(0, np.int64))
    """Nodes tagged ``highway=crossing``."""
    restrictions: list[tuple[int, dict[str, str], list[tuple[str, int, str]]]] = field(
        default_factory=list
    )
    """``type=restriction`` relations: (id, tags, members as (type "n"/"w", ref, role))."""
    way_ids: SortedIds = field(default_factory=lambda: SortedIds([]))
    """Every way id in the files, drivable or not (to say why a restriction is skipped)."""

    def lonlat(self, ids) -> np.ndarray:
        """(n, 2) lon/lat of node ids (all must be in :attr:`node_id`)."""
        order = np.argsort(self.node_id, kind="stable")
        at = order[np.searchsorted(self.node_id, np.asarray(ids, np.int64), sorter=order)]
        return np.column_stack([self.node_lon[at], self.node_lat[at]])

    def write_xml(self, path: Path) -> None:
        """Write the ways and their nodes as OSM XML for ``osmnx.graph_from_xml`` (the
        reference the array builder is tested against, tests/graph/test_network.py).

        Hand-written (a few lines) because osmnx needs only ids, coordinates, refs and tags.
        """
        with path.open("w", encoding="utf-8") as fh:
            fh.write('<?xml version="1.0" encoding="UTF-8"?>\n<osm version="0.6">\n')
            for nid, lon, lat in zip(
                self.node_id.tolist(), self.node_lon.tolist(), self.node_lat.tolist(), strict=True
            ):
                fh.write(f'<node id="{nid}" lat="{lat:.7f}" lon="{lon:.7f}"/>\n')
            for wid, (refs, tags) in self.ways.items():
                fh.write(f'<way id="{wid}">')
                fh.writelines(f'<nd ref="{r}"/>' for r in refs)
                fh.writelines(
                    f"<tag k={quoteattr(k)} v={quoteattr(v)}/>"
                    for k, v in tags.items()
                    if k in WAY_TAG_KEYS
                )
                fh.write("</way>\n")
            fh.write("</osm>\n")


def all_refs(data: OsmData) -> np.ndarray:
    """Every way's node references, way after way, as one int64 array."""
    if not data.ways:
        return np.empty(0, np.int64)
    return np.concatenate([np.frombuffer(r, dtype=np.int64) for r, _ in data.ways.values()])


def read_drivable(paths: tuple[Path, ...]) -> OsmData:
    """Read the drivable ways (osmnx drive filter) and their nodes from ``paths``.

    Nodes are held as arrays and read through libosmium's id filter (only the ways'
    nodes reach Python); way tags are cut to WAY_TAGS_READ and shared between ways
    with the same ones."""
    import osmium

    keep = _compile_filter(drive_filter())
    data = OsmData()
    shared: dict[tuple, dict[str, str]] = {}
    all_ways: array = array("q")
    for path in paths:
        for obj in osmium.FileProcessor(str(path), osmium.osm.WAY | osmium.osm.RELATION):
            if obj.is_relation():
                if obj.tags.get("type") == "restriction":
                    members = [(m.type, m.ref, m.role) for m in obj.members]
                    data.restrictions.append((obj.id, {t.k: t.v for t in obj.tags}, members))
                continue
            w = obj
            all_ways.append(w.id)
            if "highway" not in w.tags:
                continue  # every drive filter rule needs it
            tags = {t.k: t.v for t in w.tags}
            if keep(tags):
                refs = array("q", [n.ref for n in w.nodes])
                if len(refs) >= 2:
                    kept = tuple((k, tags[k]) for k in WAY_TAGS_READ if k in tags)
                    data.ways[w.id] = (refs, shared.setdefault(kept, dict(kept)))
    data.way_ids = SortedIds(all_ways)
    del all_ways, shared
    refs_all = all_refs(data)
    wanted = np.unique(refs_all)
    ids, lons, lats, crossings = array("q"), array("d"), array("d"), array("q")
    for path in paths:
        fp = osmium.FileProcessor(str(path), osmium.osm.NODE).with_filter(
            osmium.filter.IdFilter(wanted)
        )
        for n in fp:
            if not n.location.valid():
                continue
            ids.append(n.id)
            lons.append(n.location.lon)
            lats.append(n.location.lat)
            hw = n.tags.get("highway")
            if hw == "crossing":
                crossings.append(n.id)
            elif hw in STOP_HIGHWAY_VALUES and n.id not in data.node_tags:
                data.node_tags[n.id] = {t.k: t.v for t in n.tags if t.k in NODE_TAG_KEYS}
    del wanted
    node_id = np.frombuffer(ids, dtype=np.int64)
    _u, first = np.unique(node_id, return_index=True)  # a node in two files: the first
    first.sort()
    data.node_id = node_id[first].copy()
    data.node_lon = np.frombuffer(lons, dtype=np.float64)[first].copy()
    data.node_lat = np.frombuffer(lats, dtype=np.float64)[first].copy()
    data.crossing_ids = np.unique(np.frombuffer(crossings, dtype=np.int64))
    del ids, lons, lats, node_id
    # Ways may reference nodes missing from a clipped extract: drop those refs.
    located = SortedIds(data.node_id)
    at = np.minimum(np.searchsorted(located.ids, refs_all), max(len(located) - 1, 0))
    missing = located.ids[at] != refs_all if len(located) else np.ones(len(refs_all), bool)
    if missing.any():
        bad = set(refs_all[missing].tolist())
        for wid, (refs, tags) in list(data.ways.items()):
            if not bad.isdisjoint(refs):
                kept_refs = array("q", [r for r in refs if r not in bad])
                if len(kept_refs) < 2:
                    del data.ways[wid]
                else:
                    data.ways[wid] = (kept_refs, tags)
    return data
