"""The big region's small cut (benchmarks/big_region.py), built by the project's builder.

The cut holds the first four cells of the mosaic: Krems, a block of 3 x 2 Helsinki
copies, Monaco and Moscow, on the N42E001 SRTM tile. Every expected count comes from
the sources themselves: each extract built alone by the same builder (the session
fixtures of tests/conftest.py and tests/graph/conftest.py), or read from its file.
"""

from __future__ import annotations

import collections
from pathlib import Path

import numpy as np
import pytest

from app.graph import STOP_SIGNAL
from app.graph.dem import load_dem
from benchmarks.big_region import (
    NODE_STRIDE,
    REL_STRIDE,
    TILE,
    WAY_STRIDE,
    dem_path,
    read_source,
    source_paths,
    write_big_region,
)

CUT_CELLS = 4


@pytest.fixture(scope="module")
def cut(big_cut):
    mosaic, region = big_cut
    assert mosaic.cells == CUT_CELLS
    return mosaic, region


@pytest.fixture(scope="module")
def alone(helsinki, monaco, moscow, krems):
    """Each source built alone by the same builder."""
    return {"helsinki": helsinki, "monaco": monaco, "moscow": moscow, "krems": krems}


def _copies(mosaic) -> collections.Counter:
    return collections.Counter(c.source for c in mosaic.copies)


def test_cut_holds_one_of_each_city_source(cut):
    mosaic, _ = cut
    assert _copies(mosaic) == {"helsinki": 6, "krems": 1, "monaco": 1, "moscow": 1}
    assert mosaic.cells == CUT_CELLS
    # Neighbouring copies only: at most 2 connectors per Delaunay pair, each 150 m or more
    # (the gap between copies) and a few km at most.
    lengths = np.array([length for *_, length in mosaic.connectors])
    assert len(lengths) >= len(mosaic.copies) - 1
    assert lengths.min() >= 100.0
    assert lengths.max() <= 10_000.0


def test_edge_count_is_the_copies_networks_plus_connectors(cut, alone):
    """Each copy keeps at least its source's strongly connected network (the builder's
    count for the source alone); connectors add their own edges and split those they
    attach to, and join a little of what the source's clip border cut off."""
    mosaic, region = cut
    expected = sum(n * alone[name].n_edges for name, n in _copies(mosaic).items())
    assert expected <= region.n_edges <= 1.15 * expected


def test_restrictions_parsed_and_applied_as_in_the_sources(cut, alone):
    mosaic, region = cut
    tr = region.meta["turn_restrictions"]
    copies = _copies(mosaic)
    parsed = sum(n * alone[k].meta["turn_restrictions"]["parsed"] for k, n in copies.items())
    applied = sum(n * alone[k].meta["turn_restrictions"]["applied"] for k, n in copies.items())
    assert tr["parsed"] == parsed  # 6 x 45 Helsinki + 106 Moscow + 9 Krems
    # Every restriction a source applies is applied in each of its copies (a connector can
    # at most bring one more manoeuvre into the strongly connected network).
    assert applied <= tr["applied"] <= 1.05 * applied
    assert tr["turns_removed"] > 0
    # Applied means gone from the turn graph: the restricted copies exist (via-way ones).
    assert region.n_edges >= region.n_road_edges


def test_signals_of_every_copy(cut, alone):
    mosaic, region = cut
    expected = sum(
        n * int((alone[k].arrays["node_stop"] == STOP_SIGNAL).sum())
        for k, n in _copies(mosaic).items()
    )
    got = int((region.arrays["node_stop"] == STOP_SIGNAL).sum())
    assert expected > 100
    assert 0.95 * expected <= got <= 1.05 * expected


def test_heights_are_the_tiles(cut):
    """Every node has a DEM height, within the tile's own range; the roads are not flat."""
    _, region = cut
    dem = load_dem((dem_path(),), TILE)
    lo, hi = float(np.nanmin(dem.elev_m)), float(np.nanmax(dem.elev_m))
    h = region.arrays["node_elev_m"]
    assert region.has_elevation
    assert region.meta["elevation"]["coverage"] == 1.0
    assert lo <= h.min() and h.max() <= hi  # SRTM N42E001: 349 .. 3100 m
    assert h.std() > 20.0
    grade = np.abs(region.arrays["gp_grade"])
    assert np.mean(grade > 0.01) > 0.5
    assert grade.max() <= 0.25 + 1e-9  # the builder's clip


def test_one_strongly_connected_network_over_every_copy(cut, alone):
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    mosaic, region = cut
    u, v = region.arrays["edge_u"], region.arrays["edge_v"]
    n = region.n_nodes
    graph = coo_matrix((np.ones(len(u)), (u, v)), shape=(n, n))
    assert connected_components(graph, directed=True, connection="strong")[0] == 1
    lon, lat = region.arrays["node_lon"], region.arrays["node_lat"]
    for copy, (x0, y0, x1, y1) in zip(mosaic.copies, mosaic.copy_bbox, strict=True):
        inside = (lon >= x0) & (lon <= x1) & (lat >= y0) & (lat <= y1)
        assert inside.sum() >= 0.95 * alone[copy.source].n_nodes, copy


def test_every_copy_keeps_its_tags_ids_and_shape(cut):
    """Read back from the PBF: each copy's ways, nodes and relations carry the source's
    tags, its restrictions' members point at the copy's own objects, and its roads keep
    their real lengths (moved, not scaled)."""
    import osmium
    from pyproj import Geod

    geod = Geod(ellps="WGS84")
    mosaic, _ = cut
    sources = {name: read_source(name, p) for name, p in source_paths().items()
               if name in _copies(mosaic)}  # fmt: skip
    ways, nodes, rels = {}, {}, {}
    for obj in osmium.FileProcessor(str(mosaic.path)):
        if obj.is_node():
            nodes[obj.id] = ({t.k: t.v for t in obj.tags}, obj.location.lon, obj.location.lat)
        elif obj.is_way():
            ways[obj.id] = ({t.k: t.v for t in obj.tags}, [n.ref for n in obj.nodes])
        else:
            rels[obj.id] = ({t.k: t.v for t in obj.tags}, [(m.type, m.ref, m.role)
                                                          for m in obj.members])  # fmt: skip
    for copy in mosaic.copies:
        src = sources[copy.source]
        nbase, wbase = copy.index * NODE_STRIDE + 1, copy.index * WAY_STRIDE + 1
        rbase = copy.index * REL_STRIDE + 1
        for k, tags in enumerate(src.way_tags):
            got_tags, refs = ways[wbase + k]
            assert got_tags == tags
            want = src.way_nodes[src.way_ptr[k] : src.way_ptr[k + 1]] + nbase
            assert refs == want.tolist()
        for k, tags in enumerate(src.node_tags):
            assert nodes[nbase + k][0] == dict(tags)
        bases = {"n": nbase, "w": wbase, "r": rbase}
        for k, (_rid, tags, members) in enumerate(src.rels):
            got_tags, got_members = rels[rbase + k]
            assert got_tags == tags
            assert got_members == [(t, bases[t] + ref, role) for t, ref, role in members]
        # Real scale: geodesic segment lengths within 0.2 % of the source's.
        a = np.delete(src.way_nodes, src.way_ptr[1:] - 1)
        b = np.delete(src.way_nodes, src.way_ptr[:-1])
        lon = np.array([nodes[nbase + i][1] for i in range(len(src.lon))])
        lat = np.array([nodes[nbase + i][2] for i in range(len(src.lat))])
        before = geod.inv(src.lon[a], src.lat[a], src.lon[b], src.lat[b])[2]
        after = geod.inv(lon[a], lat[a], lon[b], lat[b])[2]
        long = before > 20.0
        assert np.allclose(after[long], before[long], rtol=2e-3), copy


def test_same_files_same_pbf(cut, tmp_path: Path):
    """Deterministic: writing the cut again gives the same bytes."""
    mosaic, _ = cut
    again = write_big_region(tmp_path / "again.osm.pbf", cells=CUT_CELLS)
    assert again.path.read_bytes() == mosaic.path.read_bytes()


def test_heights_are_a_potential(cut):
    """Every edge's clipped profile climbs exactly its nodes' height difference, on terrain
    far steeper than the real extracts (mean |grade| 19 %), so no loop gains energy."""
    _, region = cut
    a = region.arrays
    n_pieces = np.diff(a["gp_ptr"])
    dz = a["gp_grade"] * np.repeat(a["edge_length_m"] / n_pieces, n_pieces)
    net = np.add.reduceat(dz, a["gp_ptr"][:-1])
    h = a["node_elev_m"]
    np.testing.assert_allclose(net, h[a["edge_v"]] - h[a["edge_u"]], atol=1e-6)


def test_cut_stations_are_its_sources_fuel_and_charging_stations(cut):
    """Each copy carries its source's real fuel and charging stations (read from the
    extract here), given the benchmark's chargers (FUEL_CHARGER, STATION_CHARGER)."""
    from benchmarks.big_region import FUEL_CHARGER, STATION_CHARGER, station_points

    mosaic, region = cut
    want = collections.Counter()
    for c in mosaic.copies:
        for kind, *_ in station_points(source_paths()[c.source]):
            want["type2_combo" if kind == "fuel" else "type2"] += 1
    assert "type2_combo:50" in FUEL_CHARGER and STATION_CHARGER == "type2:22"
    got = collections.Counter("type2_combo" if "type2_combo" in st.sockets else "type2"
                              for st in region.stations)  # fmt: skip
    dropped = region.meta["stations_dropped"]
    assert sum(got.values()) + dropped == sum(want.values()) > 20
    assert dropped <= 0.1 * sum(want.values())  # a station is by its road
    assert all(st.snap_m <= 300 and 0 <= st.node < region.n_nodes for st in region.stations)
