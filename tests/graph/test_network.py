"""The array builder (app/graph/network.py) against osmnx itself on real extracts.

osmnx 2's graph_from_xml and simplify_graph are the reference: the same OSM data, written
as the XML osmnx reads, must give the same segments (node pairs, keys, lengths) and the
same simplified edges (end nodes, keys, the OSM nodes they pass, lengths).
"""

from __future__ import annotations

import itertools

import numpy as np
import osmnx as ox
import pytest

from app.graph import default_data_dir
from app.graph.build import _NODE_HIGHWAY_STOP
from app.graph.network import Adjacency, codes, segments_from_ways, simplify
from app.graph.osm import WAY_TAG_KEYS, read_drivable

EXTRACTS = {
    "monaco": "osm/monaco.osm.gz",
    "krems": "osm/krems.osm.gz",
    "moscow": "osm/moscow.osm.gz",
    "andorra-2021": "osm/andorra-2021.osm.pbf",
}


@pytest.fixture(scope="module", params=sorted(EXTRACTS))
def both(request, tmp_path_factory):
    """(OsmData, our segments, osmnx's unsimplified graph) of one extract."""
    path = default_data_dir() / EXTRACTS[request.param]
    data = read_drivable((path,))
    xml = tmp_path_factory.mktemp(request.param) / "drive.osm"
    data.write_xml(xml)
    old = ox.settings.useful_tags_way
    ox.settings.useful_tags_way = list(WAY_TAG_KEYS)
    try:
        G = ox.graph_from_xml(xml, simplify=False, retain_all=True)
    finally:
        ox.settings.useful_tags_way = old
    return request.param, data, segments_from_ways(data), G


def test_segments_are_osmnx_edges(both):
    """Every osmnx edge (u, v, key) is one of our segments, with its length to 1e-9 m, its
    way, and the same number of them (keys count parallel segments in insertion order)."""
    name, _data, seg, G = both
    osm = seg.node_osmid
    key = {}
    ours = {}
    for s in range(len(seg.u)):
        uv = (int(osm[seg.u[s]]), int(osm[seg.v[s]]))
        k = key.get(uv, 0)
        key[uv] = k + 1
        ours[(*uv, k)] = s
    assert len(ours) == G.number_of_edges() > 500, name
    for u, v, k, d in G.edges(keys=True, data=True):
        s = ours[(u, v, k)]
        assert abs(seg.length_m[s] - d["length"]) <= 1e-9, (name, u, v, k)
        assert int(seg.way_osmid[seg.way[s]]) == d["osmid"]
        assert bool(seg.way_oneway[seg.way[s]]) == d["oneway"]


def test_simplified_edges_are_osmnx_edges(both):
    """With stop nodes kept and highway, junction and the raw maxspeed tag as attributes
    that end an edge (as app.graph.build simplifies), the simplified edges equal osmnx's:
    the same (u, v, key), the same OSM nodes on each, the same summed length."""
    name, data, seg, G = both
    G = G.copy()
    stops = [n for n, t in data.node_tags.items() if t.get("highway") in _NODE_HIGHWAY_STOP]
    stops = [n for n in stops if n in G]
    for n in stops:
        G.nodes[n]["eco_stop"] = 1
    attrs = ["highway", "junction", "maxspeed"]
    H = ox.simplify_graph(
        G, node_attrs_include=["eco_stop"], edge_attrs_differ=attrs, track_merged=True
    )
    keep = np.zeros(seg.n_nodes, dtype=bool)
    keep[seg.node_index(stops)] = True
    tags = [t for _, t in data.ways.values()]
    differ = [codes([tags[w].get(a) for w in seg.way.tolist()]) for a in attrs]
    # The file's node order, which fixes the order osmnx finds its paths in.
    order = seg.node_index(data.node_id[np.isin(data.node_id, seg.node_osmid)])
    simple = simplify(seg, keep, differ, order)
    osm = seg.node_osmid
    ours: dict[tuple[int, int, int], tuple[tuple[int, ...], float]] = {}
    key: dict[tuple[int, int], int] = {}
    for e in range(len(simple)):
        run = simple.edge_segs[simple.edge_ptr[e] : simple.edge_ptr[e + 1]]
        nodes = tuple(int(x) for x in osm[np.concatenate([seg.u[run[:1]], seg.v[run]])])
        uv = (nodes[0], nodes[-1])
        k = key.get(uv, 0)
        key[uv] = k + 1
        ours[(*uv, k)] = (nodes, float(sum(seg.length_m[run].tolist())))
    theirs = {}
    for u, v, k, d in H.edges(keys=True, data=True):
        merged = d.get("merged_edges")
        nodes = (merged[0][0], *(b for _a, b in merged)) if merged else (u, v)
        theirs[(u, v, k)] = (tuple(int(x) for x in nodes), d["length"])
    assert len(theirs) > 100, name
    assert ours.keys() == theirs.keys(), name
    for uvk, (nodes, length) in theirs.items():
        assert ours[uvk][0] == nodes, (name, uvk)
        assert abs(ours[uvk][1] - length) <= 1e-9 * max(1.0, length), (name, uvk)
    merged = sum(1 for nodes, _ in theirs.values() if len(nodes) > 2)
    assert merged > 0.3 * len(theirs), name  # the paths were really walked


def test_adjacency_is_the_neighbour_dict(both):
    """The CSR adjacency reads as the dict of dicts it replaces: every node's undirected
    neighbours with the shorter length of parallel segments."""
    name, _data, seg, G = both
    want: dict[int, dict[int, float]] = {}
    for a, b, d in G.edges(data=True):
        for x, y in ((a, b), (b, a)):
            nb = want.setdefault(x, {})
            nb[y] = min(float(d["length"]), nb.get(y, float("inf")))
    got = Adjacency(seg)
    assert len(got) == len(want), name
    for node in itertools.islice(want, 0, None, 7):
        assert got[node] == pytest.approx(want[node], abs=1e-9), (name, node)
    assert 1 not in got and -5 not in got
