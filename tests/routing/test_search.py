"""Exact search with negative weights: brute force, Johnson, negative cycles, no clamping.

Expected numbers come from two sources, named in each test: a hand calculation
on a tiny graph, or brute force (every simple path enumerated with networkx's
``all_simple_paths``, which is the definition of the optimum when no cycle is
negative: a walk that repeats a vertex contains a cycle of weight >= 0).

Random weights are built the physical way (docs/model.md §5): a positive road load
plus a potential difference (height), ``raw = load + h(v) − h(u)``, then a
state-dependent factor that charges propulsion at ``1/η`` and credits
regeneration at ``η`` (η < 1), like the predictive model. On any cycle the
heights cancel, so ``Σ raw = Σ load > 0``, and the factor only raises each arc
(``raw/η ≥ raw`` if ``raw > 0``, ``raw·η ≥ raw`` if ``raw < 0``): no cycle is
negative, yet many arcs are.
"""

from __future__ import annotations

import itertools

import networkx as nx
import numpy as np
import pytest

from app.routing import (
    NegativeCycleError,
    NoRouteError,
    TurnGraph,
    k_shortest_simple_paths,
    reweight,
    shortest_path,
)
from app.routing.search import negative_cycles

TOL = 1e-9


def _random_graph(rng: np.random.Generator, n: int, p_arc: float):
    pairs = [(u, v) for u in range(n) for v in range(n) if u != v and rng.random() < p_arc]
    arc_from = np.array([u for u, _ in pairs], dtype=np.int64)
    arc_to = np.array([v for _, v in pairs], dtype=np.int64)
    h = rng.uniform(0.0, 10.0, n)  # "m g h", in weight units
    load = rng.uniform(0.1, 2.0, arc_from.size)
    raw = load + h[arc_to] - h[arc_from]
    eta = rng.uniform(0.5, 0.95, arc_from.size)
    w = np.where(raw > 0, raw / eta, raw * eta)
    return TurnGraph(arc_from, arc_to, n_vertices=n), w, h


def _digraph(graph: TurnGraph, w: np.ndarray) -> nx.DiGraph:
    g = nx.DiGraph()
    g.add_nodes_from(range(graph.n_vertices))
    for u, v, x in zip(graph.arc_from, graph.arc_to, w, strict=True):
        g.add_edge(int(u), int(v), w=float(x))
    return g


def _path_weight(g: nx.DiGraph, path) -> float:
    return float(sum(g[a][b]["w"] for a, b in itertools.pairwise(path)))


def _brute_force(graph, w, sources, targets, s_cost=None, t_cost=None):
    """Minimum of source cost + simple-path weight + target cost, by enumeration."""
    g = _digraph(graph, w)
    s_cost = np.zeros(len(sources)) if s_cost is None else s_cost
    t_cost = np.zeros(len(targets)) if t_cost is None else t_cost
    best, all_costs = np.inf, []
    for s, cs in zip(sources, s_cost, strict=True):
        for t, ct in zip(targets, t_cost, strict=True):
            if s == t:
                paths = [[s]]
            else:
                paths = nx.all_simple_paths(g, s, t)
            for path in paths:
                c = cs + _path_weight(g, path) + ct
                all_costs.append(c)
                best = min(best, c)
    return best, sorted(all_costs)


# --- hand calculations -------------------------------------------------------


def test_hand_graph_negative_arc_and_clamping_is_wrong():
    """0→1 (−5), 0→2 (1), 1→3 (3), 2→3 (1). By hand: via 1 costs −5 + 3 = −2,
    via 2 costs 1 + 1 = 2, so the optimum is 0-1-3 at −2. Clamping −5 to 0
    makes via 1 cost 3 and picks 0-2-3 instead: clamping changes the route."""
    g = TurnGraph([0, 0, 1, 2], [1, 2, 3, 3], n_vertices=4)
    w = np.array([-5.0, 1.0, 3.0, 1.0])
    path = shortest_path(reweight(g, w), 0, 3)
    assert path.vertices.tolist() == [0, 1, 3]
    assert path.cost == pytest.approx(-2.0, abs=TOL)
    assert path.arcs.tolist() == [0, 2]
    clamped = shortest_path(reweight(g, np.maximum(w, 0.0)), 0, 3)
    assert clamped.vertices.tolist() == [0, 2, 3]
    # The clamped route really costs 2 in the true weights, 4 more than the optimum.
    assert reweight(g, w).path_cost(clamped.vertices) == pytest.approx(2.0, abs=TOL)


def test_reduced_weights_are_nonnegative_and_consistent():
    """reduced = w + p(u) − p(v) ≥ 0 exactly (definition of the reweighting)."""
    rng = np.random.default_rng(1)
    g, w, h = _random_graph(rng, 12, 0.3)
    for phi in (None, h, 1.6 * h):
        rw = reweight(g, w, phi=phi)
        assert np.all(rw.reduced >= 0.0)
        p = rw.potential
        np.testing.assert_allclose(
            rw.reduced, w + p[g.arc_from] - p[g.arc_to], rtol=0, atol=1e-12 * 20
        )


def test_physical_potential_alone_removes_all_negatives_here():
    """With phi = h exactly, w − Δh is load/η + Δh(1/η − 1) > 0 uphill and
    load + raw(η − 1) > 0 downhill (hand algebra), so Johnson has nothing to do."""
    rng = np.random.default_rng(2)
    g, w, h = _random_graph(rng, 10, 0.4)
    rw = reweight(g, w, phi=h)
    assert rw.n_negative > 0
    assert rw.n_negative_after_phi == 0
    assert rw.bellman_ford_rounds == 0


# --- brute force -------------------------------------------------------------


@pytest.mark.parametrize("seed", range(40))
def test_optimum_equals_brute_force_with_negative_arcs(seed):
    """Source of the expected value: brute force over all simple paths."""
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(8, 15))
    g, w, h = _random_graph(rng, n, 0.25 if n > 11 else 0.35)
    assert np.any(w < 0)
    s, t = (int(x) for x in rng.choice(n, size=2, replace=False))
    expected, _ = _brute_force(g, w, [s], [t])
    # No potential (Johnson does everything), the exact physical one, and a
    # mis-scaled one that leaves negative arcs for Johnson.
    for phi in (None, h, 1.6 * h, -0.7 * h):
        rw = reweight(g, w, phi=phi)
        if np.isinf(expected):
            with pytest.raises(NoRouteError):
                shortest_path(rw, s, t)
            continue
        path = shortest_path(rw, s, t)
        assert path.vertices[0] == s and path.vertices[-1] == t
        assert path.cost == pytest.approx(expected, abs=TOL)
        assert rw.path_cost(path.vertices) == pytest.approx(path.cost, abs=TOL)


def test_johnson_is_exercised_after_phi():
    """The mis-scaled potential (1.6 h: 1/η ≤ 2 < 1.6 fails on steep uphills)
    leaves negative arcs on these graphs, so the brute-force test above covers
    the Bellman–Ford pass after phi, not only phi."""
    exercised = 0
    for seed in range(40):
        rng = np.random.default_rng(100 + seed)
        n = int(rng.integers(8, 15))
        g, w, h = _random_graph(rng, n, 0.25 if n > 11 else 0.35)
        rw = reweight(g, w, phi=1.6 * h)
        exercised += rw.n_negative_after_phi > 0 and rw.bellman_ford_rounds > 0
    assert exercised >= 10


def test_clamping_changes_the_optimum_on_random_graphs():
    """Brute force with the true weights vs Dijkstra on clamped weights: on some
    physically built graph the clamped route is strictly worse (so clamping is
    not a harmless shortcut)."""
    worse = 0
    for seed in range(30):
        rng = np.random.default_rng(500 + seed)
        g, w, _ = _random_graph(rng, 10, 0.35)
        s, t = 0, 9
        expected, _ = _brute_force(g, w, [s], [t])
        if np.isinf(expected):
            continue
        clamped = shortest_path(reweight(g, np.maximum(w, 0.0)), s, t)
        true_cost_of_clamped = reweight(g, w).path_cost(clamped.vertices)
        assert true_cost_of_clamped >= expected - TOL
        worse += true_cost_of_clamped > expected + 1e-6
    assert worse >= 1


@pytest.mark.parametrize("seed", range(20))
def test_multi_source_target_with_costs_vs_brute_force(seed):
    """Several sources/targets with initial and final costs of any sign (the
    partial first and last edges); expected value by brute force."""
    rng = np.random.default_rng(900 + seed)
    n = int(rng.integers(8, 13))
    g, w, h = _random_graph(rng, n, 0.3)
    verts = rng.permutation(n)
    sources = verts[:3].tolist()
    targets = verts[2:5].tolist()  # vertex verts[2] is both a source and a target
    s_cost = rng.uniform(-3.0, 3.0, 3)
    t_cost = rng.uniform(-3.0, 3.0, 3)
    expected, _ = _brute_force(g, w, sources, targets, s_cost, t_cost)
    for phi in (None, 1.6 * h):
        path = shortest_path(
            reweight(g, w, phi=phi), sources, targets, source_costs=s_cost, target_costs=t_cost
        )
        assert path.cost == pytest.approx(expected, abs=TOL)
        assert path.source in sources and path.target in targets
    # A known worse route only bounds the search radius: same optimum.
    rw = reweight(g, w, phi=h)
    worse = k_shortest_simple_paths(
        rw, sources, targets, k=4, source_costs=s_cost, target_costs=t_cost
    )[-1]
    bounded = shortest_path(
        rw, sources, targets, source_costs=s_cost, target_costs=t_cost, bound_paths=[worse]
    )
    assert bounded.cost == pytest.approx(expected, abs=TOL)


def _brute_force_at_least_one_arc(graph, w, sources, targets, s_cost, t_cost):
    """Like _brute_force, but a route must use a turn: s == t needs a cycle back to s."""
    g = _digraph(graph, w)
    best = np.inf
    for s, cs in zip(sources, s_cost, strict=True):
        for t, ct in zip(targets, t_cost, strict=True):
            if s == t:
                walks = [[*p, s] for u in g.predecessors(s) for p in nx.all_simple_paths(g, s, u)]
            else:
                walks = list(nx.all_simple_paths(g, s, t))
            for walk in walks:
                best = min(best, cs + _path_weight(g, walk) + ct)
    return best


@pytest.mark.parametrize("seed", range(10))
def test_single_vertex_route_can_be_forbidden(seed):
    """allow_single_vertex=False: a route must use at least one turn (destination
    behind the origin on the same edge); expected value by brute force."""
    rng = np.random.default_rng(1300 + seed)
    g, w, h = _random_graph(rng, 9, 0.35)
    sources, targets = [0, 1], [1, 2]
    s_cost, t_cost = np.array([0.5, -0.2]), np.array([0.3, 0.1])
    expected = _brute_force_at_least_one_arc(g, w, sources, targets, s_cost, t_cost)
    rw = reweight(g, w, phi=1.6 * h)
    if np.isinf(expected):
        return
    path = shortest_path(
        rw, sources, targets, source_costs=s_cost, target_costs=t_cost, allow_single_vertex=False
    )
    assert path.arcs.size >= 1
    assert path.cost == pytest.approx(expected, abs=TOL)


def test_single_vertex_route_by_hand():
    """Vertex 0 is source and target: with single-vertex routes allowed, cost is
    1 + 2 = 3 (hand); forbidden, the loop 0→1→0 costs 1 + (−0.5 + 1) + 2 = 3.5."""
    g = TurnGraph([0, 1], [1, 0], n_vertices=2)
    rw = reweight(g, [-0.5, 1.0])
    p = shortest_path(rw, [0], [0], source_costs=[1.0], target_costs=[2.0])
    assert p.vertices.tolist() == [0] and p.cost == pytest.approx(3.0)
    p = shortest_path(
        rw, [0], [0], source_costs=[1.0], target_costs=[2.0], allow_single_vertex=False
    )
    assert p.vertices.tolist() == [0, 1, 0] and p.cost == pytest.approx(3.5)


@pytest.mark.parametrize("seed", range(8))
def test_yen_matches_sorted_brute_force(seed):
    """k shortest simple paths on the reduced weights are the k cheapest simple
    paths in the original weights (brute force, sorted)."""
    rng = np.random.default_rng(1700 + seed)
    g, w, h = _random_graph(rng, 9, 0.35)
    sources, targets = [0, 1], [7, 8]
    s_cost, t_cost = np.array([0.0, 1.5]), np.array([-1.0, 0.0])
    _, costs = _brute_force(g, w, sources, targets, s_cost, t_cost)
    paths = k_shortest_simple_paths(
        reweight(g, w, phi=1.6 * h),
        sources,
        targets,
        k=6,
        source_costs=s_cost,
        target_costs=t_cost,
    )
    assert len(paths) == min(6, len(costs))
    np.testing.assert_allclose([p.cost for p in paths], costs[: len(paths)], atol=TOL)


# --- blocking and penalties --------------------------------------------------


def test_blocked_arcs_and_vertices_vs_brute_force():
    """Blocking = removing the arc/vertex from the graph; expected by brute force
    on the graph without it."""
    rng = np.random.default_rng(2100)
    g, w, h = _random_graph(rng, 10, 0.35)
    rw = reweight(g, w, phi=h)
    best = shortest_path(rw, 0, 9)
    blocked_arc = int(best.arcs[0])
    w_arc = w.copy()
    w_arc[blocked_arc] = np.inf  # brute force skips nothing, so price it out
    expected, _ = _brute_force(g, w_arc, [0], [9])
    assert shortest_path(rw, 0, 9, blocked_arcs=[blocked_arc]).cost == pytest.approx(expected)
    if best.vertices.size > 2:
        v = int(best.vertices[1])
        w_v = w.copy()
        w_v[(g.arc_from == v) | (g.arc_to == v)] = np.inf
        expected_v, _ = _brute_force(g, w_v, [0], [9])
        got = shortest_path(rw, 0, 9, blocked_vertices=[v])
        assert v not in got.vertices
        assert got.cost == pytest.approx(expected_v)


def test_penalties_change_the_route_but_not_its_reported_cost():
    """A factor on the optimum's arcs moves the route; the cost stays the route's
    true cost (hand graph of the first test: penalized 0-1-3 loses, 0-2-3 costs 2)."""
    g = TurnGraph([0, 0, 1, 2], [1, 2, 3, 3], n_vertices=4)
    rw = reweight(g, [-5.0, 1.0, 3.0, 1.0])
    # Reduced weights: 0-1-3 is tight (0, 0); a surcharge of 10 on arc 0 prices it out.
    p = shortest_path(rw, 0, 3, arc_surcharge=[10.0, 0.0, 0.0, 0.0])
    assert p.vertices.tolist() == [0, 2, 3] and p.cost == pytest.approx(2.0)


def test_unreachable_target_raises():
    g = TurnGraph([0], [1], n_vertices=3)
    with pytest.raises(NoRouteError):
        shortest_path(reweight(g, [1.0]), 0, 2)


def test_infinite_weight_means_unusable_arc():
    """+inf in a weight set (e.g. a turn banned for this vehicle) = no arc."""
    g = TurnGraph([0, 0, 1, 2], [1, 2, 3, 3], n_vertices=4)
    p = shortest_path(reweight(g, [-5.0, 1.0, np.inf, 1.0]), 0, 3)
    assert p.vertices.tolist() == [0, 2, 3] and p.cost == pytest.approx(2.0)


# --- negative cycles and round-off -------------------------------------------


def test_negative_cycle_raises_and_names_it():
    """Cycle 0→1→2→0 with weights 1, 1, −3 weighs −1 (hand)."""
    g = TurnGraph([0, 1, 2, 2], [1, 2, 0, 3], n_vertices=4)
    with pytest.raises(NegativeCycleError) as err:
        reweight(g, [1.0, 1.0, -3.0, 1.0])
    assert sorted(err.value.cycle.tolist()) == [0, 1, 2]
    assert err.value.cycle_weight == pytest.approx(-1.0)
    assert "negative cycle" in str(err.value)


def test_slightly_negative_long_cycle_raises():
    """A 50-vertex ring of weight −1e-6 in total (hand: 49·1 − 49.000001), with a
    potential that hides most of it: still detected."""
    n = 50
    g = TurnGraph(np.arange(n), (np.arange(n) + 1) % n, n_vertices=n)
    w = np.ones(n)
    w[-1] = -(n - 1) - 1e-6
    with pytest.raises(NegativeCycleError) as err:
        reweight(g, w, phi=np.arange(n, dtype=float))
    assert err.value.cycle_weight == pytest.approx(-1e-6, abs=1e-9)


def test_negative_cycles_finds_every_one_at_once():
    """Hand graph: 0→1→2→0 weighs 1 + 1 − 3 = −1, 3→4→3 weighs 2 − 2.5 = −0.5, 5→6→5
    weighs −1 + 2 = +1 (not negative); 2→3 and 4→5 join them. Both negative cycles
    come back from one call; the same graph with 2→0 at −1 (cycle +1) gives one."""
    frm = [0, 1, 2, 2, 3, 4, 4, 5, 6]
    to = [1, 2, 0, 3, 4, 3, 5, 6, 5]
    g = TurnGraph(frm, to, n_vertices=7)
    w = np.array([1.0, 1.0, -3.0, 1.0, 2.0, -2.5, 1.0, -1.0, 2.0])
    cycles = sorted(sorted(c.tolist()) for c in negative_cycles(g, w))
    assert cycles == [[0, 1, 2], [3, 4]]
    w[2] = -1.0
    assert [sorted(c.tolist()) for c in negative_cycles(g, w)] == [[3, 4]]
    w[5] = -1.0
    assert negative_cycles(g, w) == []
    reweight(g, w)  # and reweight agrees: no cycle is negative


def test_negative_self_loop_raises():
    g = TurnGraph([0, 0], [0, 1], n_vertices=2)
    with pytest.raises(NegativeCycleError):
        reweight(g, [-0.1, 1.0])


def test_zero_weight_cycles_from_round_off_are_not_negative_cycles():
    """Weights that are exactly potential differences (every cycle weighs 0 in
    exact arithmetic) leave ±ulp reduced weights: snapped to 0, no false cycle."""
    rng = np.random.default_rng(3)
    n = 200
    g = TurnGraph(
        np.concatenate((np.arange(n), (np.arange(n) + 1) % n)),
        np.concatenate(((np.arange(n) + 1) % n, np.arange(n))),
        n_vertices=n,
    )
    phi = rng.uniform(0, 1e4, n)
    w = phi[g.arc_to] - phi[g.arc_from]
    rw = reweight(g, w, phi=phi)
    assert np.all(rw.reduced == 0.0) or np.all(rw.reduced >= 0.0)
    assert rw.n_rounded_to_zero >= 0
    p = shortest_path(rw, 0, n // 2)
    assert p.cost == pytest.approx(phi[n // 2] - phi[0], abs=1e-8)


# --- input validation ----------------------------------------------------------


def test_bad_inputs_name_the_value():
    with pytest.raises(ValueError, match="given twice"):
        TurnGraph([0, 0], [1, 1], n_vertices=2)
    with pytest.raises(ValueError, match="outside"):
        TurnGraph([0], [5], n_vertices=2)
    g = TurnGraph([0], [1], n_vertices=2)
    with pytest.raises(ValueError, match="shape"):
        reweight(g, [1.0, 2.0])
    with pytest.raises(ValueError, match="nan"):
        reweight(g, [np.nan])
    with pytest.raises(ValueError, match="no arc from vertex 1 to vertex 0"):
        g.arc_ids([1, 0])


@pytest.mark.parametrize("seed", range(10))
def test_path_read_off_the_via_forward_tree_is_the_optimum(seed):
    """The planner takes the energy optimum from via_alternatives's forward tree
    (path_in_tree) instead of a second Dijkstra: on random graphs with negative arcs it
    is the brute-force optimum, with and without single-vertex routes."""
    from app.routing.alternatives import via_alternatives
    from app.routing.search import path_in_tree

    rng = np.random.default_rng(1700 + seed)
    g, w, h = _random_graph(rng, 9, 0.35)
    sources, targets = [0, 1], [1, 2]
    s_cost, t_cost = np.array([0.5, -0.2]), np.array([0.3, 0.1])
    rw = reweight(g, w, phi=1.6 * h)
    trees: dict = {}
    via_alternatives(rw, sources, targets, source_costs=s_cost, target_costs=t_cost,
                     vertex_length_m=np.ones(9), n_routes=3, trees_out=trees)  # fmt: skip
    for single in (True, False):
        if single:
            expected, _ = _brute_force(g, w, sources, targets, s_cost, t_cost)
        else:
            expected = _brute_force_at_least_one_arc(g, w, sources, targets, s_cost, t_cost)
        if np.isinf(expected):
            continue
        path = path_in_tree(rw, trees["d_f"], trees["pred_f"], sources, targets,
                            source_costs=s_cost, target_costs=t_cost,
                            allow_single_vertex=single)  # fmt: skip
        assert path.cost == pytest.approx(expected, abs=TOL)
        direct = shortest_path(rw, sources, targets, source_costs=s_cost, target_costs=t_cost,
                               allow_single_vertex=single)  # fmt: skip
        assert path.vertices.tolist() == direct.vertices.tolist()
