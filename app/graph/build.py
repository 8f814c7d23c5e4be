"""Build a region's eco graph: OSM + DEM -> numpy arrays (see docs/graph.md).

Pipeline: read drivable ways (osmnx drive filter) -> segments, unsimplified, by osmnx's
rules as arrays (app/graph/network.py) -> per-segment stop, crossing, speed and structure
attributes -> osmnx's simplification keeping stop nodes -> largest strongly connected component (its
share of the drivable length kept) -> roundabout entries -> speed limits (tags,
else the country's legal default in or out of town) -> arrays: geometry, DEM grade
profile (smoothed along the road, no height made up), turns.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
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

BUILDER_VERSION = "5"

# Stop codes (node_stop, edge_end_stop): app/graph/stops.py. Order = priority when two
# apply at one edge end.
STOP_NAMES = ("none", "give_way", "signal", "roundabout", "stop")
# Which stops the router treats as conditional (may pass without stopping) or mandatory.
STOP_KIND = {
    "signal": "conditional",
    "give_way": "conditional",
    "stop": "mandatory",
    "roundabout": "mandatory",
}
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


SCC_WARN_DROP = 0.20
"""Warn when the largest strongly connected component keeps less than 80 % of the
drivable length (one-way ends at a clip border, islands, access-restricted pockets)."""


def _largest_scc(G: Any, spec: RegionSpec) -> Any:
    """osmnx's largest strongly connected component, with the share of drivable length it
    keeps in ``G.graph["scc"]`` and a warning in ``G.graph["warnings"]`` past SCC_WARN_DROP."""
    import osmnx as ox

    total_m = float(sum(d["length"] for *_, d in G.edges(data=True)))
    H = ox.truncate.largest_component(G, strongly=True)
    kept_m = float(sum(d["length"] for *_, d in H.edges(data=True)))
    share = kept_m / total_m if total_m > 0 else 1.0
    H.graph["scc"] = {
        "kept_length_share": share, "kept_length_km": kept_m / 1000,
        "drivable_length_km": total_m / 1000, "kept_nodes": len(H), "drivable_nodes": len(G),
    }  # fmt: skip
    warnings = list(G.graph.get("warnings", []))
    if 1.0 - share > SCC_WARN_DROP:
        warnings.append(
            f"region {spec.name!r}: the largest strongly connected road network keeps only "
            f"{100 * share:.0f} % of the drivable length ({kept_m / 1000:.1f} of "
            f"{total_m / 1000:.1f} km); the rest cannot be both reached and left by car "
            "(one-way roads cut at the extract's border, islands): clip the extract wider"
        )
    H.graph["warnings"] = warnings
    return H


def _read_osm(spec: RegionSpec) -> OsmData:
    """:func:`read_drivable`, its errors (libosmium's RuntimeError on a truncated or
    non-OSM file) turned into a one-line :class:`InputFileError` naming the file."""
    try:
        return read_drivable(spec.osm_files)
    except (RuntimeError, OSError, ValueError) as exc:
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


def build_graph(spec: RegionSpec, progress: Progress | None = None) -> Any:
    """The simplified, strongly connected MultiDiGraph of ``spec`` (no elevation), as
    osmnx would build and simplify it (app/graph/network.py applies its rules to arrays)."""
    say = progress or (lambda _s: None)
    say("reading OSM")
    data = _read_osm(spec)
    if not data.ways:
        msg = f"region {spec.name!r}: no drivable ways in {[str(p) for p in spec.osm_files]}"
        raise ValueError(msg)
    say("building graph")
    seg = segments_from_ways(data)
    tagged = _tag_segments(seg, data, spec.country)
    say("simplifying")
    G = _simplified_graph(seg, tagged, data)
    del seg
    G = _largest_scc(G, spec)
    _mark_roundabout_entries(G)
    say("speed limits")
    country = spec.country.upper()
    built = read_built_up(spec.osm_files) if country in LEGAL_DEFAULT_KPH else None
    _add_speeds(G, data, country, built)
    G.graph["crossing_nodes_raw"] = len(data.crossing_ids)
    G.graph["restrictions"], G.graph["restrictions_skipped"] = parse_restrictions(data)
    G.graph["restrictions_parsed"] = len(data.restrictions)
    # Junctions whose signals are mapped on two or more of the graph's nodes.
    clusters = tagged["clusters"]
    signals = {n for n, c in clusters.items() if n in G}
    G.graph["signal_clusters"] = len({c for c in clusters.values() if len(c & signals) > 1})
    return G


# Edge attributes whose change along a road ends a simplified edge (osmnx edge_attrs_differ).
_DIFFER = ("highway", "maxspeed", "structure", "junction")


def _simplified_graph(seg: Segments, tagged: dict[str, Any], data: OsmData) -> Any:
    """The simplified MultiDiGraph (osmnx's attributes: osmid, highway, oneway, junction,
    maxspeed, length; ours: structure, crossings, end_stop; merged edges add ``xy``, their
    geometry, and ``path_nodes``, their OSM nodes)."""
    import networkx as nx

    way_tags = [t for _, t in data.ways.values()]
    hw = np.array([t.get("highway") for t in way_tags], dtype=object)
    junction = np.array([t.get("junction") for t in way_tags], dtype=object)
    kph = tagged["kph"]
    stop_nodes = tagged["stop_nodes"]
    keep = np.zeros(seg.n_nodes, dtype=bool)
    keep[seg.node_index(list(stop_nodes))] = True
    kph_code = np.where(np.isnan(kph), -1, np.round(np.nan_to_num(kph) * 100)).astype(np.int64)
    differ = [
        codes(hw[seg.way].tolist()), kph_code, tagged["structure"].astype(np.int64),
        codes(junction[seg.way].tolist()),
    ]  # fmt: skip
    in_file = data.node_id
    at = np.minimum(np.searchsorted(seg.node_osmid, in_file), seg.n_nodes - 1)
    simple = simplify(seg, keep, differ, at[seg.node_osmid[at] == in_file])
    es, ptr = simple.edge_segs, simple.edge_ptr
    starts = ptr[:-1]
    length = np.add.reduceat(seg.length_m[es], starts) if len(es) else np.empty(0)
    end_stop = np.maximum.reduceat(tagged["end_stop"][es], starts) if len(es) else length
    crossings = np.add.reduceat(tagged["crossings"][es], starts) if len(es) else length
    G = nx.MultiDiGraph(crs="epsg:4326")
    used = np.zeros(seg.n_nodes, dtype=bool)
    used[seg.u[es[ptr[:-1]]]] = used[seg.v[es[ptr[1:] - 1]]] = True
    osmid = seg.node_osmid
    for i in np.flatnonzero(used).tolist():
        n = int(osmid[i])
        attrs = {"y": float(seg.node_lat[i]), "x": float(seg.node_lon[i])}
        if n in stop_nodes:
            attrs["eco_stop"] = stop_nodes[n]
        G.add_node(n, **attrs)
    way_osmid, oneway = seg.way_osmid, seg.way_oneway
    for e in range(len(simple)):
        run = es[ptr[e] : ptr[e + 1]]
        s0 = int(run[0])
        w0 = int(seg.way[s0])
        d: dict[str, Any] = {
            "osmid": int(way_osmid[w0]), "oneway": bool(oneway[w0]), "highway": hw[w0],
            "length": float(length[e]), "structure": int(tagged["structure"][s0]),
            "crossings": int(crossings[e]), "end_stop": int(end_stop[e]),
        }  # fmt: skip
        if junction[w0] is not None:
            d["junction"] = junction[w0]
        if not np.isnan(kph[s0]):
            d["maxspeed"] = f"{kph[s0]:.2f}"
        if simple.merged[e]:
            ws = seg.way[run]
            if (ws != w0).any():  # osmnx keeps a list of the distinct values, as a set has them
                d["osmid"] = list({int(x) for x in way_osmid[ws].tolist()})
            nodes = np.concatenate([seg.u[run[:1]], seg.v[run]])
            d["xy"] = np.column_stack([seg.node_lon[nodes], seg.node_lat[nodes]])
            d["path_nodes"] = osmid[nodes]
        G.add_edge(int(osmid[seg.u[s0]]), int(osmid[seg.v[run[-1]]]), **d)
    return G


def _mark_roundabout_entries(G: Any) -> None:
    ring = {"roundabout", "circular"}
    ring_nodes = {n for u, v, d in G.edges(data=True) if d.get("junction") in ring for n in (u, v)}
    for _u, v, d in G.edges(data=True):
        if v in ring_nodes and d.get("junction") not in ring:
            d["end_stop"] = max(int(d["end_stop"]), STOP_ROUNDABOUT)
            if "eco_stop" not in G.nodes[v]:
                G.nodes[v]["eco_stop"] = STOP_ROUNDABOUT


def _add_speeds(G: Any, data: OsmData, country: str, built: BuiltUp | None) -> None:
    """``speed_kph``, ``speed_tagged`` and ``speed_source`` of every edge.

    Tagged limits stand. Untagged edges take the country's legal default for their
    context (:func:`_speed_context`, :mod:`app.graph.urban`); only for a country
    without a legal table does osmnx impute the region's mean per highway type.
    """
    import osmnx as ox

    edges = list(G.edges(keys=True, data=True))
    for *_, d in edges:
        d["speed_tagged"] = d.get("maxspeed") is not None
    tagged_types = {d["highway"] for *_, d in edges if d["speed_tagged"]}
    all_types = {d["highway"] for *_, d in edges}
    # osmnx imputes a type's missing limits by the mean of its tagged edges; types with
    # no tagged edge in the region get the default table instead of the global mean.
    hwy_speeds = {t: DEFAULT_HWY_KPH.get(t, DEFAULT_FALLBACK_KPH) for t in all_types - tagged_types}
    ox.add_edge_speeds(G, hwy_speeds=hwy_speeds, fallback=DEFAULT_FALLBACK_KPH)
    untagged = [(u, v, d) for u, v, _k, d in edges if not d["speed_tagged"]]
    for *_, d in edges:
        d["speed_source"] = (
            SPEED_TAG if d["speed_tagged"]
            else SPEED_REGION_MEAN if d["highway"] in tagged_types else SPEED_TABLE
        )  # fmt: skip
    if country.upper() not in LEGAL_DEFAULT_KPH or not untagged:
        return
    lines = [_edge_lonlat(G, u, v, d) for u, v, d in untagged]
    lat0 = float(np.mean([G.nodes[n]["y"] for n in G.nodes]))
    share = built_up_share(built, lines, lat0) if built is not None else np.zeros(len(lines))
    for (_u, _v, d), sh in zip(untagged, share, strict=True):
        wid = _first(d["osmid"])
        tags = data.ways[int(wid)][1]
        context, source = speed_context(tags, str(_first(d["highway"])), float(sh), country)
        d["speed_kph"] = legal_default_kph(country, context)
        d["speed_source"] = source
        d["speed_context"] = context


def _edge_lonlat(G: Any, u: int, v: int, d: dict) -> np.ndarray:
    xy = d.get("xy")
    if xy is None:
        return np.array([[G.nodes[u]["x"], G.nodes[u]["y"]], [G.nodes[v]["x"], G.nodes[v]["y"]]])
    return xy


def _first(value: Any) -> Any:
    return value[0] if isinstance(value, list) else value


def graph_to_arrays(G: Any, spec: RegionSpec, progress: Progress | None = None) -> dict:
    """Arrays and summary of a built graph (edges sorted by tail node: CSR by ``node_out_ptr``)."""
    say = progress or (lambda _s: None)
    say("arrays")
    osmids = np.array(sorted(G.nodes), dtype=np.int64)
    index = {int(n): i for i, n in enumerate(osmids)}
    node_lon = np.array([G.nodes[n]["x"] for n in osmids], dtype=np.float64)
    node_lat = np.array([G.nodes[n]["y"] for n in osmids], dtype=np.float64)
    node_stop = np.array([G.nodes[n].get("eco_stop", 0) for n in osmids], dtype=np.uint8)

    rows = sorted(
        ((index[u], index[v], k, d) for u, v, k, d in G.edges(keys=True, data=True)),
        key=lambda r: (r[0], r[1], r[2]),
    )
    E = len(rows)
    edge_u = np.array([r[0] for r in rows], dtype=np.int32)
    edge_v = np.array([r[1] for r in rows], dtype=np.int32)
    edge_key = np.array([r[2] for r in rows], dtype=np.int32)
    ds = [r[3] for r in rows]
    highway_names = sorted({str(_first(d["highway"])) for d in ds})
    hw_index = {h: i for i, h in enumerate(highway_names)}
    arrays: dict[str, np.ndarray] = {
        "node_osmid": osmids,
        "node_lon": node_lon,
        "node_lat": node_lat,
        "node_stop": node_stop,
        "edge_u": edge_u,
        "edge_v": edge_v,
        "edge_key": edge_key,
        "edge_osmid": np.array([int(_first(d["osmid"])) for d in ds], dtype=np.int64),
        "edge_length_m": np.array([d["length"] for d in ds], dtype=np.float64),
        "edge_speed_kph": np.array([d["speed_kph"] for d in ds], dtype=np.float64),
        "edge_speed_tagged": np.array([bool(d["speed_tagged"]) for d in ds], dtype=bool),
        "edge_speed_source": np.array([int(d.get("speed_source", 0)) for d in ds], np.uint8),
        "edge_structure": np.array([int(_first(d["structure"])) for d in ds], dtype=np.uint8),
        "edge_highway": np.array([hw_index[str(_first(d["highway"]))] for d in ds], np.int16),
        "edge_end_stop": np.array([int(d["end_stop"]) for d in ds], dtype=np.uint8),
        "edge_crossings": np.array([int(d["crossings"]) for d in ds], dtype=np.int32),
        "edge_oneway": np.array([bool(_first(d.get("oneway", False))) for d in ds], bool),
        "edge_roundabout": np.array(
            [_first(d.get("junction")) in ("roundabout", "circular") for d in ds], dtype=bool
        ),
    }
    arrays["node_out_ptr"] = np.concatenate(
        [[0], np.cumsum(np.bincount(edge_u, minlength=len(osmids)))]
    ).astype(np.int64)

    # Geometry CSR: merged edges carry their points (``xy``); others are straight.
    lon_parts, lat_parts, counts = [], [], np.empty(E, dtype=np.int64)
    for i, (u, v, _k, d) in enumerate(rows):
        xy = d.get("xy")
        if xy is None:
            xy = np.array([[node_lon[u], node_lat[u]], [node_lon[v], node_lat[v]]])
        lon_parts.append(xy[:, 0])
        lat_parts.append(xy[:, 1])
        counts[i] = len(xy)
    arrays["geom_ptr"] = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    arrays["geom_lon"] = np.concatenate(lon_parts) if E else np.empty(0)
    arrays["geom_lat"] = np.concatenate(lat_parts) if E else np.empty(0)
    starts = arrays["geom_ptr"][:-1]
    arrays["edge_min_lon"] = np.minimum.reduceat(arrays["geom_lon"], starts)
    arrays["edge_max_lon"] = np.maximum.reduceat(arrays["geom_lon"], starts)
    arrays["edge_min_lat"] = np.minimum.reduceat(arrays["geom_lat"], starts)
    arrays["edge_max_lat"] = np.maximum.reduceat(arrays["geom_lat"], starts)

    say("elevation")
    elev_meta = _add_elevation(arrays, spec)
    say("turns")
    _add_turns(arrays)
    restriction_meta = _add_restrictions(arrays, G, rows, osmids)
    meta = {
        "highway_names": highway_names,
        "stop_names": list(STOP_NAMES),
        "structure_names": list(STRUCTURE_NAMES),
        "crossing_nodes_raw": int(G.graph.get("crossing_nodes_raw", 0)),
        "signal_clusters": int(G.graph.get("signal_clusters", 0)),
        "road_edges": E,
        "turn_restrictions": restriction_meta,
        **elev_meta,
        "speed_source_names": list(SPEED_SOURCE_NAMES),
        "country": spec.country.upper(),
        "scc": G.graph.get("scc", {}),
        "warnings": [*G.graph.get("warnings", []), *elev_meta.get("warnings", [])],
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
    import shapely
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
    # projection, so fractions of length are metres).
    per_piece = (
        np.maximum(1, np.ceil(piece_len[gp_ptr[:-1]] / _DENSE_M)).astype(np.int64)
        if SMOOTH_WINDOW_M > 0
        else np.ones(E, dtype=np.int64)
    )
    n_s = n_pieces * per_piece + 1
    s_ptr = np.concatenate([[0], np.cumsum(n_s)])
    s_edge = np.repeat(np.arange(E), n_s)
    s_frac = (np.arange(int(s_ptr[-1])) - s_ptr[s_edge]) / (n_s[s_edge] - 1)
    lon0, lat0 = (bounds[0] + bounds[2]) / 2, (bounds[1] + bounds[3]) / 2
    fwd = Transformer.from_crs(
        "EPSG:4326", f"+proj=aeqd +lat_0={lat0} +lon_0={lon0} +datum=WGS84", always_xy=True
    )
    gx, gy = fwd.transform(arrays["geom_lon"], arrays["geom_lat"])
    vertex_edge = np.repeat(np.arange(E), np.diff(arrays["geom_ptr"]))
    lines = shapely.linestrings(np.column_stack([gx, gy]), indices=vertex_edge)
    pts = shapely.line_interpolate_point(lines[s_edge], s_frac, normalized=True)
    sx, sy = shapely.get_coordinates(pts).T
    slon, slat = fwd.transform(sx, sy, direction="INVERSE")
    h, src = dem.sample(slon, slat)
    # Every edge starts and ends at its nodes' heights; one with a sample the DEM has no
    # height for is a straight line between them (no height is made up along it).
    first, last = s_ptr[:-1], s_ptr[1:] - 1
    h[first], h[last] = node_g[arrays["edge_u"]], node_g[arrays["edge_v"]]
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
    h, b_edge = h[b_sel], s_edge[b_sel]
    b_frac = s_frac[b_sel]
    b_ptr = np.concatenate([[0], np.cumsum(n_pieces + 1)])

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
    return h, np.abs(h - h_m)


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


def _add_restrictions(arrays: dict[str, np.ndarray], G: Any, rows: list, osmids) -> dict:
    """Apply the OSM turn restrictions to the turns (app/graph/restrictions.py): counts."""
    edge_nodes = []
    seg_edges: dict[tuple[int, int], list[int]] = {}
    for i, (u, v, _k, d) in enumerate(rows):
        merged = d.get("path_nodes")
        nodes = merged.tolist() if merged is not None else [int(osmids[u]), int(osmids[v])]
        edge_nodes.append(nodes)
        for seg in itertools.pairwise(nodes):
            seg_edges.setdefault(seg, []).append(i)
    forbidden, only, counts, applied = restricted_sequences(
        G.graph.get("restrictions", []), seg_edges, edge_nodes
    )
    changes = apply_restrictions(arrays, forbidden, only)
    skipped = dict(G.graph.get("restrictions_skipped", {}))
    for reason, n in counts["skipped"].items():
        skipped[reason] = skipped.get(reason, 0) + n
    return {
        "parsed": int(G.graph.get("restrictions_parsed", 0)),
        "applied": counts["applied"],
        "skipped": dict(sorted(skipped.items())),
        "applied_ids": sorted(applied),
        **changes,
    }


def build_arrays(spec: RegionSpec, progress: Progress | None = None) -> dict:
    """Build ``spec`` from its files: ``{"arrays": {...}, "meta": {...}}``."""
    spec.check_files()
    G = build_graph(spec, progress)
    return graph_to_arrays(G, spec, progress)
