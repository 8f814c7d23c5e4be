"""Alternatives, the fastest route and the Pareto mask.

Graphs are square grids of two-way streets turned into turn graphs (vertex =
directed street segment, arc = allowed turn, no U-turns), with energy from
random heights (potential difference + positive load, so negative arcs, no
negative cycle) and time = length / speed. Expected facts are the contract of
:func:`alternatives`: at most k routes, the first one the exact optimum
(cross-checked against brute force / Yen), no duplicates, pairwise shared
length ≤ 80 % of the shorter route.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from app.routing import (
    TurnGraph,
    alternatives,
    candidate_routes,
    k_shortest_simple_paths,
    overlap_length_m,
    pareto_mask,
    reweight,
    shortest_path,
)
from app.routing.alternatives import _tree_path, deviations, via_alternatives


def grid_turn_graph(side: int, rng: np.random.Generator):
    """Turn graph of a side × side grid; returns graph, energy, time, length, phi."""
    nodes = np.arange(side * side).reshape(side, side)
    segs = []
    for r in range(side):
        for c in range(side):
            for dr, dc in ((0, 1), (1, 0)):
                if r + dr < side and c + dc < side:
                    a, b = int(nodes[r, c]), int(nodes[r + dr, c + dc])
                    segs += [(a, b), (b, a)]
    seg_u = np.array([s[0] for s in segs])
    seg_v = np.array([s[1] for s in segs])
    out_of = {}
    for i, u in enumerate(seg_u):
        out_of.setdefault(int(u), []).append(i)
    arc_from, arc_to = [], []
    for i in range(len(segs)):
        for j in out_of.get(int(seg_v[i]), []):
            if seg_v[j] != seg_u[i]:  # no U-turn
                arc_from.append(i)
                arc_to.append(j)
    arc_from, arc_to = np.array(arc_from), np.array(arc_to)
    n = len(segs)
    length = rng.uniform(80.0, 300.0, side * side * 2)[: n // 2].repeat(2)  # both directions
    height = rng.uniform(0.0, 60.0, side * side)  # node elevation, m
    speed = rng.choice([8.3, 13.9, 22.2], size=n // 2).repeat(2)
    # Energy of entering segment j from segment i: potential difference of the
    # head segment's climb (kWh) + positive load, with regen credited at 0.7.
    mgh = 1500 * 9.81 / 3.6e6  # kWh per m of climb for 1500 kg
    raw = 1.5e-4 * length[arc_to] + mgh * (height[seg_v[arc_to]] - height[seg_u[arc_to]])
    energy = np.where(raw > 0, raw / 0.86, raw * 0.7)
    time = length[arc_to] / speed[arc_to]
    phi = mgh * height[seg_v]  # potential at the end of each segment
    g = TurnGraph(arc_from, arc_to, n_vertices=n)
    return g, energy, time, length, phi


@pytest.fixture(scope="module")
def grid():
    return grid_turn_graph(7, np.random.default_rng(11))


@pytest.mark.parametrize("k", [1, 2, 3, 5])
def test_alternatives_contract(grid, k):
    g, energy, _, length, phi = grid
    rw = reweight(g, energy, phi=phi)
    assert rw.n_negative > 0
    rng = np.random.default_rng(k)
    for _ in range(8):
        s, t = (int(x) for x in rng.choice(g.n_vertices, size=2, replace=False))
        routes = alternatives(rw, s, t, vertex_length_m=length, k=k)
        assert 1 <= len(routes) <= k
        best = shortest_path(rw, s, t)
        assert routes[0].cost == pytest.approx(best.cost, abs=1e-12)
        assert len({r.key() for r in routes}) == len(routes)
        for r in routes:
            assert r.source == s and r.target == t
            assert r.cost >= best.cost - 1e-12
        for i in range(len(routes)):
            for j in range(i):
                a, b = routes[i], routes[j]
                shorter = min(
                    length[np.unique(a.vertices)].sum(), length[np.unique(b.vertices)].sum()
                )
                assert overlap_length_m(a, b, length) <= 0.8 * shorter + 1e-9


def test_alternatives_finds_k_routes_on_a_grid(grid):
    """A 7×7 grid between far corners has many disjoint-ish routes: k = 3 is reached."""
    g, energy, _, length, phi = grid
    rw = reweight(g, energy, phi=phi)
    routes = alternatives(rw, 0, g.n_vertices - 1, vertex_length_m=length, k=3)
    assert len(routes) == 3


def test_first_alternative_is_the_yen_optimum(grid):
    """Independent check: Yen's first path (networkx) equals our optimum."""
    g, energy, _, length, phi = grid
    rw = reweight(g, energy, phi=phi)
    yen = k_shortest_simple_paths(rw, 3, g.n_vertices - 5, k=3)
    best = alternatives(rw, 3, g.n_vertices - 5, vertex_length_m=length, k=3)[0]
    assert best.cost == pytest.approx(yen[0].cost, abs=1e-12)
    assert yen[0].cost <= yen[1].cost <= yen[2].cost


def test_candidate_routes_include_the_fastest(grid):
    g, energy, time, length, phi = grid
    rw_e = reweight(g, energy, phi=phi)
    rw_t = reweight(g, time)
    cands = candidate_routes(rw_e, rw_t, 0, g.n_vertices - 1, vertex_length_m=length, k=3)
    fastest = shortest_path(rw_t, 0, g.n_vertices - 1)
    eco = shortest_path(rw_e, 0, g.n_vertices - 1)
    assert "eco" in cands[0].kinds
    assert cands[0].energy == pytest.approx(eco.cost, abs=1e-12)
    fast = [c for c in cands if "fastest" in c.kinds]
    assert len(fast) == 1 and fast[0].time == pytest.approx(fastest.cost, abs=1e-9)
    # The eco and the fastest routes are each optimal in one objective: Pareto-efficient.
    assert cands[0].pareto and fast[0].pareto
    assert min(c.time for c in cands) == pytest.approx(fastest.cost, abs=1e-9)


def test_pareto_mask_hand_points():
    """Hand check. (1,5), (2,3) twice and (4,1) are efficient; (3,3) is dominated
    by (2,3) and (5,5) by everything else."""
    e = [1.0, 2.0, 3.0, 4.0, 2.0, 5.0]
    t = [5.0, 3.0, 3.0, 1.0, 3.0, 5.0]
    assert pareto_mask(e, t).tolist() == [True, True, False, True, True, False]
    assert pareto_mask([1.0], [1.0]).tolist() == [True]
    assert pareto_mask([-1.0, 0.0], [10.0, 10.0]).tolist() == [True, False]


def test_alternative_inputs_are_checked(grid):
    g, energy, _, length, phi = grid
    rw = reweight(g, energy, phi=phi)
    with pytest.raises(ValueError, match="k must be"):
        alternatives(rw, 0, 5, vertex_length_m=length, k=11)
    with pytest.raises(ValueError, match="vertex_length_m"):
        alternatives(rw, 0, 5, vertex_length_m=length[:-1], k=2)
    with pytest.raises(ValueError, match="values but time"):
        pareto_mask([1.0, 2.0], [1.0])


def test_sidetracks_hold_yens_second_path(grid):
    """Sidetracks (one arc off both shortest-path trees) are simple, correctly costed,
    best first, within the slack; and Yen's second-best path, the candidate an
    independent search finds first, is among the via routes, their near-duplicates
    or the sidetracks (on these seeded pairs; without the sidetracks 2 of 10 miss)."""
    g, energy, _, length, phi = grid
    rw = reweight(g, energy, phi=phi)
    rng = np.random.default_rng(5)
    found_second = 0
    for _ in range(10):
        s, t = (int(x) for x in rng.choice(g.n_vertices, size=2, replace=False))
        side: list = []
        near: list = []
        via = via_alternatives(rw, s, t, vertex_length_m=length, n_routes=3, max_overlap=0.8,
                               near_out=near, n_near=20, sidetrack_out=side, n_sidetracks=20,
                               sidetrack_slack=np.inf)  # fmt: skip
        assert side, "a grid always has detours"
        costs = [p.cost for p in side]
        assert costs == sorted(costs)
        for p in side:
            assert p.source == s and p.target == t
            assert np.unique(p.vertices).size == p.vertices.size
            assert p.cost == pytest.approx(rw.path_cost(p.vertices), abs=1e-12)
        assert len({p.key() for p in side}) == len(side)
        yen = k_shortest_simple_paths(rw, s, t, k=2)
        keys = {p.key() for p in via + near + side}
        found_second += yen[1].key() in keys
        # A slack of zero keeps only sidetracks as good as the optimum (ties, if any).
        tight: list = []
        via_alternatives(rw, s, t, vertex_length_m=length, n_routes=1, sidetrack_out=tight,
                         n_sidetracks=20, sidetrack_slack=0.0)  # fmt: skip
        assert all(p.cost <= via[0].cost + 1e-9 for p in tight)
    assert found_second == 10


def _pairs_with_trees(rw, length, *, seed: int, n: int):
    """``n`` seeded (source, target, trees) of the grid: the via method's two trees."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        s, t = (int(x) for x in rng.choice(rw.graph.n_vertices, size=2, replace=False))
        trees: dict = {}
        via_alternatives(rw, s, t, vertex_length_m=length, n_routes=1, trees_out=trees)
        yield s, t, trees


def test_deviations_of_a_route(grid):
    """Deviations of a route keep a prefix of it, leave it by one arc, then follow the
    backward tree; best first, simple, correctly costed. Off the optimum, they are Yen's
    candidates for the second path: it is among them on every one of these pairs."""
    g, energy, _, length, phi = grid
    rw = reweight(g, energy, phi=phi)
    hits = 0
    for s, t, trees in _pairs_with_trees(rw, length, seed=8, n=10):
        best = shortest_path(rw, s, t)
        devs = deviations(rw, trees, best, n_routes=30, slack=np.inf)
        assert devs
        costs = [p.cost for p in devs]
        assert all(b >= a - 1e-12 for a, b in itertools.pairwise(costs))
        for p in devs:
            assert p.source == s and p.target == t
            assert np.unique(p.vertices).size == p.vertices.size
            assert p.cost == pytest.approx(rw.path_cost(p.vertices), abs=1e-12)
            assert p.cost >= best.cost - 1e-12
            pairs = zip(p.vertices, best.vertices, strict=False)
            k = next(i for i, (a, b) in enumerate(pairs) if a != b)
            assert k >= 1  # leaves the route after at least its first vertex
        hits += k_shortest_simple_paths(rw, s, t, k=2)[1].key() in {p.key() for p in devs}
    assert hits == 10


def test_deviations_include_the_route_cut_at_another_target(grid):
    """A route that passes another destination vertex (the snapped edge's twin, on a
    real graph) has that shorter route among its deviations, priced with its own
    target cost; likewise one that passes another origin vertex, started there."""
    g, energy, _, length, phi = grid
    rw = reweight(g, energy, phi=phi)
    route = shortest_path(rw, 0, g.n_vertices - 1)
    assert route.vertices.size > 6
    mid = int(route.vertices[route.vertices.size // 2])
    targets, t_costs = [mid, int(route.vertices[-1])], [0.25, 0.0]
    trees: dict = {}
    via_alternatives(rw, 0, targets, target_costs=t_costs, vertex_length_m=length,
                     n_routes=1, trees_out=trees)  # fmt: skip
    devs = deviations(rw, trees, route, n_routes=5, slack=np.inf)
    cut = route.vertices[: route.vertices.size // 2 + 1]
    match = [p for p in devs if p.key() == tuple(cut.tolist())]
    assert len(match) == 1
    assert match[0].cost == pytest.approx(rw.path_cost(cut) + 0.25, abs=1e-12)
    sources = [0, int(route.vertices[2])]
    trees = {}
    via_alternatives(rw, sources, int(route.vertices[-1]), vertex_length_m=length,
                     n_routes=1, trees_out=trees)  # fmt: skip
    late = route.vertices[2:]
    assert tuple(late.tolist()) in {p.key() for p in deviations(rw, trees, route, n_routes=5,
                                                                slack=np.inf)}  # fmt: skip


def test_deviations_include_local_detours(grid):
    """Beside the deviations that follow the backward tree to the destination, a route's
    deviations hold *detours*: the route left by one arc and rejoined where that tree
    path first meets it again, with the route's own rest. Checked on non-optimal routes
    (Yen's 3rd), which are what the planner deviates around."""
    g, energy, _, length, phi = grid
    rw = reweight(g, energy, phi=phi)
    n_detours = 0
    for s, t, trees in _pairs_with_trees(rw, length, seed=21, n=30):
        route = k_shortest_simple_paths(rw, s, t, k=3)[-1]
        rv = route.vertices.tolist()
        for p in deviations(rw, trees, route, n_routes=10, slack=np.inf):
            pv = p.vertices.tolist()
            assert p.cost == pytest.approx(rw.path_cost(p.vertices), abs=1e-12)
            k = next(i for i, (a, b) in enumerate(zip(pv, rv, strict=False)) if a != b)
            # Rejoined: the path ends with a suffix of the route that starts after k.
            tail = next((j for j in range(k + 1, len(rv)) if pv[-(len(rv) - j):] == rv[j:]),
                        None)  # fmt: skip
            if tail is None or pv[len(pv) - (len(rv) - tail) - 1] in rv:
                continue
            # ... and that rest is the route's own, not the backward tree's way on.
            tree_on = _tree_path(trees["pred_b"].tolist(), rv[tail], g.n_vertices)
            n_detours += tree_on != rv[tail:]
    assert n_detours >= 5  # (none without detours)


def test_deviations_include_entries_from_the_forward_tree(grid):
    """The mirror of a deviation: the forward tree's path to an arc into the route, then
    the route's own rest. Brute force over every arc into a non-optimal route (Yen's 3rd):
    the 4 cheapest simple such paths are among its deviations with ``n_entries=4``;
    without entries (``n_entries=0``) fewer are (a deviation keeps the route's start)."""
    g, energy, _, length, phi = grid
    rw = reweight(g, energy, phi=phi)
    found = {0: 0, 4: 0}
    expected = 0
    arcs = list(zip(g._src.tolist(), g._dst.tolist(), strict=True))
    for s, t, trees in _pairs_with_trees(rw, length, seed=23, n=20):
        route = k_shortest_simple_paths(rw, s, t, k=3)[-1]
        rv = route.vertices.tolist()
        entries = {}
        for j in range(1, len(rv)):
            for a, b in arcs:
                if b != rv[j] or a == rv[j - 1]:
                    continue
                cand = tuple(_tree_path(trees["pred_f"].tolist(), a, g.n_vertices)[::-1] + rv[j:])
                if cand[0] == s and len(set(cand)) == len(cand) and cand != tuple(rv):
                    entries[cand] = rw.path_cost(np.array(cand))
        cheapest = sorted(entries, key=entries.get)[:4]
        expected += len(cheapest)
        for n_entries in found:
            devs = deviations(rw, trees, route, n_routes=4, slack=np.inf, n_entries=n_entries)
            keys = {p.key() for p in devs}
            found[n_entries] += sum(c in keys for c in cheapest)
    assert expected >= 60
    assert found[4] == expected
    assert found[0] < 0.8 * expected, found


def _via_reference(rw, s, t, length, *, n_routes, max_overlap, n_near, max_vias=100):
    """The via loop written out in Python and numpy (as it was before it was compiled):
    the vertex lists of the kept routes and of the near-duplicates, in the order found."""
    from scipy.sparse.csgraph import dijkstra

    from app.routing.search import virtual_source_csr

    g, n = rw.graph, rw.graph.n_vertices
    w = rw._reduced_csr
    src, dst = np.array([s]), np.array([t])
    d_f, pred_f = dijkstra(virtual_source_csr(g, w, src, np.zeros(1)), directed=True,
                           indices=n, return_predecessors=True)  # fmt: skip
    d_b, pred_b = dijkstra(virtual_source_csr(g, w, dst, np.zeros(1), reverse=True),
                           directed=True, indices=n, return_predecessors=True)  # fmt: skip
    via = d_f[:n] + d_b[:n]
    finite = np.flatnonzero(np.isfinite(via))
    order = finite[np.argsort(via[finite], kind="stable")]
    kept, near, kept_len, kept_on = [], [], [], []
    on_kept = np.zeros(n, dtype=bool)
    tries = 0
    for v in order.tolist():
        if on_kept[v]:
            continue
        tries += 1
        if tries > max_vias:
            break
        walk = _tree_path(pred_f.tolist(), v, n)[::-1] + _tree_path(pred_b.tolist(), v, n)[1:]
        if len(walk) < 2 or len(set(walk)) < len(walk):
            continue
        verts = np.array(walk)
        v_len = length[verts]
        r_len = float(v_len.sum())
        if any(float(v_len[on[verts]].sum()) > max_overlap * min(r_len, k_len)
               for on, k_len in zip(kept_on, kept_len, strict=True)):  # fmt: skip
            if len(near) < n_near:
                near.append(walk)
            on_kept[verts] = True
            continue
        kept.append(walk)
        kept_len.append(r_len)
        kept_on.append(np.zeros(n, dtype=bool))
        kept_on[-1][verts] = True
        on_kept[verts] = True
        if len(kept) >= n_routes:
            break
    return kept, near


@pytest.mark.parametrize(("n_routes", "max_overlap"), [(3, 0.8), (6, 0.5), (1, 0.8)])
def test_compiled_via_loop_matches_its_python_form(grid, n_routes, max_overlap):
    """The compiled via loop (_via_scan) keeps and rejects the same routes, in the same
    order, as the loop written out in Python over numpy sums, on 15 seeded grid pairs."""
    g, energy, _, length, phi = grid
    rw = reweight(g, energy, phi=phi)
    rng = np.random.default_rng(11)
    n_near_seen = 0
    for _ in range(15):
        s, t = (int(x) for x in rng.choice(g.n_vertices, size=2, replace=False))
        near: list = []
        got = via_alternatives(rw, s, t, vertex_length_m=length, n_routes=n_routes,
                               max_overlap=max_overlap, near_out=near, n_near=4)  # fmt: skip
        kept, ref_near = _via_reference(rw, s, t, length, n_routes=n_routes,
                                        max_overlap=max_overlap, n_near=4)  # fmt: skip
        assert [p.vertices.tolist() for p in got] == kept
        assert [p.vertices.tolist() for p in near] == ref_near
        n_near_seen += len(ref_near)
    if n_routes > 1:
        assert n_near_seen > 0  # the rejection path is exercised


def test_pairwise_sum_is_numpys_sum():
    """_pairwise_sum gives ndarray.sum's float64 result bit for bit (numpy's pairwise
    summation: blocks of 128, 8 running sums) for lengths 0 to 3000, so the compiled via
    loop's overlap tests compare the same floats."""
    from app.routing.alternatives import _pairwise_sum

    rng = np.random.default_rng(3)
    for n in [*range(0, 300), 511, 1024, 1031, 2047, 2999]:
        a = rng.random(n) * 10.0 ** rng.uniform(-3, 4, n)
        padded = np.concatenate((a, rng.random(3)))  # only the first n count
        assert _pairwise_sum(padded, n) == a.sum(), n
    # Not the sequential sum: a case where the two differ.
    a = np.full(1000, 0.1)
    assert _pairwise_sum(a, a.size) == a.sum() != sum(a.tolist())
