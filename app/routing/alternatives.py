"""Candidate routes: the exact optimum, diverse alternatives, the fastest route.

Built on :mod:`app.routing.search`; still physics-free. The final ranking
(re-synthesizing each candidate end to end, docs/model.md §5) is the planner's job.
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx
import numpy as np
from scipy.sparse.csgraph import dijkstra

import app.synthesis.capping  # noqa: F401 (chooses numba's cache folder: numba reads it on import)

# isort: split
import numba

from app.routing.search import (
    NoRouteError,
    Path,
    Weighting,
    _csr_runs,
    _endpoint_costs,
    shortest_path,
    virtual_source_csr,
)

__all__ = [
    "Candidate",
    "alternatives",
    "candidate_routes",
    "k_shortest_simple_paths",
    "overlap_length_m",
    "pareto_mask",
    "via_alternatives",
]


def _check_lengths(vertex_length_m, n_vertices: int) -> np.ndarray:
    length = np.asarray(vertex_length_m, dtype=np.float64)
    if length.shape != (n_vertices,):
        msg = f"vertex_length_m must have shape ({n_vertices},), got {length.shape}"
        raise ValueError(msg)
    bad = ~np.isfinite(length) | (length < 0)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        msg = f"vertex_length_m[{i}] is {length[i]}; lengths must be finite and >= 0 m"
        raise ValueError(msg)
    return length


def overlap_length_m(a: Path, b: Path, vertex_length_m) -> float:
    """Length shared by two routes, in m: the summed lengths of their common vertices.

    Parameters
    ----------
    a, b : Path
    vertex_length_m : numpy.ndarray, shape (n_vertices,)
        Length of each turn-graph vertex (road edge), m.

    Returns
    -------
    float
        Shared length, m (each common vertex counted once).
    """
    common = np.intersect1d(a.vertices, b.vertices)
    return float(np.asarray(vertex_length_m, dtype=np.float64)[common].sum())


def _route_length_m(path: Path, length: np.ndarray) -> float:
    return float(length[np.unique(path.vertices)].sum())


def alternatives(
    weighting: Weighting,
    sources,
    targets,
    *,
    vertex_length_m,
    k: int = 3,
    source_costs=None,
    target_costs=None,
    alpha: float = 0.5,
    max_overlap: float = 0.8,
    max_tries: int | None = None,
    allow_single_vertex: bool = True,
) -> list[Path]:
    """The exact optimum, then up to ``k - 1`` diverse alternatives by the penalty method.

    After each search, the arcs of the path found are penalized: an arc used
    ``n`` times gets reduced weight ``w'·f + (f − 1)·ρ·ℓ(head)`` with
    ``f = (1 + alpha)**n``, where ``ℓ(head)`` is the length of the vertex the
    arc enters and ``ρ`` the graph's mean reduced weight per metre. The
    additive part matters: Johnson's reweighting makes the arcs of tight paths
    exactly 0, which a multiplicative penalty alone would leave free. A found
    path is kept if it is new and shares at most ``max_overlap`` of the
    shorter route's length with every route kept so far.

    Parameters
    ----------
    weighting : Weighting
        Usually the energy weight set.
    sources, targets, source_costs, target_costs, allow_single_vertex
        As in :func:`~app.routing.search.shortest_path`.
    vertex_length_m : array_like of float, shape (n_vertices,)
        Length of each vertex (road edge), m; used for overlap only.
    k : int
        Maximum number of routes, 1–10.
    alpha : float
        Penalty growth per use, > 0.
    max_overlap : float
        Largest shared fraction of the shorter route's length, in [0, 1].
    max_tries : int, optional
        Penalized searches after the optimum (default ``3 * k``).

    Returns
    -------
    list of Path
        ``1 .. k`` distinct routes; the first is the exact optimum. Costs are in
        the original (unpenalized) weights.
    """
    g = weighting.graph
    if not 1 <= int(k) <= 10:
        msg = f"k must be between 1 and 10, got {k}"
        raise ValueError(msg)
    if not alpha > 0:
        msg = f"alpha must be > 0, got {alpha}"
        raise ValueError(msg)
    if not 0.0 <= max_overlap <= 1.0:
        msg = f"max_overlap must be in [0, 1], got {max_overlap}"
        raise ValueError(msg)
    length = _check_lengths(vertex_length_m, g.n_vertices)
    tries = 3 * int(k) if max_tries is None else int(max_tries)
    common = {
        "sources": sources,
        "targets": targets,
        "source_costs": source_costs,
        "target_costs": target_costs,
        "allow_single_vertex": allow_single_vertex,
    }
    best = shortest_path(weighting, **common)
    kept = [best]
    kept_len = [_route_length_m(best, length)]
    seen = {best.key()}
    if k == 1 or best.arcs.size == 0:
        return kept

    head_len = length[g.arc_to]
    finite = np.isfinite(weighting.reduced)
    total_len = float(head_len[finite].sum())
    rho = float(weighting.reduced[finite].sum()) / total_len if total_len > 0 else 0.0
    if rho == 0.0:
        rho = 1.0  # all reduced weights 0: any positive unit spreads routes
    uses = np.zeros(g.n_arcs)
    np.add.at(uses, best.arcs, 1.0)
    found = [best]  # every distinct path found: search-radius bounds for the next ones
    for _ in range(tries):
        if len(kept) >= k:
            break
        factor = (1.0 + alpha) ** uses
        surcharge = (factor - 1.0) * rho * head_len
        try:
            cand = shortest_path(
                weighting,
                arc_factor=factor,
                arc_surcharge=surcharge,
                bound_paths=found,
                **common,
            )
        except NoRouteError:
            break
        np.add.at(uses, cand.arcs, 1.0)
        if cand.key() in seen:
            continue
        seen.add(cand.key())
        found.append(cand)
        cand_len = _route_length_m(cand, length)
        if all(
            overlap_length_m(cand, other, length) <= max_overlap * min(cand_len, other_len)
            for other, other_len in zip(kept, kept_len, strict=True)
        ):
            kept.append(cand)
            kept_len.append(cand_len)
    return kept


def pareto_mask(energy, time) -> np.ndarray:
    """Which candidates are Pareto-efficient when minimizing energy and time.

    Parameters
    ----------
    energy, time : array_like of float, shape (n,)
        Each candidate's energy (e.g. kWh) and travel time (e.g. s).

    Returns
    -------
    numpy.ndarray of bool, shape (n,)
        True where no other candidate is at least as good in both and
        strictly better in one. Identical points are all efficient.
    """
    e = np.asarray(energy, dtype=np.float64).reshape(-1)
    t = np.asarray(time, dtype=np.float64).reshape(-1)
    if e.shape != t.shape:
        msg = f"energy has {e.size} values but time has {t.size}"
        raise ValueError(msg)
    if not (np.all(np.isfinite(e)) and np.all(np.isfinite(t))):
        msg = "energy and time must be finite"
        raise ValueError(msg)
    le = (e[:, None] <= e[None, :]) & (t[:, None] <= t[None, :])
    lt = (e[:, None] < e[None, :]) | (t[:, None] < t[None, :])
    dominated = np.any(le & lt, axis=0)  # [j]: some i dominates j
    return ~dominated


def k_shortest_simple_paths(
    weighting: Weighting,
    sources,
    targets,
    *,
    k: int,
    source_costs=None,
    target_costs=None,
    allow_single_vertex: bool = True,
) -> list[Path]:
    """The ``k`` least-cost simple paths (Yen's algorithm, via networkx), for checks.

    Yen needs non-negative weights, so it runs on the reduced weights
    ``w + p(u) − p(v)``. Between fixed endpoints that shifts every path by the
    same ``p(s) − p(t)``, so the order of paths is the order in the original
    weights. For several endpoints a virtual source joins each source ``s`` by
    an arc ``source_cost[s] − p(s) + c₁`` and each target ``t`` joins a
    virtual sink by ``target_cost[t] + p(t) + c₂`` (constants making them
    ``>= 0``): then every path is shifted by the same ``c₁ + c₂`` and the order
    is again exact. Costs returned are in the original weights. Builds a
    networkx graph per call: meant for tests and optimality checks, not /route.

    Parameters
    ----------
    weighting : Weighting
    sources, targets, source_costs, target_costs
        As in :func:`~app.routing.search.shortest_path`.
    k : int
        Number of paths wanted (fewer if fewer simple paths exist).
    allow_single_vertex : bool
        If False, skip one-vertex paths (a vertex that is both source and
        target). Paths that return to their first vertex are not simple and
        are never produced.

    Returns
    -------
    list of Path
        In non-decreasing cost.
    """
    g = weighting.graph
    n = g.n_vertices
    srcs, s_cost = _endpoint_costs(sources, source_costs, name="sources", n_vertices=n)
    tgts, t_cost = _endpoint_costs(targets, target_costs, name="targets", n_vertices=n)
    p = weighting.potential
    red = weighting.reduced
    ok = np.isfinite(red) & (g.arc_from != g.arc_to)
    graph = nx.DiGraph()
    graph.add_nodes_from(range(n + 2))
    graph.add_weighted_edges_from(
        zip(g.arc_from[ok].tolist(), g.arc_to[ok].tolist(), red[ok].tolist(), strict=True)
    )
    s_red = s_cost - p[srcs]
    t_red = t_cost + p[tgts]
    graph.add_weighted_edges_from(
        (n, int(s), float(c)) for s, c in zip(srcs, s_red - s_red.min(), strict=True)
    )
    graph.add_weighted_edges_from(
        (int(t), n + 1, float(c)) for t, c in zip(tgts, t_red - t_red.min(), strict=True)
    )
    s_map = dict(zip(srcs.tolist(), s_cost.tolist(), strict=True))
    t_map = dict(zip(tgts.tolist(), t_cost.tolist(), strict=True))
    out: list[Path] = []
    try:
        gen = nx.shortest_simple_paths(graph, n, n + 1, weight="weight")
        for nodes in gen:
            verts = np.array(nodes[1:-1], dtype=np.int64)
            if verts.size == 1 and not allow_single_vertex:
                continue
            arcs = g.arc_ids(verts)
            cost = s_map[int(verts[0])] + float(weighting.weights[arcs].sum())
            out.append(Path(vertices=verts, arcs=arcs, cost=cost + t_map[int(verts[-1])]))
            if len(out) >= k:
                break
    except nx.NetworkXNoPath:
        pass
    return out


@dataclass(frozen=True, eq=False)
class Candidate:
    """A candidate route with its cost in both weight sets.

    Attributes
    ----------
    path : Path
    energy : float
        Cost in the energy weight set (its unit, e.g. kWh), endpoints included.
    time : float
        Cost in the time weight set (e.g. s), endpoints included.
    kinds : tuple of str
        Why it is a candidate: ``"eco"`` (exact energy optimum),
        ``"alternative"``, ``"fastest"`` (exact time optimum); the eco route
        can also be the fastest.
    pareto : bool
        Pareto-efficient in (energy, time) among the candidates returned.
    """

    path: Path
    energy: float
    time: float
    kinds: tuple[str, ...]
    pareto: bool


def _cost_with_endpoints(weighting: Weighting, path: Path, sources, s_costs, targets, t_costs):
    n = weighting.graph.n_vertices
    srcs, sc = _endpoint_costs(sources, s_costs, name="sources", n_vertices=n)
    tgts, tc = _endpoint_costs(targets, t_costs, name="targets", n_vertices=n)
    s_val = float(sc[np.searchsorted(srcs, path.source)])
    t_val = float(tc[np.searchsorted(tgts, path.target)])
    return weighting.path_cost(path.vertices, source_cost=s_val, target_cost=t_val)


def candidate_routes(
    energy: Weighting,
    time: Weighting,
    sources,
    targets,
    *,
    vertex_length_m,
    k: int = 3,
    energy_source_costs=None,
    energy_target_costs=None,
    time_source_costs=None,
    time_target_costs=None,
    alpha: float = 0.5,
    max_overlap: float = 0.8,
    allow_single_vertex: bool = True,
) -> list[Candidate]:
    """Eco optimum, energy alternatives and the fastest route, each costed both ways.

    Parameters
    ----------
    energy, time : Weighting
        Two weight sets on the same :class:`~app.routing.search.TurnGraph`
        (e.g. kWh and s).
    sources, targets : array_like of int
        As in :func:`~app.routing.search.shortest_path`.
    vertex_length_m, k, alpha, max_overlap, allow_single_vertex
        As in :func:`alternatives` (``k`` counts the energy routes).
    energy_source_costs, energy_target_costs, time_source_costs, time_target_costs
        Endpoint costs per weight set (default 0).

    Returns
    -------
    list of Candidate
        The energy routes in :func:`alternatives` order, then the fastest
        route if it is not among them (at most ``k + 1``).
    """
    if energy.graph is not time.graph:
        msg = "energy and time weightings must be built on the same TurnGraph"
        raise ValueError(msg)
    eco = alternatives(
        energy,
        sources,
        targets,
        vertex_length_m=vertex_length_m,
        k=k,
        source_costs=energy_source_costs,
        target_costs=energy_target_costs,
        alpha=alpha,
        max_overlap=max_overlap,
        allow_single_vertex=allow_single_vertex,
    )
    fastest = shortest_path(
        time,
        sources,
        targets,
        source_costs=time_source_costs,
        target_costs=time_target_costs,
        allow_single_vertex=allow_single_vertex,
    )
    paths = list(eco)
    kinds = [("eco",)] + [("alternative",)] * (len(eco) - 1)
    keys = [p.key() for p in paths]
    if fastest.key() in keys:
        i = keys.index(fastest.key())
        kinds[i] = (*kinds[i], "fastest")
    else:
        paths.append(fastest)
        kinds.append(("fastest",))
    e = np.array(
        [
            _cost_with_endpoints(
                energy, p, sources, energy_source_costs, targets, energy_target_costs
            )
            for p in paths
        ]
    )
    t = np.array(
        [
            _cost_with_endpoints(time, p, sources, time_source_costs, targets, time_target_costs)
            for p in paths
        ]
    )
    mask = pareto_mask(e, t)
    return [
        Candidate(path=p, energy=float(ei), time=float(ti), kinds=kd, pareto=bool(m))
        for p, ei, ti, kd, m in zip(paths, e, t, kinds, mask, strict=True)
    ]


def via_alternatives(
    weighting: Weighting,
    sources,
    targets,
    *,
    vertex_length_m,
    n_routes: int,
    source_costs=None,
    target_costs=None,
    max_overlap: float = 0.8,
    max_vias: int = 100,
    near_out: list[Path] | None = None,
    n_near: int = 0,
    sidetrack_out: list[Path] | None = None,
    n_sidetracks: int = 0,
    sidetrack_slack: float = 0.0,
    trees_out: dict | None = None,
) -> list[Path]:
    """Diverse near-optimal routes from two shortest-path trees (the via-vertex method).

    One Dijkstra from the origin side and one, on the reversed arcs, from the
    destination side give, for every vertex ``v``, the cost of the best route
    through ``v``: ``d_forward(v) + d_backward(v)``. Vertices are taken in
    increasing order of that cost; each gives a route (the forward tree's path
    to ``v``, then the backward tree's path on), kept when it is a simple path
    of at least one turn that shares at most ``max_overlap`` of the shorter
    route's length with every route kept so far. Two searches yield the whole
    pool, where the penalty method (:func:`alternatives`) needs one per route;
    the planner uses both: this for the pool, the exact search for the optimum.

    Parameters
    ----------
    weighting, sources, targets, source_costs, target_costs
        As in :func:`~app.routing.search.shortest_path`.
    vertex_length_m : array_like of float, shape (n_vertices,)
        Length of each vertex (road edge), m; for the overlap test.
    n_routes : int
        Most routes returned.
    max_vias : int
        Most via vertices tried (those on a route already found are not tried).
    near_out, n_near
        If given, up to ``n_near`` of the routes rejected as too similar to a kept
        one (near-duplicates: a block's detour off a kept route), in cost order, are
        appended to ``near_out``: what an end-to-end ranking needs when the
        additive weights misjudge small differences.
    sidetrack_out, n_sidetracks, sidetrack_slack
        If given, up to ``n_sidetracks`` *sidetrack* routes are appended to
        ``sidetrack_out``: for an arc ``(u, w)`` that is in neither tree, the forward
        tree's path to ``u``, the arc, and the backward tree's path from ``w``, best
        first, among those within ``sidetrack_slack`` (in weight units) of the best
        route. Off the optimum, these are the candidates of the second-best path in
        Yen's and Eppstein's algorithms (one deviation: a block's detour, another
        approach to a junction); the via-vertex routes only ever leave the trees at
        a vertex both share. All arcs are scored at once from the two trees.
    trees_out
        If given, receives the two trees (for :func:`deviations`).

    Returns
    -------
    list of Path
        In increasing cost order (the first is the best route of at least one
        turn through the trees); costs in the original weights, endpoints included.
    """
    g = weighting.graph
    n = g.n_vertices
    length = _check_lengths(vertex_length_m, n)
    srcs, s_cost = _endpoint_costs(sources, source_costs, name="sources", n_vertices=n)
    tgts, t_cost = _endpoint_costs(targets, target_costs, name="targets", n_vertices=n)
    p = weighting.potential
    w = weighting._reduced_csr
    # Virtual source n -> sources and virtual target n -> targets (on the reversed arcs),
    # with reduced endpoint weights shifted to be >= 0 (constants do not change orders).
    s_red = s_cost - p[srcs]
    s_red = s_red - s_red.min()
    t_red = t_cost + p[tgts]
    t_red = t_red - t_red.min()
    fwd = virtual_source_csr(g, w, srcs, s_red)
    bwd = virtual_source_csr(g, w, tgts, t_red, reverse=True)
    d_f, pred_f = dijkstra(fwd, directed=True, indices=n, return_predecessors=True)
    d_b, pred_b = dijkstra(bwd, directed=True, indices=n, return_predecessors=True)
    via = d_f[:n] + d_b[:n]
    finite = np.flatnonzero(np.isfinite(via))
    order = finite[np.argsort(via[finite], kind="stable")]
    s_map = dict(zip(srcs.tolist(), s_cost.tolist(), strict=True))
    t_map = dict(zip(tgts.tolist(), t_cost.tolist(), strict=True))
    # The via loop, compiled (_via_scan): ~100 vias of ~80-vertex tree paths per query
    # were a fifth of it in Python. The routes' vertices come back one after another.
    flat, ends, near = _via_scan(
        pred_f, pred_b, order, length, n, max_overlap, max_vias, n_routes,
        n_near if near_out is not None else 0,
    )  # fmt: skip
    kept: list[Path] = []
    starts = [0, *ends.tolist()]
    for i, is_near in enumerate(near.tolist()):
        verts = flat[starts[i] : starts[i + 1]]
        (near_out if is_near else kept).append(_priced(weighting, verts, s_map, t_map))
    if sidetrack_out is not None and n_sidetracks > 0 and order.size:
        _sidetracks(
            weighting, d_f, d_b, pred_f, pred_b, via[order[0]], s_map, t_map, sidetrack_out,
            n_sidetracks, sidetrack_slack,
        )  # fmt: skip
    if trees_out is not None:
        trees_out.update(
            d_f=d_f,
            pred_f=pred_f,
            d_b=d_b,
            pred_b=pred_b,
            s_red=dict(zip(srcs.tolist(), s_red.tolist(), strict=True)),
            s_map=s_map,
            t_map=t_map,
        )
    return kept


def deviations(
    weighting: Weighting,
    trees: dict,
    route: Path,
    *,
    n_routes: int,
    slack: float,
    n_entries: int | None = None,
):
    """Routes one arc away from ``route``: its head, an arc off it, the backward tree on.

    For every vertex ``u`` of ``route`` and every arc ``u → w`` that leaves it, the
    route's own path to ``u``, the arc, and the backward tree's path from ``w`` to the
    destination (the candidates of Yen's next path after ``route``); scored at once
    from the trees of :func:`via_alternatives` (``trees_out``), simple paths only,
    within ``slack`` (weight units) of ``route``'s own score. Beside each, where that
    tree path meets the route again, the *detour*: the tree path only up to there, then
    the route's own rest (up to ``n_routes`` of each kind, best first). And the mirror,
    *entries*: the forward tree's path to an arc into the route, then the route's own rest
    (up to ``n_entries``, default ``n_routes``). First, the route cut
    where it passes another destination vertex, or started where it passes another
    origin vertex (a block's loop to arrive or leave the other way round). Used to
    search around the route the end-to-end ranking preferred, which the additive trees
    may not favour.
    """
    g = weighting.graph
    n = g.n_vertices
    w = weighting._reduced_csr
    d_b = trees["d_b"]
    verts = np.asarray(route.vertices, dtype=np.int64)
    if verts.size < 1 or int(verts[0]) not in trees["s_red"]:
        return []
    # Reduced cost of the route's prefix up to each of its vertices.
    pos_on = g._positions(verts) if verts.size > 1 else np.zeros(0, dtype=np.int64)
    prefix = trees["s_red"][int(verts[0])] + np.concatenate(([0.0], np.cumsum(w[pos_on])))
    own = prefix[-1] + d_b[verts[-1]]  # the route's score, if it ends where the tree does
    arc_pos, at = _csr_runs(g._indptr, verts[:-1])  # every arc out of the route's vertices
    off = g._dst[arc_pos] != verts[1:][at]  # leaves the route
    arc_pos, at = arc_pos[off], at[off]
    score = prefix[at] + w[arc_pos] + d_b[g._dst[arc_pos]]
    keep = np.isfinite(score) & (score <= own + slack)
    arc_pos, at, score = arc_pos[keep], at[keep], score[keep]
    out: list[Path] = []
    seen: set[tuple[int, ...]] = {tuple(verts.tolist())}
    # The route cut short where it already passes the other snapped edge of the
    # destination (or starts late where it passes the origin's): a loop around a
    # block to arrive in the other direction is then one candidate away.
    t_map, s_map = trees["t_map"], trees["s_map"]
    for i in range(1, verts.size - 1):
        if int(verts[i]) in t_map:
            out.append(_priced(weighting, verts[: i + 1], s_map, t_map))
    for j in range(1, verts.size - 1):
        if int(verts[j]) in s_map:
            out.append(_priced(weighting, verts[j:], s_map, t_map))
    for p in out:
        seen.add(tuple(p.vertices.tolist()))
    # A detour: the deviation's tree path back to where it first meets the route again,
    # then the route's own rest (Yen's next path is often the route with one local
    # detour, while the tree path from the arc's head to the destination leaves the route
    # for good and may not be the better one end to end).
    route_list = verts.tolist()
    where = {x: k for k, x in enumerate(route_list)}
    own_cost = _priced(weighting, verts, s_map, t_map).cost if verts.size > 1 else np.inf
    n_dev = n_det = 0
    found: list[Path] = []

    def take(key: tuple[int, ...]) -> Path | None:
        if key in seen or len(set(key)) < len(key):  # seen, or not a simple path
            return None
        seen.add(key)
        return _priced(weighting, np.array(key, dtype=np.int64), s_map, t_map)

    top = np.argsort(score, kind="stable")[: 8 * n_routes]
    tails = _tree_paths(trees["pred_b"], g._dst[arc_pos[top]], n, root_first=False)
    for i, tail in zip(top.tolist(), tails, strict=True):
        if n_dev >= n_routes and n_det >= n_routes:
            break
        head = route_list[: at[i] + 1]
        if n_dev < n_routes and (p := take(tuple(head + tail))) is not None:
            found.append(p)
            n_dev += 1
        rejoin = next((k for k, x in enumerate(tail) if where.get(x, -1) > at[i]), None)
        if n_det < n_routes and rejoin is not None and rejoin < len(tail) - 1:
            p = take(tuple(head + tail[:rejoin] + route_list[where[tail[rejoin]] :]))
            if p is not None and p.cost <= own_cost + slack:
                found.append(p)
                n_det += 1
    # Entries: the forward tree's path to an arc into the route, then the route's rest (the
    # mirror of a deviation; where that tree path shares the route's start, a detour).
    n_in_max = n_routes if n_entries is None else n_entries
    if verts.size > 1 and n_in_max > 0:
        in_slot, at_in = _csr_runs(g._in_indptr, verts[1:])  # every arc into them
        pos_in, at_in = g._in_pos[in_slot], at_in + 1  # at_in: route index of the arc's head
        enters = g._src[pos_in] != verts[at_in - 1]
        pos_in, at_in = pos_in[enters], at_in[enters]
        score_in = trees["d_f"][g._src[pos_in]] + w[pos_in] + (own - prefix[at_in])
        ok = np.isfinite(score_in) & (score_in <= own + slack)
        pos_in, at_in, score_in = pos_in[ok], at_in[ok], score_in[ok]
        n_in = 0
        top_in = np.argsort(score_in, kind="stable")[: 8 * n_in_max]
        heads = _tree_paths(trees["pred_f"], g._src[pos_in[top_in]], n, root_first=True)
        for i, head in zip(top_in.tolist(), heads, strict=True):
            if n_in >= n_in_max:
                break
            if head[0] not in s_map:
                continue
            if (p := take(tuple(head + route_list[at_in[i] :]))) is not None:
                found.append(p)
                n_in += 1
    return out + sorted(found, key=lambda p: p.cost)


def _tree_paths(pred: np.ndarray, starts: np.ndarray, n: int, *, root_first: bool) -> list:
    """:func:`_tree_path` of each of ``starts`` (reversed, root side first, if
    ``root_first``) as lists, walked in one compiled call (:func:`_tree_walks`): the
    ~100 walks of a round of deviations cost less than the tree as a list."""
    flat, ends = _tree_walks(pred, np.asarray(starts, dtype=np.int64), n, root_first)
    walks = flat.tolist()
    bounds = [0, *ends.tolist()]
    return [walks[bounds[i] : bounds[i + 1]] for i in range(len(bounds) - 1)]


def _tree_path(pred: list[int], start: int, n: int) -> list[int]:
    """``start`` and its predecessors in a shortest-path tree, up to the virtual root ``n``.

    ``pred`` is the tree as a list (``pred.tolist()``, once per tree): a query walks its
    trees ~100 times, and walking list items is several times faster than numpy scalars.
    """
    out = [start]
    append = out.append
    x = pred[start]
    while x >= 0 and x != n:  # the virtual root n, or _NO_PRED (negative): the end
        append(x)
        x = pred[x]
    return out


def _priced(weighting: Weighting, verts: np.ndarray, s_map: dict, t_map: dict) -> Path:
    """A path with its cost in the original weights, endpoint costs included."""
    arcs = weighting.graph._order[weighting.graph._positions(verts)]
    cost = s_map[int(verts[0])] + float(weighting.weights[arcs].sum()) + t_map[int(verts[-1])]
    return Path(vertices=np.asarray(verts, dtype=np.int64), arcs=arcs, cost=cost)


def _sidetracks(weighting, d_f, d_b, pred_f, pred_b, best, s_map, t_map, out, n_out, slack):
    """Sidetrack routes of :func:`via_alternatives`, best first (its docstring)."""
    pred_f_list, pred_b_list = pred_f.tolist(), pred_b.tolist()  # for _tree_path
    g = weighting.graph
    n = g.n_vertices
    w = weighting._reduced_csr
    u, v = g._src, g._dst
    score = d_f[u] + w + d_b[v]
    # Tree arcs give via-vertex routes: a sidetrack is in neither tree.
    side = (pred_b[u] != v) & (pred_f[v] != u) & (score <= best + slack)
    pos = np.flatnonzero(side)
    pos = pos[np.argsort(score[pos], kind="stable")]
    seen: set[tuple[int, ...]] = set()
    for i in pos[: 8 * n_out].tolist():
        head = _tree_path(pred_f_list, int(u[i]), n)
        verts = np.array(head[::-1] + _tree_path(pred_b_list, int(v[i]), n), dtype=np.int64)
        key = tuple(verts.tolist())
        if key in seen or np.unique(verts).size < verts.size:
            continue
        seen.add(key)
        out.append(_priced(weighting, verts, s_map, t_map))
        if len(out) >= n_out:
            break


@numba.njit(cache=True)
def _block_sum(a, lo, n):
    """numpy's sum of ``a[lo : lo + n]`` for ``n <= 128``: sequential below 8 items, else
    8 running sums, joined pairwise, then the rest."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r = a[lo : lo + 8].copy()
    i = 8
    while i < n - n % 8:
        for j in range(8):
            r[j] += a[lo + i + j]
        i += 8
    res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@numba.njit(cache=True)
def _pairwise_sum(a, n):
    """numpy's sum of ``a[:n]`` (float64), bit for bit: its pairwise summation (blocks of
    up to 128 items, :func:`_block_sum`; beyond, the two halves summed apart and added),
    so that the compiled via loop decides its overlaps by the floats of ``ndarray.sum``.
    The halving is walked with a stack (numba's cache fails on recursive functions)."""
    if n <= 128:
        return _block_sum(a, 0, n)
    todo = np.empty((128, 3), dtype=np.int64)  # (start, length, halves done) of each part
    sums = np.empty(128)  # the sums of the parts done, left to right
    todo[0, 0], todo[0, 1], todo[0, 2] = 0, n, 0
    top, done = 1, 0
    while top:
        top -= 1
        lo, m, stage = todo[top, 0], todo[top, 1], todo[top, 2]
        if m <= 128:
            sums[done] = _block_sum(a, lo, m)
            done += 1
        elif stage == 0:  # split: this part again (to join its halves), right, then left
            half = m // 2 - (m // 2) % 8
            todo[top, 2] = 1
            todo[top + 1, 0], todo[top + 1, 1], todo[top + 1, 2] = lo + half, m - half, 0
            todo[top + 2, 0], todo[top + 2, 1], todo[top + 2, 2] = lo, half, 0
            top += 3
        else:  # both halves done: left + right
            done -= 1
            sums[done - 1] = sums[done - 1] + sums[done]
    return sums[0]


@numba.njit(cache=True)
def _via_scan(pred_f, pred_b, order, length, n, max_overlap, max_vias, n_routes, n_near):
    """The via loop of :func:`via_alternatives` (its docstring), compiled: for each via
    ``v`` of ``order`` not on a route found so far, the walk (forward tree path to ``v``,
    backward tree path on), skipped unless simple and of two vertices or more; rejected
    (the first ``n_near`` kept as near-duplicates) if it shares more than
    ``max_overlap`` of the shorter length with a kept route, else kept. Returns the
    routes' vertices one after another, where each ends, and whether each is a
    near-duplicate, in the order found."""
    on_kept = np.zeros(n, dtype=np.bool_)
    rows = max(n_routes, 1)  # n_routes 0 still keeps the first route (the loop's test)
    kept_on = np.zeros((rows, n), dtype=np.bool_)
    kept_len = np.zeros(rows)
    stamp = np.full(n, -1, dtype=np.int64)  # the try that last put a vertex on its walk
    walk = np.empty(2 * n + 1, dtype=np.int64)
    v_len = np.empty(2 * n + 1)
    shared = np.empty(2 * n + 1)
    flat = np.empty(0, dtype=np.int64)
    ends = np.empty(0, dtype=np.int64)
    near = np.empty(0, dtype=np.bool_)
    n_kept = 0
    tries = 0
    for v in order:
        if on_kept[v]:
            continue
        tries += 1
        if tries > max_vias:
            break
        # The forward tree path to v, root side first (walked up, then reversed).
        m = _walk_up(pred_f, v, n, walk)
        walk[:m] = walk[:m][::-1].copy()
        simple = True
        for i in range(m):
            stamp[walk[i]] = tries
        x = pred_b[v]
        while x >= 0 and x != n:
            if stamp[x] == tries:
                simple = False
                break
            stamp[x] = tries
            walk[m] = x
            m += 1
            x = pred_b[x]
        if m < 2 or not simple:
            continue
        for i in range(m):
            v_len[i] = length[walk[i]]
        r_len = _pairwise_sum(v_len, m)
        too_close = False
        for k in range(n_kept):
            c = 0
            for i in range(m):
                if kept_on[k, walk[i]]:
                    shared[c] = v_len[i]
                    c += 1
            if _pairwise_sum(shared, c) > max_overlap * min(r_len, kept_len[k]):
                too_close = True
                break
        if too_close:
            for i in range(m):
                on_kept[walk[i]] = True  # its vertices would give the same near-duplicates
            if n_near <= 0:
                continue
            n_near -= 1
        else:
            kept_len[n_kept] = r_len
            for i in range(m):
                kept_on[n_kept, walk[i]] = True
                on_kept[walk[i]] = True
            n_kept += 1
        flat = np.concatenate((flat, walk[:m]))
        ends = np.append(ends, flat.size)
        near = np.append(near, too_close)
        if n_kept >= n_routes:
            break
    return flat, ends, near


@numba.njit(cache=True)
def _walk_up(pred, start, n, out):
    """``start`` and its predecessors in a shortest-path tree, up to the virtual root
    ``n``, written to ``out``: their number (the compiled :func:`_tree_path`)."""
    m = 0
    x = start
    while True:
        out[m] = x
        m += 1
        x = pred[x]
        if x < 0 or x == n:  # _NO_PRED (negative) or the virtual root n: the end
            break
    return m


@numba.njit(cache=True)
def _tree_walks(pred, starts, n, root_first):
    """The tree paths of :func:`_tree_paths`, one after another, and where each ends."""
    flat = np.empty(0, dtype=np.int64)
    ends = np.empty(starts.size, dtype=np.int64)
    walk = np.empty(n + 1, dtype=np.int64)
    for k in range(starts.size):
        m = _walk_up(pred, starts[k], n, walk)
        flat = np.concatenate((flat, walk[:m][::-1] if root_first else walk[:m]))
        ends[k] = flat.size
    return flat, ends


def warm_up() -> None:
    """Compile (or load from numba's cache) :func:`_via_scan` and :func:`_tree_walks` with
    a tiny case (two vertices, one route), so that the first request a server answers does
    not pay for it."""
    pred = np.array([1, 2, -9999], dtype=np.int32)  # scipy's trees: int32, -9999 for none
    _via_scan(pred, np.full(3, -9999, dtype=np.int32), np.arange(2), np.ones(2), 2, 0.8, 100,
              3, 2)  # fmt: skip
    _tree_paths(pred, np.arange(2), 2, root_first=True)
