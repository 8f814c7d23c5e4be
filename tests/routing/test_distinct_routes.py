"""k routes are k different paths, on the real Andorra, Monaco and Krems graphs (Krems: a
region no routing constant was tuned on), through the HTTP contract.

Facts checked (issue 12, item 6):

* the end-offset rule (app/routing/snap.py): a point within 1 m of a node is that node,
  routes leave it on an edge out of it and arrive on an edge into it; so no route drives
  an end edge for zero length, and no two returned routes drive the same edges (before:
  every answer between two nodes held the same path two or three times, the copies
  differing by a zero-length end edge);
* no stop is charged at an end node: a route to (or from) a signal node is charged the
  signals it passes, not the one at its end (before: a copy turned onto an edge beyond
  the destination and waited 25 s at its red light);
* alternatives other than the eco and the fastest route share at most 80 % of the shorter
  route's length with every other route returned; how much the eco and the fastest share
  is in the answer (``eco_fastest_shared_pct``);
* each route lists its ``edges`` as ``[u, v, key]`` with its ``start_offset_m`` and
  ``end_offset_m``; sent back to ``/route/evaluate`` they give the same distance, time,
  stops and energies; its ``nodes`` without offsets give the whole end edges, longer by the
  offsets' rule (before: 9124 m against the 8353 m ``/route`` had reported).
"""

from __future__ import annotations

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.graph import STOP_SIGNAL, default_data_dir, load_region, region_from_files
from app.main import create_app
from app.routing.router import RegionRouter
from app.routing.snap import NODE_TOL_M
from app.settings import Settings

REGIONS = ("andorra", "monaco", "krems")


@pytest.fixture(scope="module")
def krems(graph_cache):
    osm = default_data_dir() / "osm" / "krems.osm.gz"
    return load_region(region_from_files("krems", [osm], country="AT"), cache_dir=graph_cache)


@pytest.fixture(scope="module")
def graphs(andorra, monaco, krems):
    return {"andorra": andorra, "monaco": monaco, "krems": krems}


@pytest.fixture(scope="module")
def routers(graphs):
    return {name: RegionRouter(g) for name, g in graphs.items()}


@pytest.fixture(scope="module")
def client(graphs):
    app = create_app(Settings())
    app.state.regions = dict(graphs)
    with TestClient(app) as c:
        yield c


def _at(region, node, rng=None):
    """A node's coordinates, or (with ``rng``) a point 5–20 m from it in any direction."""
    lon, lat = float(region.node_lon[node]), float(region.node_lat[node])
    if rng is not None:
        r, th = rng.uniform(5, 20), rng.uniform(0, 2 * np.pi)
        lon += r * np.cos(th) / (111_320 * np.cos(np.radians(lat)))
        lat += r * np.sin(th) / 110_540
    return {"lon": lon, "lat": lat}


def _answers(client, region, name, *, seed, n, on_nodes, signals="expected", nodes=None):
    """``n`` answers of /route (k = 3) between seeded node pairs at least 300 m apart, at
    the nodes or 5–20 m off them; each with the pair's node indices."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        a, b = (
            rng.choice(nodes, size=2) if nodes is not None else rng.integers(region.n_nodes, size=2)
        )
        dx = (
            (region.node_lon[b] - region.node_lon[a])
            * 111_320
            * np.cos(np.radians(region.node_lat[a]))
        )
        dy = (region.node_lat[b] - region.node_lat[a]) * 110_540
        if np.hypot(dx, dy) < 300:
            continue
        body = {"origin": _at(region, a, None if on_nodes else rng),
                "destination": _at(region, b, None if on_nodes else rng),
                "k": 3, "signals": signals, "region": name}  # fmt: skip
        resp = client.post("/route", json=body)
        if resp.status_code == 404:  # no route, or both off-points on one place
            continue
        assert resp.status_code == 200, resp.text
        out.append((int(a), int(b), resp.json()))
    return out


def _driven(rr, route):
    """{edge index: (from m, to m)} of what a route drives of each edge."""
    edges = rr.edges_from_keys(route["edges"])
    L = rr.region.edge_length_m
    part = {e: (0.0, float(L[e])) for e in edges}
    part[edges[0]] = (route["start_offset_m"], part[edges[0]][1])
    part[edges[-1]] = (part[edges[-1]][0], route["end_offset_m"])
    return part


def _shared(rr, a, b):
    """Share of the shorter route's length that two routes drive in common."""
    pa, pb = _driven(rr, a), _driven(rr, b)
    both = sum(max(min(pa[e][1], pb[e][1]) - max(pa[e][0], pb[e][0]), 0.0) for e in pa.keys() & pb)
    length = [sum(hi - lo for lo, hi in p.values()) for p in (pa, pb)]  # exact, not rounded
    return both / min(length)


def _check_answer(rr, data):
    """The answer's routes are different paths (see the module docstring)."""
    routes = data["routes"]
    L = rr.region.edge_length_m
    paths = [tuple(map(tuple, r["edges"])) for r in routes]
    assert len(set(paths)) == len(paths), "two routes drive the same edges"
    for r in routes:
        edges = rr.edges_from_keys(r["edges"])
        # No end edge is driven for zero length (the copies' trick).
        assert 0.0 <= r["start_offset_m"] < L[edges[0]]
        assert 0.0 < r["end_offset_m"] <= L[edges[-1]]
        assert r["nodes"] == rr.node_ids(edges)
    eco = next(r for r in routes if r["eco"])
    fastest = next(r for r in routes if r["fastest"])
    for r in routes:
        if not (r["eco"] or r["fastest"]):
            for other in routes:
                if other is not r:
                    assert _shared(rr, r, other) <= 0.8 + 1e-9
    # (The answer's percentages are rounded to 0.01.)
    assert data["eco_fastest_shared_pct"] == pytest.approx(100.0 * _shared(rr, eco, fastest),
                                                           abs=0.005 + 1e-9)  # fmt: skip
    return len(routes)


@pytest.mark.parametrize("name", REGIONS)
def test_k_routes_between_nodes_are_different_paths(client, graphs, routers, name):
    region, rr = graphs[name], routers[name]
    ids = region.node_osmid
    counts = []
    for a, b, data in _answers(client, region, name, seed=3, n=16, on_nodes=True):
        counts.append(_check_answer(rr, data))
        assert data["snap"]["origin"]["node"] == ids[a]
        assert data["snap"]["destination"]["node"] == ids[b]
        for r in data["routes"]:
            # From the origin node on an edge out of it, to the destination node on one in.
            assert r["edges"][0][0] == ids[a] and r["start_offset_m"] == 0.0
            assert r["edges"][-1][1] == ids[b]
            assert r["end_offset_m"] == pytest.approx(rr.region.edge_length_m[
                rr.edges_from_keys(r["edges"][-1:])[0]], abs=1e-9)  # fmt: skip
            assert r["nodes"][0] == ids[a] and r["nodes"][-1] == ids[b]
    # Not vacuous: many answers hold alternatives (Andorra's valleys give fewer: 5 of its
    # first 10 pairs on the builder-5 graph).
    assert sum(c >= 2 for c in counts) >= 6, counts


@pytest.mark.parametrize("name", REGIONS)
def test_k_routes_between_points_off_the_network_are_different_paths(client, graphs, routers, name):
    region, rr = graphs[name], routers[name]
    answers = _answers(client, region, name, seed=4, n=10, on_nodes=False)
    counts = [_check_answer(rr, data) for _, _, data in answers]
    assert sum(c >= 2 for c in counts) >= 6, counts


@pytest.mark.parametrize("name", ["krems", "monaco"])
def test_no_stop_is_charged_at_an_end_node(client, graphs, routers, name):
    """Between traffic-signal nodes with every signal red: each route's time is that of its
    node path evaluated on its own, which charges only the signals inside it; the route
    arrives on an edge into the destination (whose signal it does not wait at)."""
    region, rr = graphs[name], routers[name]
    signal_nodes = np.unique(region.edge_v[region.edge_end_stop == STOP_SIGNAL])
    arrive_at_signal = 0
    for _a, b, data in _answers(client, region, name, seed=8, n=6, on_nodes=True, signals="red",
                                nodes=signal_nodes):  # fmt: skip
        for r in data["routes"]:
            edges = rr.edges_from_keys(r["edges"])
            inner = region.edge_end_stop[edges[:-1]]
            assert r["stops"]["signal"] == np.count_nonzero(inner == STOP_SIGNAL)
            assert region.edge_v[edges[-1]] == b
            arrive_at_signal += int(region.edge_end_stop[edges[-1]] == STOP_SIGNAL)
            alone = client.post("/route/evaluate", json={"nodes": r["nodes"], "signals": "red",
                                                         "region": name}).json()  # fmt: skip
            # Both rounded (0.1 s, 1 Wh; app/api/routes.py): at most a unit apart.
            assert alone["ttt_s"] == pytest.approx(r["ttt_s"], abs=0.1 + 1e-9)
            assert alone["energy_kwh"] == pytest.approx(r["energy_kwh"], abs=1e-3 + 1e-9)
            assert alone["stops"] == r["stops"]
    assert arrive_at_signal >= 3  # the routes do come in on a signal approach


@pytest.mark.parametrize("name", REGIONS)
def test_route_and_evaluate_agree_on_a_path(client, graphs, routers, name):
    region, rr = graphs[name], routers[name]
    L = region.edge_length_m
    n_cut = 0
    for _, _, data in _answers(client, region, name, seed=6, n=4, on_nodes=False):
        for r in data["routes"]:
            base = {"signals": "expected", "region": name}
            back = client.post("/route/evaluate", json={
                **base, "edges": r["edges"], "start_offset_m": r["start_offset_m"],
                "end_offset_m": r["end_offset_m"]}).json()  # fmt: skip
            # (To 1e-6: a path synthesized alone or in a batch with other candidates, at
            # other times and positions, differs by rounding: 1e-10 before issue 11's
            # synthesis and predictive model, 2.5e-7 since, with or without vehicle limits;
            # the answers round it to 0.1 m, 0.1 s and 1 Wh: then at most a unit apart.)
            for key in ("distance_m", "ttt_s", "energy_kwh", "energy_full_kwh", "tractive_kwh"):
                unit = 1e-3 if key.endswith("kwh") else 0.1
                assert back[key] == pytest.approx(r[key], abs=unit + 1e-9), key
            for key in ("stops", "nodes", "edges", "start_offset_m", "end_offset_m"):
                assert back[key] == r[key], key
            assert back["geometry"] == r["geometry"]
            # The nodes with the offsets: the same path (of parallel edges, the shortest).
            by_nodes = client.post("/route/evaluate", json={
                **base, "nodes": r["nodes"], "start_offset_m": r["start_offset_m"],
                "end_offset_m": r["end_offset_m"]}).json()  # fmt: skip
            if by_nodes["edges"] == r["edges"]:
                assert by_nodes["distance_m"] == r["distance_m"]
            # Without offsets, the whole end edges: longer by what the route leaves of them.
            edges = rr.edges_from_keys(r["edges"])
            whole = client.post("/route/evaluate", json={**base, "edges": r["edges"]}).json()
            left = r["start_offset_m"] + L[edges[-1]] - r["end_offset_m"]
            if len(edges) > 1:
                assert whole["distance_m"] == pytest.approx(r["distance_m"] + left, abs=0.1 + 1e-9)
            n_cut += left > 1.0
    assert n_cut >= 3  # routes that start or end inside an edge


def test_evaluate_takes_the_parallel_edge_named(client, andorra, routers):
    r = andorra
    rr = routers["andorra"]

    def ends(e):
        return int(r.node_osmid[r.edge_u[e]]), int(r.node_osmid[r.edge_v[e]])

    # A parallel edge (key > 0) longer or shorter than its key-0 sibling by over a metre.
    L = r.edge_length_m
    e = next(int(e) for e in np.flatnonzero(r.edge_key > 0)
             if abs(L[e] - L[rr.find_edge(*ends(e), 0)]) > 1.0)  # fmt: skip
    (u, v), key = ends(e), int(r.edge_key[e])
    by_key = client.post("/route/evaluate", json={"edges": [[u, v, key]], "region": "andorra"})
    assert by_key.status_code == 200, by_key.text
    assert by_key.json()["distance_m"] == pytest.approx(r.edge_length_m[e], abs=0.05 + 1e-9)
    assert by_key.json()["edges"] == [[u, v, key]]
    by_nodes = client.post("/route/evaluate", json={"nodes": [u, v], "region": "andorra"}).json()
    parallel = [
        x for x in range(r.n_edges) if r.edge_u[x] == r.edge_u[e] and r.edge_v[x] == r.edge_v[e]
    ]
    assert by_nodes["distance_m"] == pytest.approx(min(r.edge_length_m[parallel]), abs=0.05 + 1e-9)


def test_evaluate_edge_errors_name_the_field(client, monaco):
    r = monaco
    e = int(np.argmax(r.edge_length_m))
    u, v, k = int(r.node_osmid[r.edge_u[e]]), int(r.node_osmid[r.edge_v[e]]), int(r.edge_key[e])
    L = float(r.edge_length_m[e])
    nxt = int(np.flatnonzero(r.edge_u == r.edge_v[e])[0])
    w = int(r.node_osmid[r.edge_v[nxt]])

    def post(**body):
        return client.post("/route/evaluate", json={"region": "monaco", **body})

    cases = [
        ({"edges": [[u, v, 99]]}, 404, "edges"),  # no such key
        ({"edges": [[u, v, k], [u, v, k]]}, 404, "edges"),  # do not meet
        ({"edges": [[u, v, k]], "nodes": [u, v]}, 422, "nodes"),  # both
        ({}, 422, "nodes"),  # neither
        ({"edges": [[u, v, k]], "start_offset_m": -1.0}, 422, "start_offset_m"),
        ({"edges": [[u, v, k]], "end_offset_m": L + 1.0}, 422, "end_offset_m"),
        ({"edges": [[u, v, k]], "start_offset_m": 50.0, "end_offset_m": 20.0}, 422, "end_offset_m"),
        # An end edge driven for nothing: end where the path really ends.
        ({"nodes": [u, v, w], "end_offset_m": 0.0}, 422, "end_offset_m"),
        ({"nodes": [u, v, w], "start_offset_m": L}, 422, "start_offset_m"),
        ({"edges": [[u, v]]}, 422, "edges"),
    ]
    for body, status, field in cases:
        resp = post(**body)
        assert resp.status_code == status, (body, resp.text)
        assert field in resp.json()["detail"][0]["loc"], (body, resp.json())
    ok = post(edges=[[u, v, k]], start_offset_m=10.0, end_offset_m=L - 10.0)
    assert ok.status_code == 200
    assert ok.json()["distance_m"] == pytest.approx(L - 20.0, abs=0.05 + 1e-9)  # to 0.1 m


def test_origin_and_destination_on_one_point_are_refused(client, krems):
    p = _at(krems, 5)
    resp = client.post("/route", json={"origin": p, "destination": p, "region": "krems"})
    assert resp.status_code == 404
    assert resp.json()["detail"][0]["loc"] == ["body", "destination"]
    assert "same point" in resp.json()["detail"][0]["msg"]


def test_the_end_offset_rule_of_snapping(routers):
    """On Monaco: a point at a node, or within NODE_TOL_M of it along an edge, snaps to the
    node (starts on every edge out of it, ends on every edge into it); a point inside an
    edge snaps onto the edge and its reverse twin, at their offsets, and nowhere else."""
    rr = routers["monaco"]
    r = rr.region
    L = r.edge_length_m
    # Edges of a two-way way (the reverse edge: same way, ends swapped), long enough.
    way = np.column_stack((r.edge_osmid, r.edge_u, r.edge_v)).tolist()
    pairs = {tuple(x) for x in way}
    two_way = [e for e in np.flatnonzero(L > 60).tolist()
               if (way[e][0], way[e][2], way[e][1]) in pairs][:20]  # fmt: skip
    assert len(two_way) >= 10
    for e in two_way:
        n = int(r.edge_u[e])
        out = set(np.flatnonzero(r.edge_u == n).tolist())
        into = set(np.flatnonzero(r.edge_v == n).tolist())
        lo, hi = r.geom_ptr[e], r.geom_ptr[e + 1]
        lon, lat = r.geom_lon[lo:hi], r.geom_lat[lo:hi]
        for frac in (0.0, 0.6 * NODE_TOL_M):
            # A point on the edge's first piece, ``frac`` m from the node.
            d = np.hypot((lon[1] - lon[0]) * 111_320 * np.cos(np.radians(lat[0])),
                         (lat[1] - lat[0]) * 110_540)  # fmt: skip
            t = frac / d
            s = rr.snap(
                float(lon[0] + t * (lon[1] - lon[0])), float(lat[0] + t * (lat[1] - lat[0]))
            )
            assert s.node == n
            assert set(s.start_edges) == out and set(s.start_offsets_m) == {0.0}
            assert set(s.end_edges) == into
            assert s.end_offsets_m == pytest.approx([L[x] for x in s.end_edges])
            assert (s.lon, s.lat) == (r.node_lon[n], r.node_lat[n])
        # Halfway along the edge: it and its twin, nothing at a node.
        mid = rr.path_coordinates([e], L[e] / 2, L[e] / 2)[0]
        s = rr.snap(*mid)
        assert s.node is None
        assert e in s.start_edges and len(s.start_edges) >= 2
        assert s.start_edges == s.end_edges
        assert all(
            NODE_TOL_M < o < L[x] - NODE_TOL_M for x, o in zip(s.edges, s.offsets_m, strict=True)
        )
