"""The contraction hierarchy is exact: its optimum is plain Dijkstra's on real regions.

The reference is :func:`app.routing.search.shortest_path` (scipy's Dijkstra on
the same reduced weights), on the planner's own weight sets
(``RegionRouter.weights``: energy with regeneration, and time). Expected facts:
the same reachability and the same optimal cost to float tolerance (rtol 1e-9:
the hierarchy adds the same float64 weights in another order) on 500 seeded
endpoint sets per region and weight set, 0 negative reduced costs, and a second
driver setting served by re-customizing the one preprocessing.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.energy.vehicle import load_vehicle
from app.routing import hierarchy as hier
from app.routing import search
from app.routing.router import RegionRouter, RouteOptions

N_PAIRS = 500
RTOL = ATOL = 1e-9  # kWh or s; summation-order round-off is ~1e-14 here


def _midpoints(region):
    lat = 0.5 * (region.node_lat[region.edge_u] + region.node_lat[region.edge_v])
    lon = 0.5 * (region.node_lon[region.edge_u] + region.node_lon[region.edge_v])
    return lat, lon


@pytest.fixture(scope="module", params=["andorra", "monaco", "krems"])
def case(request):
    rr = RegionRouter(request.getfixturevalue(request.param))
    bundle = rr.weights(load_vehicle("leaf-2013"), RouteOptions())
    h = hier.build_hierarchy(rr.graph, *_midpoints(rr.region))
    return request.param, rr, bundle, h


def _endpoint_sets(rr, seed: int, n: int):
    """Seeded queries: half random vertex sets with random costs of either sign, half
    the planner's own (snapped random nodes, their start/end edges and energy costs)."""
    rng = np.random.default_rng(seed)
    nv = rr.graph.n_vertices
    out = []
    while len(out) < n // 2:
        ns, nt = rng.integers(1, 4, size=2)
        out.append((rng.integers(nv, size=ns), rng.integers(nv, size=nt),
                    rng.uniform(-0.05, 0.05, ns), rng.uniform(-0.05, 0.05, nt),
                    bool(rng.integers(2))))  # fmt: skip
    r = rr.region
    while len(out) < n:
        a, b = rng.integers(r.n_nodes, size=2)
        o = rr.snap(float(r.node_lon[a]), float(r.node_lat[a]))
        d = rr.snap(float(r.node_lon[b]), float(r.node_lat[b]))
        if not (o.start_edges and d.end_edges):
            continue
        src, dst = np.array(o.start_edges), np.array(d.end_edges)
        out.append((src, dst, rng.uniform(0, 0.02, src.size), rng.uniform(0, 0.02, dst.size),
                    False))  # fmt: skip
    return out


def _check_same_optimum(weighting, m, queries) -> int:
    """Asserts the hierarchy's answer equals Dijkstra's on every query; returns how many
    had a route."""
    found = 0
    for i, (S, T, sc, tc, single) in enumerate(queries):
        kw = dict(source_costs=sc, target_costs=tc, allow_single_vertex=single)
        try:
            ref = search.shortest_path(weighting, S, T, **kw)
        except search.NoRouteError:
            ref = None
        try:
            got = hier.shortest_path(m, S, T, **kw)
        except search.NoRouteError:
            got = None
        assert (ref is None) == (got is None), f"query {i}: reachability differs"
        if ref is None:
            continue
        found += 1
        assert got.cost == pytest.approx(ref.cost, rel=RTOL, abs=ATOL), f"query {i}"
        # A real path of the turn graph, from a source to a target, priced as search.py does.
        assert got.vertices[0] in S and got.vertices[-1] in T
        assert np.array_equal(weighting.graph.arc_ids(got.vertices), got.arcs)
        if not single:
            assert got.vertices.size >= 2
    return found


@pytest.mark.parametrize("which", ["energy", "time"])
def test_optimum_equals_dijkstra(case, which):
    name, rr, bundle, h = case
    weighting = getattr(bundle, which)
    assert np.count_nonzero(weighting.reduced < 0) == 0
    m = h.customize(weighting)
    # Shortcuts are sums of reduced weights: never negative either.
    assert np.count_nonzero(m.up < 0) == 0 and np.count_nonzero(m.down < 0) == 0
    found = _check_same_optimum(weighting, m, _endpoint_sets(rr, 18, N_PAIRS))
    assert found >= 0.8 * N_PAIRS, f"{name}: only {found} of {N_PAIRS} queries had a route"


def test_new_setting_recustomizes(case):
    """Another max_accel is another weight set on the same preprocessing."""
    name, rr, bundle, h = case
    other = rr.weights(load_vehicle("leaf-2013"), RouteOptions(max_accel_mps2=1.0))
    m1, m2 = h.customize(bundle.energy), h.customize(other.energy)
    assert m2.hierarchy is h
    queries = _endpoint_sets(rr, 19, 100)
    _check_same_optimum(other.energy, m2, queries)
    # The new customization is not the old one: some optimum costs changed.
    changed = 0
    for S, T, sc, tc, single in queries:
        kw = dict(source_costs=sc, target_costs=tc, allow_single_vertex=single)
        try:
            a, b = hier.shortest_path(m1, S, T, **kw), hier.shortest_path(m2, S, T, **kw)
        except search.NoRouteError:
            continue
        changed += abs(a.cost - b.cost) > 1e-6
    assert changed > 0, f"{name}: max_accel 1.0 gave the same optimum everywhere"


def test_via_alternatives_guarantees(case):
    """Distinct simple routes, the first the optimum, pairwise shared length <= 80 %."""
    name, rr, bundle, h = case
    m = h.customize(bundle.energy)
    length = rr.region.edge_length_m
    several = 0
    for S, T, sc, tc, _ in _endpoint_sets(rr, 20, 60)[30:]:  # the snapped half
        try:
            routes = hier.via_alternatives(m, S, T, source_costs=sc, target_costs=tc,
                                           vertex_length_m=length, n_routes=4)  # fmt: skip
        except search.NoRouteError:
            continue
        best = search.shortest_path(bundle.energy, S, T, source_costs=sc, target_costs=tc,
                                    allow_single_vertex=False)  # fmt: skip
        assert routes[0].cost == pytest.approx(best.cost, rel=RTOL, abs=ATOL)
        assert len({r.key() for r in routes}) == len(routes)
        for i, a in enumerate(routes):
            assert np.unique(a.vertices).size == a.vertices.size
            for b in routes[:i]:
                shared = length[np.intersect1d(a.vertices, b.vertices)].sum()
                short = min(length[a.vertices].sum(), length[b.vertices].sum())
                assert shared <= 0.8 * short + 1e-9
        several += len(routes) > 1
    assert several > 0, f"{name}: no query had an alternative"


def test_rejects_foreign_weighting(andorra):
    rr = RegionRouter(andorra)
    g = search.TurnGraph([0, 1], [1, 0], n_vertices=2)
    h = hier.build_hierarchy(rr.graph, *_midpoints(rr.region))
    with pytest.raises(ValueError, match="another TurnGraph"):
        h.customize(search.reweight(g, [1.0, 1.0]))


def test_regeneration_without_phi_on_a_grid():
    """Johnson's potential alone (no physical phi): a grid turn graph whose downhill arcs
    regenerate (benchmarks/bench_search.py's energy), hundreds of arcs negative before
    reweighting; the hierarchy on the reduced costs still finds Dijkstra's optimum."""
    from benchmarks.bench_search import grid_turn_graph

    g, energy, _time, _length, _phi = grid_turn_graph(20, np.random.default_rng(3))
    weighting = search.reweight(g, energy)
    assert weighting.n_negative_after_phi > 100 and weighting.bellman_ford_rounds > 0
    n = g.n_vertices
    lat = np.arange(n) // 2 % 20 * 1e-3  # any coordinates give an exact hierarchy
    lon = np.arange(n) // 40 * 1e-3
    m = hier.build_hierarchy(g, lat, lon).customize(weighting)
    rng = np.random.default_rng(4)
    queries = [
        (rng.integers(n, size=2), rng.integers(n, size=2), rng.uniform(-0.01, 0.01, 2),
         rng.uniform(-0.01, 0.01, 2), bool(rng.integers(2)))
        for _ in range(300)
    ]  # fmt: skip
    assert _check_same_optimum(weighting, m, queries) > 250


def test_threads_share_query_labels(case):
    """A query's labels (57 bytes per vertex) are taken from a pool and given back: eight
    threads querying one after another leave one set, not eight, and their answers are
    the same as the first thread's."""
    import threading

    _name, rr, bundle, _h = case
    h = hier.build_hierarchy(rr.graph, *_midpoints(rr.region))
    m = h.customize(bundle.energy)
    src, dst = _endpoint_sets(rr, 7, 2)[0][:2]
    costs = []

    def query():
        try:
            costs.append(hier.shortest_path(m, src, dst).cost)
        except search.NoRouteError:
            costs.append(None)

    for _ in range(8):
        t = threading.Thread(target=query)
        t.start()
        t.join()
    assert len(h._free_labels) == 1
    assert costs == [costs[0]] * 8
