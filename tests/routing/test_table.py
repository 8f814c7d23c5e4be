"""Many-to-many tables (app/routing/table.py) against the point-to-point searches.

Expected facts and their sources:

* a cell is the least-cost path between its two points: the cost, the path and (so) its
  additive time and length are those of :func:`app.routing.hierarchy.shortest_path` with
  the same endpoints and costs (the reference; itself checked against Dijkstra in
  tests/routing/test_hierarchy.py), up to float summation order;
* a cell's duration and distance are the additive time and the length of that path
  (:meth:`RegionRouter.additive_cost` and the edge lengths, by hand below);
* a point to itself is 0; a point no arc leaves reaches nothing (``inf`` / ``nan``);
* re-synthesized cells are :meth:`RegionRouter.evaluate_path` of the cell's path (to the
  pieces' sampling, app/routing/pieces.py), found by :func:`app.routing.table.table_paths`
  as :func:`~app.routing.table.table_path` finds each.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.energy import load_vehicle
from app.routing import hierarchy as hier
from app.routing import pieces as P
from app.routing import table as T
from app.routing.router import J_PER_KWH, RegionRouter, RouteOptions
from app.routing.search import NoRouteError, TurnGraph, reweight


@pytest.fixture(scope="module")
def setting(andorra):
    rr = RegionRouter(andorra)
    vehicle = load_vehicle("leaf-2013")
    options = RouteOptions(signals="expected", k=1)
    return rr, vehicle, options, rr.weights(vehicle, options)


def _points(rr, seed: int, n: int):
    """``n`` graph nodes drawn with ``seed``, each moved 5-20 m off the network and snapped
    (as benchmarks/bench_route.py draws its pairs)."""
    r, rng = rr.region, np.random.default_rng(seed)
    kx = 111_320 * np.cos(np.radians(float(np.mean(r.node_lat))))
    out = []
    for node in rng.integers(r.n_nodes, size=n):
        d, th = rng.uniform(5, 20), rng.uniform(0, 2 * np.pi)
        out.append(rr.snap(float(r.node_lon[node] + d * np.cos(th) / kx),
                           float(r.node_lat[node] + d * np.sin(th) / 110_540)))  # fmt: skip
    return out


def _ends(rr, bundle, o, d):
    d = rr._with_copies(d)
    src, dst = np.asarray(o.start_edges), np.asarray(d.end_edges)
    s_e, _ = rr.endpoint_costs(bundle.weights, src, o.start_offsets_m, start=True)
    t_e, _ = rr.endpoint_costs(bundle.weights, dst, d.end_offsets_m, start=False)
    return d, src, dst, s_e / J_PER_KWH, t_e / J_PER_KWH


def test_cells_are_the_point_to_point_paths(setting):
    """Seed 11, 12 snapped points off the network: every one of the 132 off-diagonal cells
    has shortest_path's cost (kWh, to 1e-9), path, additive time and length."""
    rr, _, _, bundle = setting
    snaps = _points(rr, 11, 12)
    st = T.snapped_table(rr, bundle, snaps, snaps)
    L = rr.region.edge_length_m
    checked = 0
    for i, o in enumerate(snaps):
        for j, d in enumerate(snaps):
            if i == j or (i, j) in st.direct:
                continue
            d2, src, dst, s_e, t_e = _ends(rr, bundle, o, d)
            p = hier.shortest_path(bundle.energy_h, src, dst, source_costs=s_e, target_costs=t_e,
                                   allow_single_vertex=False)  # fmt: skip
            assert st.energy_j[i, j] / J_PER_KWH == pytest.approx(p.cost, rel=1e-9, abs=1e-9)
            cell = T.table_path(st.table, i, j)
            assert cell.vertices.tolist() == p.vertices.tolist()
            edges = p.vertices.tolist()
            s_off = dict(zip(o.start_edges, o.start_offsets_m, strict=True))[edges[0]]
            d_off = dict(zip(d2.end_edges, d2.end_offsets_m, strict=True))[edges[-1]]
            energy_j, time_s = rr.additive_cost(bundle, edges, s_off, d_off)
            length_m = L[edges[0]] - s_off + L[edges[1:]].sum() - L[edges[-1]] + d_off
            assert st.energy_j[i, j] == pytest.approx(energy_j, rel=1e-9, abs=1e-3)
            assert st.time_s[i, j] == pytest.approx(time_s, rel=1e-6)  # float32 arc sums
            assert st.length_m[i, j] == pytest.approx(length_m, rel=1e-6)
            checked += 1
    assert checked >= 120
    assert np.all(np.diag(st.energy_j) == 0) and np.all(np.diag(st.time_s) == 0)
    assert np.all(np.diag(st.length_m) == 0)


def test_vertex_tables_match_shortest_path_with_any_costs(setting):
    """many_to_many on raw vertex sets (several vertices per point, endpoint costs of
    either sign): each cell is shortest_path's cost, or unreachable where it raises."""
    rr, _, _, bundle = setting
    m = bundle.energy_h
    n = rr.graph.n_vertices
    rng = np.random.default_rng(7)
    pts = [(rng.choice(n, size=3, replace=False), rng.normal(0, 0.05, 3)) for _ in range(10)]
    zeros = np.zeros(3)
    ends = T.Ends.of([(v, c, zeros, zeros) for v, c in pts], n)
    table = T.many_to_many(m, ends, ends, time_s=bundle.time.weights,
                           length_m=bundle.length.weights)  # fmt: skip
    for i, (sv, sc) in enumerate(pts):
        for j, (tv, tc) in enumerate(pts):
            try:
                p = hier.shortest_path(m, sv, tv, source_costs=sc, target_costs=tc,
                                       allow_single_vertex=False)  # fmt: skip
            except NoRouteError:
                assert table.cost[i, j] == np.inf and table.meet[i, j] == -1
                continue
            assert table.cost[i, j] == pytest.approx(p.cost, rel=1e-9, abs=1e-9)
    assert table.source_space.max() < n // 4  # upward searches, not the whole graph


def test_sub_tables_agree(setting):
    """A table over chosen sources and destinations holds the same cells as the full one."""
    rr, _, _, bundle = setting
    snaps = _points(rr, 12, 6)
    full = T.snapped_table(rr, bundle, snaps, snaps)
    part = T.snapped_table(rr, bundle, [snaps[4], snaps[1]], [snaps[0], snaps[5], snaps[4]])
    np.testing.assert_array_equal(part.energy_j, full.energy_j[np.ix_([4, 1], [0, 5, 4])])
    np.testing.assert_array_equal(part.length_m, full.length_m[np.ix_([4, 1], [0, 5, 4])])


def test_one_edge_onward_and_unreachable():
    """On a 4-vertex turn graph 0 -> 1 -> 2 (3 unreachable, unit weights): a point on
    vertex 0 reaches 2 at cost 2 (+ end costs), reaches 0 itself only around a loop (none:
    inf), and 3 never."""
    g = TurnGraph([0, 1], [1, 2], n_vertices=4)
    h = hier.Hierarchy(g, np.array([0, 1, 2, 3]))
    m = h.customize(reweight(g, [1.0, 1.0]))
    one = np.ones(1)
    ends = T.Ends.of([([0], [0.25], one, one), ([2], [0.5], one, one), ([3], [0.0], one, one)], 4)
    t = T.many_to_many(m, ends, ends, time_s=np.array([10.0, 20.0]),
                       length_m=np.array([100.0, 200.0]))  # fmt: skip
    assert t.cost[0, 1] == pytest.approx(2.75)  # 0.25 + 1 + 1 + 0.5
    assert t.time_s[0, 1] == pytest.approx(32.0) and t.length_m[0, 1] == pytest.approx(302.0)
    assert np.isinf(t.cost[0, 0]) and np.isinf(t.cost[0, 2]) and np.isinf(t.cost[1, 0])
    assert np.isnan(t.time_s[0, 2])
    assert T.table_path(t, 0, 1).vertices.tolist() == [0, 1, 2]
    assert T.table_path(t, 0, 2) is None


def test_points_on_one_edge(setting):
    """Two points on one edge, the second ahead: the cell is the edge driven between them
    (its length the offsets' difference), as the router's direct candidate."""
    rr, _, _, bundle = setting
    r = rr.region
    e = int(np.argmax(r.edge_length_m))  # the longest edge: two points well inside it
    piece = slice(r.geom_ptr[e], r.geom_ptr[e + 1])
    lon, lat = r.geom_lon[piece], r.geom_lat[piece]
    k = len(lon) // 2
    a = rr.snap(float(0.7 * lon[0] + 0.3 * lon[1]), float(0.7 * lat[0] + 0.3 * lat[1]))
    b = rr.snap(float(lon[k]), float(lat[k]))
    st = T.snapped_table(rr, bundle, [a, b], [a, b])
    assert (0, 1) in st.direct
    _, s_off, d_off = st.direct[(0, 1)]
    assert st.length_m[0, 1] == pytest.approx(d_off - s_off)
    assert st.energy_j[0, 0] == 0.0 and st.energy_j[1, 1] == 0.0
    assert np.isfinite(st.energy_j[1, 0]) and st.length_m[1, 0] > 0  # back: around a loop


def test_batched_paths_are_the_cells_paths(setting):
    """table_paths (one pass, each supergraph arc unpacked once) gives every cell's
    vertices exactly as table_path unpacks that cell alone, in any order of cells."""
    rr, _, _, bundle = setting
    snaps = _points(rr, 11, 12)
    st = T.snapped_table(rr, bundle, snaps, snaps)
    ci, cj = np.divmod(np.random.default_rng(5).permutation(144), 12)
    flat, ptr = T.table_paths(st.table, ci, cj)
    for c, (i, j) in enumerate(zip(ci.tolist(), cj.tolist(), strict=True)):
        p = T.table_path(st.table, i, j)
        want = [] if p is None else p.vertices.tolist()
        assert flat[ptr[c] : ptr[c + 1]].tolist() == want
    assert ptr[-1] > 1000  # long paths, not only the diagonal's one vertex


def test_resynthesized_cells_are_the_routes_figures(setting):
    """Re-synthesized cells equal RegionRouter.evaluate_path of the cell's path (the one
    end-to-end synthesis /route prices a route with): the time and length to 1e-6, the
    energy to 1e-4 plus 100 J (the pieces' sampling, tests/routing/test_pieces.py)."""
    rr, vehicle, options, bundle = setting
    snaps = _points(rr, 13, 4)
    st = T.resynthesize(rr, T.snapped_table(rr, bundle, snaps, snaps), vehicle, options)
    assert st.resynthesized
    assert st.paths.n == 12
    for k, (i, j) in enumerate(st.path_cells.tolist()):
        edges = st.paths.edges[st.paths.ptr[k] : st.paths.ptr[k + 1]].tolist()
        path = T.table_path(st.table, i, j)
        assert edges == (list(path.vertices) if (i, j) not in st.direct else [st.direct[(i, j)][0]])
        offsets = {"start_offset_m": float(st.paths.start_offset_m[k]),
                   "end_offset_m": float(st.paths.end_offset_m[k])}  # fmt: skip
        ref = rr.evaluate_path(edges, vehicle, options, full=False, **offsets)
        assert abs(st.energy_j[i, j] - ref.energy_j) <= 1e-4 * abs(ref.energy_j) + 100.0
        assert st.time_s[i, j] == pytest.approx(ref.ttt_s, rel=1e-6)
        assert st.length_m[i, j] == pytest.approx(ref.distance_m, rel=1e-6)


def test_ranked_candidates_are_the_routes_eco_route(setting):
    """With the bundle, a cell ranks /route's k = 1 candidates end to end: its path is
    RegionRouter.route's first route between the two points, its figures that route's
    (time and length to 1e-6, energy to 1e-4 plus 100 J: the pieces' sampling)."""
    rr, vehicle, options, bundle = setting
    snaps = _points(rr, 14, 5)
    st = T.snapped_table(rr, bundle, snaps, snaps)
    st = T.resynthesize(rr, st, vehicle, options, bundle=bundle)
    assert st.paths.n == 20
    for k, (i, j) in enumerate(st.path_cells.tolist()):
        (eco, *_), _ = rr.route(snaps[i], snaps[j], vehicle, options)
        assert st.paths.edges[st.paths.ptr[k] : st.paths.ptr[k + 1]].tolist() == eco.edges
        assert abs(st.energy_j[i, j] - eco.energy_j) <= 1e-4 * abs(eco.energy_j) + 100.0
        assert st.time_s[i, j] == pytest.approx(eco.ttt_s, rel=1e-6)
        assert st.length_m[i, j] == pytest.approx(eco.distance_m, rel=1e-6)


def test_resynthesis_stops_when_the_request_budget_runs_out(setting, monkeypatch):
    """A request's time budget (app.deadline) stops a table's re-synthesis between its
    batches, rather than letting it run on after the client was answered."""
    from app import deadline

    rr, vehicle, options, bundle = setting
    snaps = _points(rr, 13, 4)
    st = T.snapped_table(rr, bundle, snaps, snaps)
    monkeypatch.setattr(P, "BATCH_S", 1.0)  # a batch per piece
    with deadline.budget(1e-6), pytest.raises(deadline.DeadlineExceeded, match="table cells"):
        T.resynthesize(rr, st, vehicle, options)
