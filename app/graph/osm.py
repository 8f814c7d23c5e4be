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
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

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


@dataclass
class OsmData:
    """Drivable ways and the nodes they reference, from one or more files."""

    ways: dict[int, tuple[list[int], dict[str, str]]] = field(default_factory=dict)
    node_lonlat: dict[int, tuple[float, float]] = field(default_factory=dict)
    node_tags: dict[int, dict[str, str]] = field(default_factory=dict)
    crossing_nodes: int = 0
    restrictions: list[tuple[int, dict[str, str], list[tuple[str, int, str]]]] = field(
        default_factory=list
    )
    """``type=restriction`` relations: (id, tags, members as (type "n"/"w", ref, role))."""
    way_ids: set[int] = field(default_factory=set)
    """Every way id in the files, drivable or not (to say why a restriction is skipped)."""

    def write_xml(self, path: Path) -> None:
        """Write the ways and their nodes as OSM XML for ``osmnx.graph_from_xml``.

        Hand-written (a few lines) because osmnx needs only ids, coordinates, refs and tags.
        """
        with path.open("w", encoding="utf-8") as fh:
            fh.write('<?xml version="1.0" encoding="UTF-8"?>\n<osm version="0.6">\n')
            for nid, (lon, lat) in self.node_lonlat.items():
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


def read_drivable(paths: tuple[Path, ...]) -> OsmData:
    """Read the drivable ways (osmnx drive filter) and their nodes from ``paths``."""
    import osmium

    keep = _compile_filter(drive_filter())
    data = OsmData()
    for path in paths:
        for obj in osmium.FileProcessor(str(path), osmium.osm.WAY | osmium.osm.RELATION):
            if obj.is_relation():
                if obj.tags.get("type") == "restriction":
                    members = [(m.type, m.ref, m.role) for m in obj.members]
                    data.restrictions.append((obj.id, {t.k: t.v for t in obj.tags}, members))
                continue
            w = obj
            data.way_ids.add(w.id)
            tags = {t.k: t.v for t in w.tags}
            if keep(tags):
                refs = [n.ref for n in w.nodes]
                if len(refs) >= 2:
                    data.ways[w.id] = (refs, tags)
    wanted = {r for refs, _ in data.ways.values() for r in refs}
    for path in paths:
        for n in osmium.FileProcessor(str(path), osmium.osm.NODE):
            if n.id not in wanted or n.id in data.node_lonlat:
                continue
            if not n.location.valid():
                continue
            data.node_lonlat[n.id] = (n.location.lon, n.location.lat)
            if n.tags:
                tags = {t.k: t.v for t in n.tags if t.k in NODE_TAG_KEYS}
                if tags:
                    data.node_tags[n.id] = tags
    # Ways may reference nodes missing from a clipped extract: drop those refs.
    for wid, (refs, tags) in list(data.ways.items()):
        kept = [r for r in refs if r in data.node_lonlat]
        if len(kept) < 2:
            del data.ways[wid]
        elif len(kept) != len(refs):
            data.ways[wid] = (kept, tags)
    return data
