"""Build a region's eco graph: OSM + DEM -> numpy arrays (see docs/graph.md).

Pipeline: read drivable ways (osmnx drive filter) -> segments, unsimplified, by
osmnx's rules as arrays (app/graph/network.py) -> per-segment stop, crossing, speed and
structure attributes -> osmnx's simplification keeping stop nodes -> largest strongly
connected component (its share of the drivable length kept) -> roundabout entries ->
speed limits (tags, else the country's legal default in or out of town; a roundabout's
ring at most its design speed, ROUNDABOUT_KPH) -> arrays:
geometry, DEM grade profile (smoothed along the road, no height made up), turns. No
networkx object is made on the way (docs/graph.md says why).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.graph.dem import (
    HEIGHT_MEASURED,
    HEIGHT_NONE,
    HEIGHT_SOURCE_NAMES,
    HEIGHT_VOID_FILLED,
    load_dem,
)
from app.graph.network import Adjacency, Segments, codes, segments_from_ways, simplify
from app.graph.osm import OsmData, read_drivable
from app.graph.regions import InputFileError, RegionSpec
from app.graph.restrictions import apply_restrictions, parse_restrictions, restricted_sequences
from app.graph.speed import (
    DEFAULT_FALLBACK_KPH,
    DEFAULT_HWY_KPH,
    LEGAL_DEFAULT_KPH,
    SPEED_REGION_MEAN,
    SPEED_SOURCE_NAMES,
    SPEED_TABLE,
    SPEED_TAG,
    legal_default_kph,
    parse_maxspeed_kph,
    speed_context,
)
from app.graph.stations import MAX_SNAP_M, read_osm_stations, read_station_file, snap_stations
from app.graph.stops import (
    STOP_GIVE_WAY,
    STOP_ROUNDABOUT,
    STOP_SIGNAL,
    STOP_STOP,
    junction_ahead,
    parse_direction,
    rank,
    signal_clusters,
    stop_applies,
)
from app.graph.urban import BuiltUp, built_up_share, read_built_up
from app.memory import available_memory_bytes

BUILDER_VERSION = "9"

# Stop codes (node_stop, edge_end_stop): app/graph/stops.py. Order = priority when two
# apply at one edge end.
STOP_NAMES = ("none", "give_way", "signal", "roundabout", "stop")
# Which stops the router treats as conditional (may pass without stopping) or mandatory.
STOP_KIND = {
    "signal": "conditional",
    "give_way": "conditional",
    "stop": "mandatory",
    "roundabout": "conditional",
}
ROUNDABOUT_KPH = 35.0
"""Speed on a roundabout's ring (its circulating lane, which the entry slows to): the
FHWA roundabout guide's recommended maximum entry design speed for an urban single-lane
roundabout, 35 km/h (Robinson et al., *Roundabouts: An Informational Guide*, FHWA-RD-00-067,
2000, Exhibit 6-4; 25 km/h for mini and compact, 40 km/h rural single-lane). A ring's
tagged limit below it stands."""
_NODE_HIGHWAY_STOP = {
    "traffic_signals": STOP_SIGNAL,
    "stop": STOP_STOP,
    "give_way": STOP_GIVE_WAY,
    "mini_roundabout": STOP_ROUNDABOUT,
}

STRUCT_NONE, STRUCT_BRIDGE, STRUCT_TUNNEL = 0, 1, 2
STRUCTURE_NAMES = (None, "bridge", "tunnel")

MAX_ABS_GRADE = 0.25
"""Grades beyond ±25 % are DEM artefacts on public roads (the steepest streets
are ~35 % over a few tens of metres, below the ~90 m SRTM3 resolution); clipped,
in a way that keeps heights a potential (:func:`_consistent_node_heights`)."""

PIECE_MAX_M = 50.0
"""Grade profile pieces: an edge of length L is cut into ceil(L / 50 m) equal pieces
(25–50 m each once L >= 50 m; one piece for shorter edges)."""

Progress = Callable[[str], None]

BUILD_STEPS = (
    "reading OSM", "building graph", "simplifying", "speed limits", "arrays",
    "elevation", "turns", "writing cache",
)  # fmt: skip
"""Labels passed to the progress callback, in order (for a progress bar's total)."""


def _structure(tags: dict[str, str]) -> int:
    if tags.get("tunnel", "no") not in ("no", "false", "0"):
        return STRUCT_TUNNEL
    if tags.get("bridge", "no") not in ("no", "false", "0"):
        return STRUCT_BRIDGE
    return STRUCT_NONE


def _way_speed_kph(tags: dict[str, str], forward: bool, country: str) -> float | None:
    own = tags.get("maxspeed:forward" if forward else "maxspeed:backward")
    for value in (own, tags.get("maxspeed")):
        kph = parse_maxspeed_kph(value, country)
        if kph is not None:
            return kph
    # No number: an implicit zone type still states the limit ("FR:urban").
    for key in ("maxspeed:type", "source:maxspeed", "zone:maxspeed"):
        value = tags.get(key)
        if value and ":" in value:
            kph = parse_maxspeed_kph(value, country)
            if kph is not None:
                return kph
    return None


def _tag_segments(seg: Segments, data: OsmData, country: str) -> dict[str, Any]:
    """Per segment (p -> v): end stop, crossing, speed limit, structure; and the signal
    clusters (app.graph.stops.signal_clusters) and the stop code of each stop node.

    The end stop is what binds a driver arriving along the segment (app/graph/stops.py:
    directions, the side of the junction, signal clusters).
    """
    from osmnx.bearing import calculate_bearing
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    N, S = seg.n_nodes, len(seg.u)
    ways = list(data.ways.values())
    way_tags = [t for _, t in ways]
    # Speed limit per way and direction, structure and highway rank per way.
    kph = np.full((len(ways), 2), np.nan)
    for i, tags in enumerate(way_tags):
        for j, fwd in enumerate((True, False)):
            x = _way_speed_kph(tags, fwd, country)
            if x is not None:
                kph[i, j] = x
    seg_kph = kph[seg.way, np.where(seg.forward, 0, 1)]
    way_struct = np.fromiter((_structure(t) for t in way_tags), np.uint8, len(ways))
    way_rank = np.fromiter((rank(str(t.get("highway", ""))) for t in way_tags), float, len(ways))

    osmid = seg.node_osmid
    node_code: dict[int, int] = {}
    for nid, t in data.node_tags.items():
        if t.get("highway") in _NODE_HIGHWAY_STOP:
            node_code[nid] = _NODE_HIGHWAY_STOP[t["highway"]]
    ids = np.fromiter(node_code.keys(), np.int64, len(node_code))
    at = np.minimum(np.searchsorted(osmid, ids), max(N - 1, 0))
    inside = (osmid[at] == ids) if N else np.zeros(len(ids), bool)
    stop_nodes = {int(n): node_code[int(n)] for n in ids[inside]}
    seg_crossings = np.isin(osmid[seg.v], data.crossing_ids).astype(np.int32)

    adj = Adjacency(seg)
    # Signal clusters within the roads the graph keeps (its largest strongly connected
    # component, as build_graph's after simplification): a signal beyond them is never
    # met first. Signals tagged with the approach they face are mapped per approach on
    # purpose: they bind that approach alone and join no cluster.
    m = coo_matrix((np.ones(S, np.int8), (seg.u, seg.v)), shape=(N, N)).tocsr()
    _n, label = connected_components(m, directed=True, connection="strong")
    del m
    kept = label == np.argmax(np.bincount(label)) if N else np.zeros(0, bool)
    signals = [n for n, c in stop_nodes.items() if c == STOP_SIGNAL]
    sig_i = seg.node_index(signals)
    untagged = [n for n, i in zip(signals, sig_i, strict=True) if kept[i]
                and parse_direction(data.node_tags[n], STOP_SIGNAL) in (None, "both")]  # fmt: skip
    kept_adj = Adjacency(seg, kept[seg.u] & kept[seg.v])
    clusters = signal_clusters(kept_adj, untagged)
    clusters.update({n: frozenset((n,)) for n in signals if n not in clusters})
    # In- and out-segments of every node (CSR), for the stop nodes' approaches.
    in_order = np.argsort(seg.v, kind="stable")
    in_ptr = np.searchsorted(seg.v[in_order], np.arange(N + 1))
    out_order = np.argsort(seg.u, kind="stable")
    out_ptr = np.searchsorted(seg.u[out_order], np.arange(N + 1))
    # Signs on a way near one junction bind traffic towards it; unless no approach drives
    # towards it (a one-way road leaving the junction: then the sign is for its traffic).
    signs = (STOP_STOP, STOP_GIVE_WAY)
    ahead = {nid: junction_ahead(adj, nid) for nid, c in stop_nodes.items() if c in signs}
    for nid, j in ahead.items():
        i = int(seg.node_index([nid])[0])
        preds = osmid[seg.u[in_order[in_ptr[i] : in_ptr[i + 1]]]]
        if j is not None and all(p == j for p in preds.tolist()):
            ahead[nid] = None

    end_stop = np.zeros(S, dtype=np.uint8)
    for nid, code in stop_nodes.items():
        i = int(seg.node_index([nid])[0])
        ins = in_order[in_ptr[i] : in_ptr[i + 1]]
        outs = out_order[out_ptr[i] : out_ptr[i + 1]]
        ranks = way_rank[np.concatenate([seg.way[ins], seg.way[outs]])]
        rank_range = (float(ranks.min(initial=np.inf)), float(ranks.max(initial=-np.inf)))
        if not len(ranks):
            rank_range = (0.0, 0.0)
        tags = data.node_tags[nid]
        junction = len(adj[nid]) > 2 if nid in adj else False
        for s in ins.tolist():
            p = int(osmid[seg.u[s]])
            if code == STOP_SIGNAL and p in clusters[nid]:
                continue  # inside a signal cluster already entered
            heading = calculate_bearing(
                seg.node_lat[seg.u[s]], seg.node_lon[seg.u[s]], seg.node_lat[i], seg.node_lon[i]
            )
            applies = stop_applies(
                tags, code, forward=bool(seg.forward[s]), heading_deg=float(heading),
                approach_rank=float(way_rank[seg.way[s]]), rank_range=rank_range,
                junction=junction,
                toward_junction=None if ahead.get(nid) is None else p != ahead[nid],
            )  # fmt: skip
            if applies:
                end_stop[s] = code
    return {
        "kph": seg_kph, "structure": way_struct[seg.way], "crossings": seg_crossings,
        "end_stop": end_stop, "stop_nodes": stop_nodes, "clusters": clusters,
    }  # fmt: skip


BUILD_BYTES_PER_REF = 250.0
BUILD_BASE_BYTES = 256 * 2**20
"""What a build takes beyond what it holds once the ways are read: this base plus
BUILD_BYTES_PER_REF per drivable way node reference, fitted over three sizes of the big
region (docs/scale.md: 190 B per reference and 0.19 GiB) and rounded up by about 30 %."""


class BuildMemoryError(MemoryError):
    """A build needs more memory than this machine has left: found once the ways are read,
    before the graph is made (or met under an address-space limit). Nothing is written."""

    def __init__(self, region: str, available_bytes: float, needed_bytes=None, refs: int = 0):
        gib = 2.0**30
        what = (
            f"needs about {needed_bytes / gib:.1f} GiB more ({refs:,} drivable way nodes "
            f"read, ~{BUILD_BYTES_PER_REF:.0f} bytes each)"
            if needed_bytes is not None
            else "ran out of memory"
        )
        super().__init__(
            f"region {region!r}: building it {what} and {available_bytes / gib:.1f} GiB are "
            "available; nothing was written: free memory, clip the extract, or build on a "
            "larger machine and copy the cache folder"
        )


def check_build_memory(region: str, data: OsmData) -> None:
    """Raise :class:`BuildMemoryError` if building ``data`` will not fit in memory."""
    refs = sum(len(r) for r, _ in data.ways.values())
    needed, available = BUILD_BASE_BYTES + BUILD_BYTES_PER_REF * refs, available_memory_bytes()
    if needed > available:
        raise BuildMemoryError(region, available, needed, refs)


SCC_WARN_DROP = 0.20
"""Warn when the largest strongly connected component keeps less than 80 % of the
drivable length (one-way ends at a clip border, islands, access-restricted pockets)."""

_RING = ("roundabout", "circular")


def _csr_take(ptr: np.ndarray, sel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(new ptr, flat indices) of the rows ``sel`` (indices, in order) of a CSR."""
    counts = np.diff(ptr)[sel]
    new_ptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    flat = np.repeat(ptr[:-1][sel] - new_ptr[:-1], counts) + np.arange(int(new_ptr[-1]))
    return new_ptr, flat


@dataclass
class RoadEdges:
    """The simplified road edges as arrays: what osmnx's simplified graph held, one entry
    per edge (node fields index the network's nodes, :class:`Segments`' order)."""

    node_osmid: np.ndarray
    node_lon: np.ndarray
    node_lat: np.ndarray
    node_stop: np.ndarray
    """uint8 stop code of every node (0: none)."""
    u: np.ndarray
    v: np.ndarray
    key: np.ndarray
    """osmnx's key: the count of parallel edges added before."""
    osmid: np.ndarray
    """The way id osmnx lists first (an edge merged from several ways lists them all)."""
    highway: np.ndarray
    """object: the way's ``highway`` tag."""
    junction: np.ndarray
    """object: the way's ``junction`` tag or None."""
    oneway: np.ndarray
    length_m: np.ndarray
    structure: np.ndarray
    crossings: np.ndarray
    end_stop: np.ndarray
    maxspeed_kph: np.ndarray
    """The tagged limit for the edge's direction, NaN where untagged."""
    path_ptr: np.ndarray
    path_nodes: np.ndarray
    """Node indices along each edge, both ends included (CSR by :attr:`path_ptr`)."""
    meta: dict[str, Any] = field(default_factory=dict)
    name: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=object))
    """object: the street name of the way osmnx lists first ("" where untagged)."""
    ref: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=object))
    """object: that way's ``ref`` (road number, e.g. "CG-2"; "" where untagged)."""
    speed_kph: np.ndarray = field(default_factory=lambda: np.empty(0))
    speed_source: np.ndarray = field(default_factory=lambda: np.empty(0, np.uint8))

    def __len__(self) -> int:
        return len(self.u)

    def end_nodes(self) -> np.ndarray:
        """Indices (ascending) of the nodes an edge starts or ends at: the graph's nodes."""
        return np.unique(np.concatenate([self.u, self.v]))

    def lonlat(self, e: int) -> np.ndarray:
        """(n, 2) lon/lat of edge ``e``'s points."""
        nodes = self.path_nodes[self.path_ptr[e] : self.path_ptr[e + 1]]
        return np.column_stack([self.node_lon[nodes], self.node_lat[nodes]])

    def take(self, sel: np.ndarray) -> RoadEdges:
        """The edges ``sel`` (indices, in that order)."""
        ptr, flat = _csr_take(self.path_ptr, sel)
        per_edge = {
            f: getattr(self, f)[sel]
            for f in ("u", "v", "key", "osmid", "highway", "junction", "oneway", "length_m",
                      "structure", "crossings", "end_stop", "maxspeed_kph")
        }  # fmt: skip
        speeds = {f: getattr(self, f)[sel] for f in ("speed_kph", "speed_source", "name", "ref")
                  if len(getattr(self, f))}  # fmt: skip
        return RoadEdges(
            node_osmid=self.node_osmid, node_lon=self.node_lon, node_lat=self.node_lat,
            node_stop=self.node_stop, path_ptr=ptr, path_nodes=self.path_nodes[flat],
            meta=self.meta, **per_edge, **speeds,
        )  # fmt: skip


def _largest_scc(edges: RoadEdges, spec: RegionSpec) -> RoadEdges:
    """The edges of the largest strongly connected component (osmnx's
    ``largest_component(strongly=True)`` on the simplified graph), with the share of
    drivable length it keeps in ``meta["scc"]`` and a warning past SCC_WARN_DROP."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    N = len(edges.node_osmid)
    used = np.zeros(N, dtype=bool)
    used[edges.u] = used[edges.v] = True
    m = coo_matrix((np.ones(len(edges), np.int8), (edges.u, edges.v)), shape=(N, N)).tocsr()
    _n, label = connected_components(m, directed=True, connection="strong")
    big = np.argmax(np.bincount(label[used])) if used.any() else -1
    kept = np.flatnonzero((label[edges.u] == big) & (label[edges.v] == big))
    total_m = float(edges.length_m.sum())
    out = edges.take(kept)
    kept_m = float(out.length_m.sum())
    share = kept_m / total_m if total_m > 0 else 1.0
    out.meta["scc"] = {
        "kept_length_share": share, "kept_length_km": kept_m / 1000,
        "drivable_length_km": total_m / 1000, "kept_nodes": int((used & (label == big)).sum()),
        "drivable_nodes": int(used.sum()),
    }  # fmt: skip
    if 1.0 - share > SCC_WARN_DROP:
        out.meta.setdefault("warnings", []).append(
            f"region {spec.name!r}: the largest strongly connected road network keeps only "
            f"{100 * share:.0f} % of the drivable length ({kept_m / 1000:.1f} of "
            f"{total_m / 1000:.1f} km); the rest cannot be both reached and left by car "
            "(one-way roads cut at the extract's border, islands): clip the extract wider"
        )
    return out


def _read_osm(spec: RegionSpec) -> OsmData:
    """:func:`read_drivable`, its errors (libosmium's RuntimeError on a truncated or
    non-OSM file) turned into a one-line :class:`InputFileError` naming the file."""
    try:
        return read_drivable(spec.osm_files)
    except (RuntimeError, OSError, ValueError) as exc:
        if "bad_alloc" in str(exc):  # libosmium out of memory: not a bad file
            raise BuildMemoryError(spec.name, available_memory_bytes()) from exc
        bad = spec.osm_files[0]
        for path in spec.osm_files if len(spec.osm_files) > 1 else ():
            try:  # which file: read each alone (on the error path only)
                read_drivable((path,))
            except (RuntimeError, OSError, ValueError):
                bad = path
                break
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputFileError(
            bad,
            f"cannot be read as OSM data ({reason})",
            "it may be truncated or not an OSM file (PBF, .osm, .osm.gz, .osm.bz2): "
            "download it again",
        ) from exc


def build_edges(spec: RegionSpec, progress: Progress | None = None) -> RoadEdges:
    """The simplified, strongly connected road edges of ``spec`` (no elevation), as osmnx
    would build and simplify them (app/graph/network.py applies its rules to arrays)."""
    say = progress or (lambda _s: None)
    say("reading OSM")
    data = _read_osm(spec)
    if not data.ways:
        msg = f"region {spec.name!r}: no drivable ways in {[str(p) for p in spec.osm_files]}"
        raise ValueError(msg)
    check_build_memory(spec.name, data)
    country, country_note = spec.country.upper(), None
    if not country:
        country, country_note = infer_country(data, spec.name)
    elif country not in LEGAL_DEFAULT_KPH:
        country_note = (f"region {spec.name!r}: country {country} has no legal speed table "
                        f"(known: {', '.join(sorted(LEGAL_DEFAULT_KPH))}): untagged roads take "
                        "the region's mean per road type")  # fmt: skip
    say("building graph")
    seg = segments_from_ways(data)
    tagged = _tag_segments(seg, data, country)
    say("simplifying")
    edges = _largest_scc(_simplified_edges(seg, tagged, data), spec)
    del seg
    _mark_roundabout_entries(edges)
    _add_names(edges, data)
    say("speed limits")
    built = read_built_up(spec.osm_files) if country in LEGAL_DEFAULT_KPH else None
    _add_speeds(edges, data, country, built)
    ring = np.isin(edges.junction.astype(str), _RING)
    edges.speed_kph[ring] = np.minimum(edges.speed_kph[ring], ROUNDABOUT_KPH)
    restrictions, skipped = parse_restrictions(data)
    # Junctions whose signals are mapped on two or more of the graph's nodes.
    clusters = tagged["clusters"]
    on = set(edges.node_osmid[edges.end_nodes()].tolist())
    signals = {n for n in clusters if n in on}
    if country_note:
        edges.meta.setdefault("warnings", []).append(country_note)
    edges.meta.update(
        country=country,
        crossing_nodes_raw=len(data.crossing_ids), restrictions=restrictions,
        restrictions_skipped=skipped, restrictions_parsed=len(data.restrictions),
        signal_clusters=len({c for c in clusters.values() if len(c & signals) > 1}),
    )  # fmt: skip
    return edges


COUNTRY_SAMPLE = 400
"""Road nodes whose nearest GeoNames place votes for a region's country (infer_country)."""


def infer_country(data: OsmData, name: str) -> tuple[str, str]:
    """The country of a region built without ``--country``, and the warning that says
    so: the most common country of the nearest GeoNames places (of 1 000+ people) to
    :data:`COUNTRY_SAMPLE` of its road nodes, evenly spread (``reverse_geocode``, offline;
    a border region takes its majority). ("", a warning) when there are no nodes."""
    n = len(data.node_lat)
    if n == 0:
        return "", f"region {name!r}: no --country given and no road node to infer it from"
    import reverse_geocode

    pick = np.linspace(0, n - 1, min(n, COUNTRY_SAMPLE)).astype(np.int64)
    pts = list(zip(data.node_lat[pick].tolist(), data.node_lon[pick].tolist(), strict=True))
    codes = [str(p.get("country_code", "")).upper() for p in reverse_geocode.search(pts)]
    values, counts = np.unique(codes, return_counts=True)
    best = int(np.argmax(counts))
    code, share = str(values[best]), counts[best] / len(codes)
    rule = "its legal speed limits fill untagged roads" if code in LEGAL_DEFAULT_KPH else (
        "it has no legal speed table here: untagged roads take the region's mean per road "
        "type")  # fmt: skip
    return code, (f"region {name!r}: no --country given; inferred {code} from the nearest "
                  f"places of {100 * share:.0f} % of {len(codes)} sampled road nodes (offline "
                  f"GeoNames); {rule}. Give --country CC to set it")  # fmt: skip


# Edge attributes whose change along a road ends a simplified edge (osmnx edge_attrs_differ).
_DIFFER = ("highway", "maxspeed", "structure", "junction")


def _simplified_edges(seg: Segments, tagged: dict[str, Any], data: OsmData) -> RoadEdges:
    """The simplified edges with osmnx's attributes (osmid, highway, oneway, junction,
    maxspeed, summed length) and ours (structure, summed crossings, the strongest end
    stop), keyed as osmnx keys parallel edges."""
    way_tags = [t for _, t in data.ways.values()]
    hw = np.array([t.get("highway") for t in way_tags], dtype=object)
    junction = np.array([t.get("junction") for t in way_tags], dtype=object)
    kph = tagged["kph"]
    stop_nodes = tagged["stop_nodes"]
    node_stop = np.zeros(seg.n_nodes, dtype=np.uint8)
    node_stop[seg.node_index(list(stop_nodes))] = list(stop_nodes.values())
    kph_code = np.where(np.isnan(kph), -1, np.round(np.nan_to_num(kph) * 100)).astype(np.int32)
    differ = [  # per way, then per segment (no Python list per segment; few codes: int32)
        codes(hw.tolist()).astype(np.int32)[seg.way], kph_code, tagged["structure"],
        codes(junction.tolist()).astype(np.int32)[seg.way],
    ]  # fmt: skip
    del kph_code
    in_file = data.node_id
    at = np.minimum(np.searchsorted(seg.node_osmid, in_file), seg.n_nodes - 1)
    simple = simplify(seg, node_stop > 0, differ, at[seg.node_osmid[at] == in_file])
    del differ, at
    es, ptr = simple.edge_segs, simple.edge_ptr
    E, starts = len(simple), ptr[:-1]
    s0 = es[starts]
    w0 = seg.way[s0]
    u, v = seg.u[s0].astype(np.int64), seg.v[es[ptr[1:] - 1]].astype(np.int64)
    # osmnx keys parallel edges by the order it adds them: direct ones, then paths.
    order = np.lexsort((np.arange(E), v, u))
    group_start = np.ones(E, dtype=bool)
    group_start[1:] = (u[order][1:] != u[order][:-1]) | (v[order][1:] != v[order][:-1])
    first_of_group = np.maximum.accumulate(np.where(group_start, np.arange(E), 0))
    key = np.empty(E, dtype=np.int64)
    key[order] = np.arange(E) - first_of_group
    osmid = seg.way_osmid[w0].copy()
    ways = seg.way[es]
    several = np.flatnonzero(np.minimum.reduceat(ways, starts) != np.maximum.reduceat(ways, starts))
    for e in several.tolist():  # osmnx lists distinct values as a Python set orders them
        osmid[e] = next(iter({int(x) for x in seg.way_osmid[ways[ptr[e] : ptr[e + 1]]].tolist()}))
    # Nodes along each edge: the first segment's tail, then every segment's head.
    path_ptr = ptr + np.arange(E + 1)
    path_nodes = np.empty(int(path_ptr[-1]), dtype=np.int64)
    path_nodes[path_ptr[:-1]] = seg.u[s0]
    path_nodes[np.arange(len(es)) + np.repeat(np.arange(1, E + 1), np.diff(ptr))] = seg.v[es]
    return RoadEdges(
        node_osmid=seg.node_osmid, node_lon=seg.node_lon, node_lat=seg.node_lat,
        node_stop=node_stop, u=u, v=v, key=key, osmid=osmid, highway=hw[w0],
        junction=junction[w0], oneway=seg.way_oneway[w0],
        length_m=np.add.reduceat(seg.length_m[es], starts),
        structure=tagged["structure"][s0],
        crossings=np.add.reduceat(tagged["crossings"][es], starts),
        end_stop=np.maximum.reduceat(tagged["end_stop"][es], starts), maxspeed_kph=kph[s0],
        path_ptr=path_ptr, path_nodes=path_nodes,
    )  # fmt: skip


def _mark_roundabout_entries(edges: RoadEdges) -> None:
    """An edge entering a roundabout from outside it ends at a roundabout stop."""
    ring = np.isin(edges.junction.astype(str), _RING)
    ring_nodes = np.zeros(len(edges.node_osmid), dtype=bool)
    ring_nodes[edges.u[ring]] = ring_nodes[edges.v[ring]] = True
    entry = ring_nodes[edges.v] & ~ring
    edges.end_stop[entry] = np.maximum(edges.end_stop[entry], STOP_ROUNDABOUT)
    at = edges.v[entry]
    edges.node_stop[at] = np.where(edges.node_stop[at] == 0, STOP_ROUNDABOUT, edges.node_stop[at])


def _add_names(edges: RoadEdges, data: OsmData) -> None:
    """``name`` and ``ref`` of every edge, from its first way's tags (the turn-by-turn
    steps' street names; an edge merged from ways of several names keeps the first's,
    since osmnx's simplification does not end an edge where the name changes)."""
    tags = [data.ways[w][1] for w in edges.osmid.tolist()]
    edges.name = np.array([str(t.get("name", "")) for t in tags], dtype=object)
    edges.ref = np.array([str(t.get("ref", "")) for t in tags], dtype=object)


def street_name_table(names: np.ndarray, refs: np.ndarray) -> dict[str, np.ndarray]:
    """The edges' names and refs as indices into one table of distinct strings (sorted,
    "" first), held as UTF-8 bytes with offsets: flat arrays the cache maps like the rest."""
    table = sorted({"", *names.tolist(), *refs.tolist()})
    raw = [t.encode() for t in table]
    ptr = np.concatenate([[0], np.cumsum([len(b) for b in raw])]).astype(np.int64)
    return {
        "edge_name": np.searchsorted(table, names).astype(np.int32),
        "edge_ref": np.searchsorted(table, refs).astype(np.int32),
        "name_utf8": np.frombuffer(b"".join(raw), dtype=np.uint8).copy(),
        "name_ptr": ptr,
    }


def _add_speeds(edges: RoadEdges, data: OsmData, country: str, built: BuiltUp | None) -> None:
    """``speed_kph`` and ``speed_source`` of every edge.

    Tagged limits stand. Untagged edges take the country's legal default for their
    context (:func:`_speed_context`, :mod:`app.graph.urban`); only for a country
    without a legal table is the region's mean per highway type imputed, as osmnx's
    ``add_edge_speeds`` does (its means, of the limits as osmnx parses them).
    """
    import pandas as pd

    tagged = ~np.isnan(edges.maxspeed_kph)
    speed = np.full(len(edges), np.nan)
    speed[tagged] = [float(f"{x:.2f}") for x in edges.maxspeed_kph[tagged].tolist()]
    hw = edges.highway.astype(str)
    tagged_types = set(hw[tagged].tolist())
    # osmnx imputes a type's missing limits by the mean of its tagged edges; types with
    # no tagged edge in the region get the default table instead of the global mean.
    means = pd.Series(speed[tagged]).groupby(hw[tagged]).mean().to_dict()
    fill = {t: means.get(t, DEFAULT_HWY_KPH.get(t, DEFAULT_FALLBACK_KPH)) for t in set(hw.tolist())}
    untagged = np.flatnonzero(~tagged)
    speed[untagged] = [fill[t] for t in hw[untagged].tolist()]
    source = np.where(tagged, SPEED_TAG, np.where(np.isin(hw, list(tagged_types)),
                                                  SPEED_REGION_MEAN, SPEED_TABLE))  # fmt: skip
    edges.speed_kph, edges.speed_source = speed, source.astype(np.uint8)
    if country.upper() not in LEGAL_DEFAULT_KPH or not len(untagged):
        return
    lines = [edges.lonlat(e) for e in untagged.tolist()]
    on = edges.end_nodes()
    lat0 = float(np.mean(edges.node_lat[on]))
    share = built_up_share(built, lines, lat0) if built is not None else np.zeros(len(lines))
    for e, sh in zip(untagged.tolist(), share, strict=True):
        tags = data.ways[int(edges.osmid[e])][1]
        context, src = speed_context(tags, str(edges.highway[e]), float(sh), country)
        speed[e] = legal_default_kph(country, context)
        edges.speed_source[e] = src


def edges_to_arrays(edges: RoadEdges, spec: RegionSpec, progress: Progress | None = None) -> dict:
    """Arrays and summary of built edges (sorted by tail node: CSR by ``node_out_ptr``)."""
    say = progress or (lambda _s: None)
    say("arrays")
    on = edges.end_nodes()
    index = np.full(len(edges.node_osmid), -1, dtype=np.int64)
    index[on] = np.arange(len(on))
    order = np.lexsort((edges.key, index[edges.v], index[edges.u]))
    edges = edges.take(order)
    E = len(edges)
    highway = edges.highway.astype(str)
    highway_names = sorted(set(highway.tolist()))
    edge_u = index[edges.u].astype(np.int32)
    arrays: dict[str, np.ndarray] = {
        "node_osmid": edges.node_osmid[on],
        "node_lon": edges.node_lon[on],
        "node_lat": edges.node_lat[on],
        "node_stop": edges.node_stop[on],
        "edge_u": edge_u,
        "edge_v": index[edges.v].astype(np.int32),
        "edge_key": edges.key.astype(np.int32),
        "edge_osmid": edges.osmid.astype(np.int64),
        "edge_length_m": edges.length_m.astype(np.float64),
        "edge_speed_kph": edges.speed_kph.astype(np.float64),
        "edge_speed_tagged": ~np.isnan(edges.maxspeed_kph),
        "edge_speed_source": edges.speed_source.astype(np.uint8),
        "edge_structure": edges.structure.astype(np.uint8),
        "edge_highway": np.searchsorted(highway_names, highway).astype(np.int16),
        "edge_end_stop": edges.end_stop.astype(np.uint8),
        "edge_crossings": edges.crossings.astype(np.int32),
        "edge_oneway": edges.oneway.astype(bool),
        "edge_roundabout": np.isin(edges.junction.astype(str), _RING),
        **street_name_table(edges.name, edges.ref),
    }
    arrays["node_out_ptr"] = np.concatenate(
        [[0], np.cumsum(np.bincount(edge_u, minlength=len(on)))]
    ).astype(np.int64)
    arrays["geom_ptr"] = edges.path_ptr
    arrays["geom_lon"] = edges.node_lon[edges.path_nodes]
    arrays["geom_lat"] = edges.node_lat[edges.path_nodes]
    starts = arrays["geom_ptr"][:-1]
    arrays["edge_min_lon"] = np.minimum.reduceat(arrays["geom_lon"], starts)
    arrays["edge_max_lon"] = np.maximum.reduceat(arrays["geom_lon"], starts)
    arrays["edge_min_lat"] = np.minimum.reduceat(arrays["geom_lat"], starts)
    arrays["edge_max_lat"] = np.maximum.reduceat(arrays["geom_lat"], starts)

    say("elevation")
    elev_meta = _add_elevation(arrays, spec)
    say("turns")
    _add_turns(arrays)
    restriction_meta = _add_restrictions(arrays, edges)
    m = edges.meta
    meta = {
        "highway_names": highway_names,
        "stop_names": list(STOP_NAMES),
        "structure_names": list(STRUCTURE_NAMES),
        "crossing_nodes_raw": int(m.get("crossing_nodes_raw", 0)),
        "signal_clusters": int(m.get("signal_clusters", 0)),
        "road_edges": E,
        "turn_restrictions": restriction_meta,
        **elev_meta,
        "speed_source_names": list(SPEED_SOURCE_NAMES),
        "country": m.get("country", spec.country.upper()),
        "scc": m.get("scc", {}),
        "warnings": [*m.get("warnings", []), *elev_meta.get("warnings", [])],
    }
    return {"arrays": arrays, "meta": meta}


SMOOTH_WINDOW_M = 300.0
"""Moving-average window (m) of DEM heights along each edge before grades are taken, the
end nodes keeping their own (0 = none). SRTM sampled along mountain roads climbs and
dips by the terrain beside the road; docs/graph.md measures the window on Andorra."""

_DENSE_M = 10.0  # spacing (m) of the height samples the along-road smoothing averages


def _no_elevation(arrays: dict[str, np.ndarray], spec: RegionSpec, P: int) -> dict[str, Any]:
    N, E = len(arrays["node_lon"]), len(arrays["edge_length_m"])
    arrays["node_elev_m"] = np.zeros(N)
    arrays["node_elev_source"] = np.zeros(N, dtype=np.uint8)
    arrays["gp_grade"] = np.zeros(P)
    for name in ("edge_grade", "edge_rise_m", "edge_fall_m"):
        arrays[name] = np.zeros(E)
    msg = (
        f"region {spec.name!r} has no elevation (no DEM file): every road is taken as flat; "
        "build it with --dem FILE (SRTM .hgt/.hgt.zip or GeoTIFF) for grades"
    )
    return {
        "has_elevation": False, "clipped_pieces": 0, "clipped_edges": 0,
        "max_abs_grade_clip": MAX_ABS_GRADE,
        "elevation": _coverage_meta(arrays["node_elev_source"], [], 0, 0, SMOOTH_WINDOW_M),
        "warnings": [msg],
    }  # fmt: skip


def _coverage_meta(
    node_src: np.ndarray, files: list[str], voids_filled: int, voids_left: int, window_m: float
) -> dict[str, Any]:
    counts = np.bincount(node_src, minlength=len(HEIGHT_SOURCE_NAMES))
    n = max(len(node_src), 1)
    return {
        "nodes": {name: int(counts[i]) for i, name in enumerate(HEIGHT_SOURCE_NAMES)},
        "coverage": float((counts[HEIGHT_MEASURED] + counts[HEIGHT_VOID_FILLED]) / n),
        "measured_share": float(counts[HEIGHT_MEASURED] / n),
        "dem_files": files,
        "void_pixels_filled": voids_filled,
        "void_pixels_left": voids_left,
        "smoothing_window_m": window_m,
    }


def _smooth_along_edges(
    h: np.ndarray, known: np.ndarray, edge: np.ndarray, ptr: np.ndarray, spacing_m: np.ndarray,
    window_m: float,
) -> np.ndarray:  # fmt: skip
    """Moving average of equally spaced samples within each edge over known samples only
    (a centred window of ``window_m``, cut at the edge's ends), tilted linearly so that it
    meets the end samples (the nodes, which keep their DEM height): the gap between a
    node and the smoothed road beside it is spread over the edge, not over its ends."""
    idx = np.arange(len(h)) - ptr[edge]
    n = np.diff(ptr)[edge]
    k = np.floor(0.5 * window_m / spacing_m[edge]).astype(np.int64)
    lo = ptr[edge] + np.maximum(idx - k, 0)
    hi = ptr[edge] + np.minimum(idx + k, n - 1)
    csum = np.concatenate([[0.0], np.cumsum(np.where(known, h, 0.0))])
    ccnt = np.concatenate([[0], np.cumsum(known)])
    cnt = ccnt[hi + 1] - ccnt[lo]
    smooth = np.where(cnt > 0, (csum[hi + 1] - csum[lo]) / np.maximum(cnt, 1), h)
    first, last = ptr[:-1][edge], ptr[1:][edge] - 1
    frac = idx / np.maximum(n - 1, 1)
    tilt = (1 - frac) * (h[first] - smooth[first]) + frac * (h[last] - smooth[last])
    ends_known = known[first] & known[last]
    return np.where(known & ends_known, smooth + tilt, h)


_CHUNK_SAMPLES = 1 << 21  # height samples taken at once (~40 B each, transient)


def _boundary_heights(
    gx, gy, n_vertices, n_s, per_piece, length, h_start, h_end, dem, fwd
) -> tuple[np.ndarray, np.ndarray]:
    """Heights at the piece boundaries of a run of edges (their projected vertices, sample
    and piece counts, end-node heights) and whether each has a sample the DEM has no
    height for (:func:`_add_elevation`)."""
    import shapely

    E = len(n_s)
    s_ptr = np.concatenate([[0], np.cumsum(n_s)])
    s_edge = np.repeat(np.arange(E), n_s)
    s_frac = (np.arange(int(s_ptr[-1])) - s_ptr[s_edge]) / (n_s[s_edge] - 1)
    vertex_edge = np.repeat(np.arange(E), n_vertices)
    lines = shapely.linestrings(np.column_stack([gx, gy]), indices=vertex_edge)
    pts = shapely.line_interpolate_point(lines[s_edge], s_frac, normalized=True)
    sx, sy = shapely.get_coordinates(pts).T
    del pts, lines
    slon, slat = fwd.transform(sx, sy, direction="INVERSE")
    h, src = dem.sample(slon, slat)
    # Every edge starts and ends at its nodes' heights; one with a sample the DEM has no
    # height for is a straight line between them (no height is made up along it).
    first, last = s_ptr[:-1], s_ptr[1:] - 1
    h[first], h[last] = h_start, h_end
    known = src != HEIGHT_NONE
    known[first] = known[last] = True
    gap = np.bincount(s_edge, weights=~known, minlength=E) > 0
    if SMOOTH_WINDOW_M > 0:
        spacing = length / (n_s - 1)
        h = _smooth_along_edges(h, known, s_edge, s_ptr, spacing, SMOOTH_WINDOW_M)
    line = h[first][s_edge] + s_frac * (h[last] - h[first])[s_edge]
    h = np.where(gap[s_edge], line, h)
    # The piece boundaries among the samples.
    b_sel = ((np.arange(len(h)) - s_ptr[s_edge]) % per_piece[s_edge]) == 0
    return h[b_sel], gap


def _add_elevation(arrays: dict[str, np.ndarray], spec: RegionSpec) -> dict[str, Any]:
    """Node heights, per-edge grade profile (CSR), net grade, rise and fall.

    Heights are DEM samples (bilinear, on the tiles' own grid) placed along each edge's
    geometry by metric distance, smoothed along the edge (SMOOTH_WINDOW_M, end nodes
    fixed) and read at the piece boundaries; bridges and tunnels take a straight line
    between their end heights instead of the terrain. No height is made up along a road
    the DEM does not cover: nodes without a height take one height per connected patch
    of them (:func:`_patch_heights`), and an edge with a sample without height is a
    straight line between its nodes, flat inside a patch. Node heights are then brought
    within ±MAX_ABS_GRADE of each other along every edge (:func:`_consistent_node_heights`);
    piece grades are clipped to ±MAX_ABS_GRADE keeping each edge's net height change
    (:func:`_clip_keeping_net`), so heights stay a potential: every loop climbs as much
    as it descends. Rise, fall and net grade are sums over the clipped pieces.
    """
    from pyproj import Transformer

    length = arrays["edge_length_m"]
    E = len(length)
    n_pieces = np.maximum(1, np.ceil(length / PIECE_MAX_M)).astype(np.int64)
    gp_ptr = np.concatenate([[0], np.cumsum(n_pieces)]).astype(np.int64)
    P = int(gp_ptr[-1])
    piece_edge = np.repeat(np.arange(E), n_pieces)
    piece_k = np.arange(P) - gp_ptr[piece_edge]
    piece_len = length[piece_edge] / n_pieces[piece_edge]
    arrays["gp_ptr"] = gp_ptr
    arrays["gp_offset_m"] = piece_k * piece_len

    if not spec.has_elevation:
        return _no_elevation(arrays, spec, P)

    lon, lat = arrays["node_lon"], arrays["node_lat"]
    bounds = (float(lon.min()), float(lat.min()), float(lon.max()), float(lat.max()))
    dem = load_dem(spec.dem_files, bounds)
    node_h, node_src = dem.sample(lon, lat)
    n_known = int((node_src != HEIGHT_NONE).sum())
    if n_known == 0:
        msg = (
            f"region {spec.name!r}: the DEM file(s) {', '.join(map(str, spec.dem_files))} "
            f"hold no height at any of its {len(lon)} nodes (region bbox {bounds}); "
            "pass the tiles that cover it, or none for a flat region"
        )
        raise ValueError(msg)

    # The nodes' heights: the DEM's, one per patch of nodes without, then brought within
    # ±MAX_ABS_GRADE of each other along every edge (heights stay a potential).
    node_g, moved = _consistent_node_heights(
        _patch_heights(arrays, node_h, node_src != HEIGHT_NONE),
        arrays["edge_u"], arrays["edge_v"], length,
    )  # fmt: skip

    # Samples: m_e per piece (spacing <= _DENSE_M when smoothing, else the boundaries
    # only), at equal metric spacing along the geometry (local azimuthal equidistant
    # projection, so fractions of length are metres). Taken edge chunk by edge chunk
    # (an edge's samples meet only its own): at 10^6 edges they are ~10^7.
    per_piece = (
        np.maximum(1, np.ceil(piece_len[gp_ptr[:-1]] / _DENSE_M)).astype(np.int64)
        if SMOOTH_WINDOW_M > 0
        else np.ones(E, dtype=np.int64)
    )
    n_s = n_pieces * per_piece + 1
    lon0, lat0 = (bounds[0] + bounds[2]) / 2, (bounds[1] + bounds[3]) / 2
    fwd = Transformer.from_crs(
        "EPSG:4326", f"+proj=aeqd +lat_0={lat0} +lon_0={lon0} +datum=WGS84", always_xy=True
    )
    gx, gy = fwd.transform(arrays["geom_lon"], arrays["geom_lat"])
    b_ptr = np.concatenate([[0], np.cumsum(n_pieces + 1)])
    h = np.empty(int(b_ptr[-1]))
    gap = np.zeros(E, dtype=bool)
    csum = np.cumsum(n_s)
    cuts = np.searchsorted(csum, np.arange(_CHUNK_SAMPLES, csum[-1], _CHUNK_SAMPLES))
    cuts = np.unique(cuts[(cuts > 0) & (cuts < E)]).tolist()
    for e0, e1 in itertools.pairwise([0, *cuts, E]):
        sl = slice(e0, e1)
        g0, g1 = arrays["geom_ptr"][e0], arrays["geom_ptr"][e1]
        h[b_ptr[e0] : b_ptr[e1]], gap[sl] = _boundary_heights(
            gx[g0:g1], gy[g0:g1], np.diff(arrays["geom_ptr"][e0 : e1 + 1]), n_s[sl],
            per_piece[sl], length[sl], node_g[arrays["edge_u"][sl]],
            node_g[arrays["edge_v"][sl]], dem, fwd,
        )  # fmt: skip
    b_edge = np.repeat(np.arange(E), n_pieces + 1)
    b_frac = (np.arange(len(h)) - b_ptr[b_edge]) / n_pieces[b_edge]

    # Bridges and tunnels: straight between the end heights (the DEM shows the valley
    # under a bridge and the mountain over a tunnel).
    structure = arrays["edge_structure"][b_edge] != STRUCT_NONE
    h_start, h_end = h[b_ptr[:-1]][b_edge], h[b_ptr[1:] - 1][b_edge]
    h = np.where(structure, h_start + b_frac * (h_end - h_start), h)

    lo = np.arange(P) + piece_edge  # boundary index of each piece's start
    grade = (h[lo + 1] - h[lo]) / np.maximum(piece_len, 1e-9)
    over = np.abs(grade) > MAX_ABS_GRADE
    net_m = node_g[arrays["edge_v"]] - node_g[arrays["edge_u"]]
    grade = _clip_keeping_net(grade, piece_len, piece_edge, net_m, E)
    arrays["gp_grade"] = grade
    dz = grade * piece_len
    rise = np.bincount(piece_edge, weights=np.maximum(dz, 0.0), minlength=E)
    fall = np.bincount(piece_edge, weights=np.maximum(-dz, 0.0), minlength=E)
    arrays["edge_rise_m"] = rise
    arrays["edge_fall_m"] = fall
    arrays["edge_grade"] = (rise - fall) / np.maximum(length, 1e-9)
    arrays["node_elev_m"] = node_g
    arrays["node_elev_source"] = node_src
    elevation = _coverage_meta(
        node_src, [str(p) for p in spec.dem_files], dem.voids_filled, dem.voids_left,
        SMOOTH_WINDOW_M,
    )  # fmt: skip
    elevation["edges_without_height"] = int(gap.sum())
    warnings = []
    if elevation["coverage"] < 1.0:
        n = len(node_src)
        warnings.append(
            f"region {spec.name!r}: the DEM covers {100 * elevation['coverage']:.1f} % of the "
            f"nodes ({n_known} of {n}); roads where it has no height are flat, joined to "
            "the measured ones by straight ramps: add the missing DEM tiles for true grades"
        )
    return {
        "has_elevation": True,
        "clipped_pieces": int(over.sum()),
        "clipped_edges": int(np.unique(piece_edge[over]).size),
        "voids_filled": dem.voids_filled,
        "max_abs_grade_clip": MAX_ABS_GRADE,
        "nodes_lowered_or_raised": int(np.count_nonzero(moved > 1e-6)),
        "max_node_height_change_m": float(moved.max(initial=0.0)),
        "elevation": elevation,
        "warnings": warnings,
    }


def _patch_heights(
    arrays: dict[str, np.ndarray], node_h: np.ndarray, known: np.ndarray
) -> np.ndarray:
    """Node heights with one height for each connected patch of nodes the DEM has none
    for: the mean of the measured nodes around the patch (so the roads inside it are flat
    and the heights stay a potential; the mean of all measured nodes if none borders it)."""
    if known.all():
        return node_h.astype(np.float64)
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    N = len(node_h)
    u, v = arrays["edge_u"], arrays["edge_v"]
    inner = ~known[u] & ~known[v]
    graph = coo_matrix((np.ones(int(inner.sum())), (u[inner], v[inner])), shape=(N, N))
    _, label = connected_components(graph, directed=False)
    rim_u = known[u] & ~known[v]  # measured u, v in a patch; and the other way round
    rim_v = ~known[u] & known[v]
    patch = np.concatenate([label[v[rim_u]], label[u[rim_v]]])
    rim_h = np.concatenate([node_h[u[rim_u]], node_h[v[rim_v]]])
    n = int(label.max()) + 1
    count = np.bincount(patch, minlength=n)
    mean = np.divide(np.bincount(patch, rim_h, n), count, out=np.full(n, np.nan), where=count > 0)
    out = node_h.astype(np.float64).copy()
    fill = ~known
    out[fill] = mean[label[fill]]
    out[fill & ~np.isfinite(out)] = float(np.mean(node_h[known]))
    return out


def _consistent_node_heights(
    h_m: np.ndarray, u: np.ndarray, v: np.ndarray, length_m: np.ndarray, rounds: int = 2000
) -> tuple[np.ndarray, np.ndarray]:
    """Node heights, moved as little as this simple scheme allows, so that no edge climbs
    more than ``MAX_ABS_GRADE`` of its length between its nodes; and each node's change (m).

    Clipping piece grades alone breaks the heights' potential: around a loop through a
    clipped edge the clipped climbs and descents no longer cancel, and a loop can gain
    energy (an Andorra loop of 107 m lost 5.6 m of climb to the clip and, with
    regeneration credited near 1x, had negative energy, docs/energy.md). With the nodes
    within the limit of each other, every edge's clipped profile can keep its net height
    change (:func:`_clip_keeping_net`). Each round moves the two ends of every edge beyond
    the limit toward each other by half the excess, averaged over a node's such edges.
    Where the rounds run out first (steep terrain under a dense network: 309 098 edges
    left beyond at 10^6 edges after 2 000 rounds), :func:`_lipschitz_midpoint` finishes
    exactly.
    """
    h = h_m.copy()
    limit = MAX_ABS_GRADE * length_m
    for _ in range(rounds):
        d = h[v] - h[u]
        excess = np.abs(d) - limit
        bad = excess > 1e-9
        if not bad.any():
            break
        step = 0.5 * np.sign(d[bad]) * excess[bad]
        n = h.size
        delta = np.bincount(u[bad], step, n) - np.bincount(v[bad], step, n)
        count = np.bincount(u[bad], minlength=n) + np.bincount(v[bad], minlength=n)
        h += np.divide(delta, count, out=np.zeros(n), where=count > 0)
    else:
        h = _lipschitz_midpoint(h, u, v, length_m, MAX_ABS_GRADE)
    return h, np.abs(h - h_m)


def _lipschitz_midpoint(
    h_m: np.ndarray, u: np.ndarray, v: np.ndarray, length_m: np.ndarray, slope: float
) -> np.ndarray:
    """Heights within ``slope`` × length of each other along every edge, near ``h_m``: the
    mean of the largest such function below ``h_m``, ``min_y h(y) + slope·d(x, y)``, and the
    least above it, ``max_y h(y) - slope·d(x, y)`` (``d`` the road distance; each is a
    shortest-path search from a virtual node joined to every node at its height, and a
    mean of two functions within the slope is within it). Nodes whose edges are all within
    the slope already keep their height unless a steeper edge is within reach of it.
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    n = h_m.size
    # Road distance both ways, the shortest of parallel edges (a sparse matrix would sum
    # them); a zero-length edge gets a tiny weight (csgraph drops zeros).
    w = np.maximum(slope * np.asarray(length_m, dtype=np.float64), 1e-12)
    a, b, w = np.concatenate([u, v]), np.concatenate([v, u]), np.concatenate([w, w])
    order = np.lexsort((w, b, a))
    a, b, w = a[order], b[order], w[order]
    first = np.ones(a.size, dtype=bool)
    first[1:] = (a[1:] != a[:-1]) | (b[1:] != b[:-1])
    src = np.concatenate([a[first], np.full(n, n)])
    dst = np.concatenate([b[first], np.arange(n)])

    def lower_envelope(h: np.ndarray) -> np.ndarray:
        base = float(h.min()) - 1.0  # the virtual node's arcs must be positive
        weights = np.concatenate([w[first], h - base])
        graph = csr_matrix((weights, (src, dst)), shape=(n + 1, n + 1))
        return dijkstra(graph, directed=True, indices=n)[:n] + base

    return 0.5 * (lower_envelope(h_m) - lower_envelope(-h_m))


def _clip_keeping_net(
    grade: np.ndarray, piece_len: np.ndarray, piece_edge: np.ndarray, net_m: np.ndarray, n: int
) -> np.ndarray:
    """Piece grades clipped to ±MAX_ABS_GRADE, the height a clip removes put back on the
    edge's other pieces (in proportion to their room below the limit), so that each edge
    still climbs ``net_m`` (its nodes' height difference): heights stay a potential."""
    cap = MAX_ABS_GRADE * piece_len
    dz = np.clip(grade * piece_len, -cap, cap)
    residual = net_m - np.bincount(piece_edge, dz, n)
    sign = np.sign(residual)[piece_edge]
    room = np.maximum(cap - sign * dz, 0.0)
    total = np.bincount(piece_edge, room, n)
    share = np.divide(room, total[piece_edge], out=np.zeros_like(room), where=total[piece_edge] > 0)
    dz = dz + residual[piece_edge] * share
    return np.clip(dz / np.maximum(piece_len, 1e-9), -MAX_ABS_GRADE, MAX_ABS_GRADE)


def _add_turns(arrays: dict[str, np.ndarray]) -> None:
    """Every pair of consecutive edges (in -> out at a node) with its turn angle.

    ``turn_angle_deg`` is the signed change of heading in (-180, 180]: positive
    to the right (bearings grow clockwise), 0 straight on; ``turn_uturn`` flags
    an out edge that returns to the in edge's tail.
    """
    from osmnx.bearing import calculate_bearing

    u, v = arrays["edge_u"], arrays["edge_v"]
    out_ptr = arrays["node_out_ptr"]
    outdeg = np.diff(out_ptr)
    n_turns = outdeg[v]
    t_ptr = np.concatenate([[0], np.cumsum(n_turns)])
    t_from = np.repeat(np.arange(len(u)), n_turns)
    t_to = out_ptr[v[t_from]] + (np.arange(int(t_ptr[-1])) - t_ptr[t_from])
    gp, glon, glat = arrays["geom_ptr"], arrays["geom_lon"], arrays["geom_lat"]
    last, first = gp[1:] - 1, gp[:-1]
    b_in = calculate_bearing(glat[last - 1], glon[last - 1], glat[last], glon[last])
    b_out = calculate_bearing(glat[first], glon[first], glat[first + 1], glon[first + 1])
    angle = -((b_in[t_from] - b_out[t_to] + 180.0) % 360.0 - 180.0)
    arrays["turn_from_edge"] = t_from.astype(np.int32)
    arrays["turn_to_edge"] = t_to.astype(np.int32)
    arrays["turn_angle_deg"] = angle.astype(np.float32)
    arrays["turn_uturn"] = v[t_to] == u[t_from]


class _EdgeNodes(Sequence):
    """Each edge's OSM node ids as a list, made when asked (restrictions.edge_sequences
    reads the few edges a restriction drives)."""

    def __init__(self, node_ids: np.ndarray, ptr: np.ndarray) -> None:
        self._ids, self._ptr = node_ids, ptr

    def __len__(self) -> int:
        return len(self._ptr) - 1

    def __getitem__(self, e):
        return self._ids[self._ptr[e] : self._ptr[e + 1]].tolist()


def _add_restrictions(arrays: dict[str, np.ndarray], edges: RoadEdges) -> dict:
    """Apply the OSM turn restrictions to the turns (app/graph/restrictions.py): counts.

    Only the segments that a restriction's node path drives are looked up, so only those
    are put in the segment -> edges map (a dict and a node list per segment and edge of
    the whole region was ~0.9 GiB of Python objects at 10^6 edges)."""
    m = edges.meta
    restrictions = m.get("restrictions", [])
    node_ids = edges.node_osmid[edges.path_nodes]  # each edge's OSM nodes, edge after edge
    ptr = edges.path_ptr
    edge_nodes = _EdgeNodes(node_ids, ptr)
    wanted = {pair for r in restrictions for p in r.paths for pair in itertools.pairwise(p)}
    a, b = node_ids[:-1], node_ids[1:]
    inside = np.ones(a.size, dtype=bool)  # a pair of positions within one edge
    inside[ptr[1:-1] - 1] = False
    heads = np.fromiter((x for x, _ in wanted), np.int64, len(wanted))
    tails = np.fromiter((y for _, y in wanted), np.int64, len(wanted))
    at = np.flatnonzero(inside & np.isin(a, heads) & np.isin(b, tails))
    edge_at = np.searchsorted(ptr, at, side="right") - 1
    seg_edges: dict[tuple[int, int], list[int]] = {}
    for x, y, e in zip(a[at].tolist(), b[at].tolist(), edge_at.tolist(), strict=True):
        if (x, y) in wanted:
            seg_edges.setdefault((x, y), []).append(e)
    forbidden, only, counts, applied = restricted_sequences(restrictions, seg_edges, edge_nodes)
    changes = apply_restrictions(arrays, forbidden, only)
    skipped = dict(m.get("restrictions_skipped", {}))
    for reason, n in counts["skipped"].items():
        skipped[reason] = skipped.get(reason, 0) + n
    return {
        "parsed": int(m.get("restrictions_parsed", 0)),
        "applied": counts["applied"],
        "skipped": dict(sorted(skipped.items())),
        "applied_ids": sorted(applied),
        **changes,
    }


def build_arrays(spec: RegionSpec, progress: Progress | None = None) -> dict:
    """Build ``spec`` from its files: ``{"arrays": {...}, "meta": {...}}``."""
    spec.check_files()
    from_files = [st for path in spec.station_files for st in read_station_file(path)]  # first
    try:
        built = edges_to_arrays(build_edges(spec, progress), spec, progress)
    except BuildMemoryError:
        raise
    except MemoryError:  # an address-space limit met before the estimate said
        pass  # raised below, once the handler's traceback (and the build's arrays) is gone
    else:
        return _add_stations(built, spec, from_files)
    raise BuildMemoryError(spec.name, available_memory_bytes())


def _add_stations(built: dict, spec: RegionSpec, from_files: list) -> dict:
    """The region's charging stations (its OSM's and ``from_files``, its station files'),
    snapped to the graph, in ``built["meta"]["stations"]`` (app/graph/stations.py)."""
    found = read_osm_stations(spec.osm_files) + from_files
    a = built["arrays"]
    kept, dropped = snap_stations(found, a["node_lat"], a["node_lon"])
    meta = built["meta"]
    meta["stations"] = [st.as_json() for st in kept]
    meta["stations_dropped"] = dropped
    if dropped:
        meta["warnings"] = [*meta.get("warnings", []),
                            f"{dropped} of {len(found)} charging stations left out: farther than "
                            f"{MAX_SNAP_M:g} m from the road graph, or private"]  # fmt: skip
    return built
