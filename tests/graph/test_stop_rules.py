"""Which approaches a stop, give-way sign or signal binds (OSM tagging conventions).

Sources: the OSM wiki's ``highway=stop`` / ``highway=give_way`` /
``highway=traffic_signals`` pages (a sign on a junction node without ``direction``
applies to the minor road(s); ``direction=forward|backward`` along or against the
way; ``stop=all`` an all-way stop; signals of one junction mapped on several nodes
"can cause routing algorithms to interpret two or more individual traffic signals
where in reality traffic signals only apply once to crossing traffic",
Key:traffic_signals:direction) and Key:direction (degrees or a cardinal point: the
way the sign faces, 0 = north). The real-data cases name their OSM nodes; none of
the Krems or Moscow signs carries a ``direction``, so the tagged cases use Helsinki's
signals (the only tagged ones in the extracts) and a Krems stop sign re-tagged in an
overlay file.
"""

from __future__ import annotations

import itertools
import math

import networkx as nx
import numpy as np
import osmium
import pytest

from app.energy import load_vehicle
from app.graph import STOP_SIGNAL, STOP_STOP, default_data_dir, load_region, region_from_files
from app.graph.regions import builtin_regions
from app.graph.stops import (
    SIGNAL_CLUSTER_M,
    STOP_GIVE_WAY,
    faces,
    parse_direction,
    rank,
    stop_applies,
)
from app.routing.router import RegionRouter, RouteOptions

PRIMARY, RESIDENTIAL = rank("primary"), rank("residential")


def _applies(tags, code, forward=True, approach=RESIDENTIAL, ranks=(RESIDENTIAL, PRIMARY),
             junction=True, heading=0.0, toward=None):  # fmt: skip
    return stop_applies(tags, code, forward=forward, heading_deg=heading, approach_rank=approach,
                        rank_range=ranks, junction=junction, toward_junction=toward)  # fmt: skip


def test_junction_sign_binds_the_minor_approach_only():
    assert _applies({}, STOP_STOP)
    assert not _applies({}, STOP_STOP, approach=PRIMARY)
    assert not _applies({}, STOP_GIVE_WAY, forward=False, approach=PRIMARY)
    # Every road of the same rank: no minor one, the sign binds all.
    assert _applies({}, STOP_STOP, ranks=(RESIDENTIAL, RESIDENTIAL))


def test_all_way_stop_and_forward_backward():
    assert _applies({"stop": "all"}, STOP_STOP, approach=PRIMARY)
    fwd = {"direction": "forward"}
    assert _applies(fwd, STOP_STOP, approach=PRIMARY)
    assert not _applies(fwd, STOP_STOP, forward=False)
    sig = {"traffic_signals:direction": "backward"}
    assert _applies(sig, STOP_SIGNAL, forward=False, junction=False)
    assert not _applies(sig, STOP_SIGNAL, junction=False)
    assert not _applies({"stop:direction": "backward"}, STOP_STOP, junction=False)


def test_degrees_and_cardinal_points_are_the_way_the_sign_faces():
    # Key:direction: "Stop sign facing north-north-west: direction=NNW"; it is read by
    # traffic heading south-south-east (157.5°).
    assert parse_direction({"direction": "NNW"}, STOP_STOP) == 337.5
    assert parse_direction({"direction": "south"}, STOP_STOP) == 180.0
    assert parse_direction({"direction": "270"}, STOP_GIVE_WAY) == 270.0
    assert parse_direction({"direction": "both"}, STOP_STOP) == "both"
    assert parse_direction({"direction": "up"}, STOP_STOP) is None
    assert faces(337.5, 157.5) and faces(337.5, 200.0) and not faces(337.5, 337.5)
    sign = {"direction": "90"}  # faces east: binds westbound traffic
    assert _applies(sign, STOP_STOP, approach=PRIMARY, heading=270.0)
    assert not _applies(sign, STOP_STOP, heading=90.0)
    assert not _applies(sign, STOP_STOP, heading=0.0)


def test_a_sign_near_one_junction_binds_traffic_towards_it():
    assert _applies({}, STOP_STOP, junction=False, toward=True)
    assert not _applies({}, STOP_STOP, junction=False, toward=False)
    # Mid-way, or between two junctions: both directions.
    assert _applies({}, STOP_STOP, forward=False, junction=False, toward=None)


def _in_edges(region, osm_id):
    """{tail OSM id: end stop code} of the road edges into node ``osm_id``."""
    ids = region.node_osmid
    i = int(np.searchsorted(ids, osm_id))
    assert ids[i] == osm_id
    e = np.flatnonzero(region.edge_v[: region.n_road_edges] == i)
    return {int(ids[region.edge_u[x]]): int(region.edge_end_stop[x]) for x in e}


# Krems stop signs on a way (untagged) a few metres before a junction: (sign, junction).
KREMS_SIGNS = [(425464645, 271439074), (415560044, 271438869), (440052380, 271439115),
               (480311830, 146409264)]  # fmt: skip


@pytest.mark.parametrize(("sign", "junction"), KREMS_SIGNS)
def test_untagged_stop_sign_binds_the_approach_to_its_junction(krems, sign, junction):
    into = _in_edges(krems, sign)
    assert len(into) == 2 and into[junction] == 0  # leaving the junction: no stop
    (other,) = set(into) - {junction}
    assert into[other] == STOP_STOP  # driving towards it: stop


def test_numeric_direction_on_a_real_stop_sign(graph_cache, tmp_path_factory):
    """Krems 425464645 re-tagged ``direction=<d>`` facing the junction (so binding traffic
    that leaves it, heading away): the stop moves to that approach."""
    path = str(default_data_dir() / "osm" / "krems.osm.gz")
    sign, junction = KREMS_SIGNS[0]
    nodes = osmium.FileProcessor(path, osmium.osm.NODE)
    loc = {n.id: (n.location.lon, n.location.lat) for n in nodes if n.id in (sign, junction)}
    (x0, y0), (x1, y1) = loc[sign], loc[junction]
    bearing_to_junction = math.degrees(
        math.atan2((x1 - x0) * math.cos(math.radians(y0)), y1 - y0)
    ) % 360.0  # fmt: skip
    overlay = tmp_path_factory.mktemp("dir") / "sign.osm"
    overlay.write_text(
        f'<?xml version="1.0"?><osm version="0.6"><node id="{sign}" lon="{x0:.7f}" '
        f'lat="{y0:.7f}"><tag k="highway" v="stop"/>'
        f'<tag k="direction" v="{bearing_to_junction:.0f}"/></node></osm>'
    )
    spec = region_from_files("krems-direction", [overlay, path], country="AT")
    into = _in_edges(load_region(spec, cache_dir=graph_cache), sign)
    (other,) = set(into) - {junction}
    assert into[junction] == STOP_STOP and into[other] == 0


# Helsinki's signals with a direction tag (the only tagged ones in the extracts).
HELSINKI_TAGGED = [426911765, 426911766, 779187209, 1012497968, 3443055768, 6100704327,
                   348216801, 779194550, 6100704325]  # fmt: skip


def test_forward_backward_signals(helsinki):
    """Each tagged signal binds the approach along (forward) or against (backward) the
    way it lies on, and not the other one."""
    path = str(builtin_regions()["helsinki"].osm_files[0])
    loc, tags, around = {}, {}, {}
    for n in osmium.FileProcessor(path, osmium.osm.NODE):
        if n.location.valid():
            loc[n.id] = (n.location.lon, n.location.lat)
        if n.id in HELSINKI_TAGGED:
            tags[n.id] = {t.k: t.v for t in n.tags}
    for w in osmium.FileProcessor(path, osmium.osm.WAY):
        if "highway" not in w.tags:
            continue
        refs = [n.ref for n in w.nodes]
        for i, r in enumerate(refs):
            if r in tags:  # the way's nodes before it (forward) and after it (backward)
                b, a = around.setdefault(r, (set(), set()))
                b.update(refs[i - 1 : i] if i else [])
                a.update(refs[i + 1 : i + 2])
    graph_nodes = set(helsinki.node_osmid.tolist())
    checked = 0
    for node in [n for n in HELSINKI_TAGGED if n in graph_nodes]:
        direction = parse_direction(tags[node], STOP_SIGNAL)
        before, after = around[node]
        for e, code in _in_edge_codes(helsinki, node):
            prev = helsinki.edge_coords(e)[-2]
            for neighbours, binds in ((before, "forward"), (after, "backward")):
                if any(np.allclose(prev, loc[x], rtol=0, atol=1e-7) for x in neighbours):
                    assert (code == STOP_SIGNAL) == (direction == binds), node
                    checked += 1
    assert checked >= 6


def _in_edge_codes(region, osm_id):
    i = int(np.searchsorted(region.node_osmid, osm_id))
    e = np.flatnonzero(region.edge_v[: region.n_road_edges] == i)
    return [(int(x), int(region.edge_end_stop[x])) for x in e]


# ---------------------------------------------------------------------- signal clusters
def _clusters(region):
    """Signal nodes within SIGNAL_CLUSTER_M along the roads, joined (networkx on the built
    graph, independently of the builder), with the graph nodes on the paths between."""
    g = nx.Graph()
    for e in range(region.n_road_edges):
        u, v, w = int(region.edge_u[e]), int(region.edge_v[e]), float(region.edge_length_m[e])
        if not g.has_edge(u, v) or g[u][v]["w"] > w:
            g.add_edge(u, v, w=w)
    signals = np.flatnonzero(region.node_stop == STOP_SIGNAL).tolist()
    dist = {s: nx.single_source_dijkstra_path_length(g, s, cutoff=SIGNAL_CLUSTER_M, weight="w")
            for s in signals}  # fmt: skip
    joined = nx.Graph()
    joined.add_nodes_from(signals)
    members: dict[int, set[int]] = {s: {s} for s in signals}
    for s, t in itertools.combinations(signals, 2):
        if t in dist[s]:
            joined.add_edge(s, t)
            d_st, d_t = dist[s][t], dist[t]
            members[s] |= {x for x, d in dist[s].items() if d + d_t.get(x, math.inf) <= d_st + 1e-6}
    return [set().union(*(members[s] for s in comp))
            for comp in nx.connected_components(joined) if len(comp) > 1]  # fmt: skip


@pytest.mark.parametrize(("name", "n_clusters"), [("krems", 4), ("moscow", 7)])
def test_one_stop_per_passage_through_a_signal_cluster(request, name, n_clusters):
    """Every way through every cluster (entering edge, edges inside, leaving edge) stops
    exactly once (every approach of these clusters enters at a signal node); per node it
    would have stopped at every signal node it crosses (up to 3)."""
    region = request.getfixturevalue(name)
    clusters = _clusters(region)
    assert len(clusters) == n_clusters == region.meta["signal_clusters"]
    E = region.n_road_edges
    u, v = region.edge_u[:E], region.edge_v[:E]
    stop, node_stop = region.edge_end_stop, region.node_stop
    passages = per_node_max = 0
    for nodes in clusters:
        inside = np.isin(u, list(nodes)) & np.isin(v, list(nodes))
        entering = np.flatnonzero(~np.isin(u, list(nodes)) & np.isin(v, list(nodes)))
        assert np.all(node_stop[v[entering]] == STOP_SIGNAL)  # every approach is signalled
        for first in entering.tolist():
            stack = [[first]]
            while stack:
                walk = stack.pop()
                nxt = np.flatnonzero((u == v[walk[-1]]) & ~np.isin(np.arange(E), walk))
                for e in nxt[inside[nxt]].tolist():
                    stack.append([*walk, e])
                if not any(~inside[nxt]):
                    continue
                # The passage leaves the cluster after walk: its stops are at walk's ends.
                passages += 1
                signals = int(np.sum(stop[walk] == STOP_SIGNAL))
                assert signals == int(node_stop[v[first]] == STOP_SIGNAL), (name, walk)
                per_node_max = max(per_node_max, int(np.sum(node_stop[v[walk]] == STOP_SIGNAL)))
    assert passages > 20 and per_node_max >= 2


def test_issue_case_fastest_route_stays_on_the_expressway(krems):
    """The issue's Krems case: from the S5 at node 456788146 to node 456788139 beyond the
    junction of signal nodes 1204188756 and 83637441 (8 m apart), the red/expected
    fastest route left the S5 onto the residential hairpin 456788148 - 1204188760 -
    340025513 - 415560020 - 415560014 (4 signal stops, 190 s red). It now stays on the
    trunk through the junction, one stop for it."""
    rr = RegionRouter(krems)
    ids = krems.node_osmid

    def at(osm_id):
        i = int(np.searchsorted(ids, osm_id))
        return float(krems.node_lon[i]), float(krems.node_lat[i])

    for signals in ("red", "expected"):
        options = RouteOptions(signals=signals, k=3)
        o, d = rr.snap(*at(456788146)), rr.snap(*at(456788139))
        routes, _ = rr.route(o, d, load_vehicle("leaf-2013"), options)
        fastest = next(ev for ev in routes if ev.flags["fastest"])
        nodes = rr.node_ids(fastest.edges)
        highways = {krems.highway_names[krems.edge_highway[e]] for e in fastest.edges}
        assert "residential" not in highways and 456788148 not in nodes
        assert [1204188756, 83637441] == [n for n in nodes if n in (1204188756, 83637441)]
        assert fastest.stops["signal"] == 3  # that junction, 83637444's, 456788136
