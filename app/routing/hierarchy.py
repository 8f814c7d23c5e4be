"""Customizable contraction hierarchy (CCH) on the turn graph: exact, fast searches.

The same answers as :func:`app.routing.search.shortest_path`, from a search that
visits a few hundred vertices instead of the whole region. Three phases:

1. **Preprocessing** (:func:`build_hierarchy`, once per region, from topology
   and coordinates only): a nested-dissection vertex order (RoutingKit's
   inertial flow, ``routingkit_cch.compute_order_inertial``) and the chordal
   supergraph it induces (each vertex's upward neighbours, the elimination tree).
2. **Customization** (:meth:`Hierarchy.customize`, once per weight set, i.e. per
   driver setting): the reduced arc weights of a :class:`~app.routing.search.Weighting`
   (``>= 0``; energy minus its potentials, never clamped) propagated over the
   lower triangles of the supergraph, in float64.
3. **Queries** (:func:`shortest_path`, :func:`via_alternatives`): an upward
   relaxation from the sources and from the targets over their ancestors in the
   elimination tree (a DAG in rank order, so no priority queue), met at the best
   common vertex, then unpacked into turn-graph arcs. The cost is recomputed in
   the original weights, as :class:`~app.routing.search.Path` always is.

Weights stay float64 from end to end: no integer scaling, so the optimum is the
plain Dijkstra optimum up to summation order (see ``docs/hierarchy.md`` for why
this module, not RoutingKit's integer-weight query, and its measurements).

Usage::

    h = build_hierarchy(router.graph, lat, lon)          # per region
    m = h.customize(bundle.energy)                       # per weight set
    path = shortest_path(m, src, dst, source_costs=s_e, target_costs=t_e,
                         allow_single_vertex=False)
"""

from __future__ import annotations

import threading

import numpy as np

import app.synthesis.limits  # noqa: F401 (chooses numba's cache folder: numba reads it on import)

# isort: split
import numba

from app.routing.search import (
    NoRouteError,
    Path,
    TurnGraph,
    Weighting,
    _csr_runs,
    _endpoint_costs,
)

__all__ = [
    "CustomizedHierarchy",
    "Hierarchy",
    "build_hierarchy",
    "shortest_path",
    "via_alternatives",
]

_INT = np.int32


class Hierarchy:
    """The weight-independent part of a CCH on one :class:`TurnGraph`.

    Build it with :func:`build_hierarchy`. Vertices are handled in *rank* space
    inside (``rank[v]``: position of turn-graph vertex ``v`` in the order).

    Attributes
    ----------
    graph : TurnGraph
    rank : numpy.ndarray of int32, shape (n_vertices,)
        Rank of each vertex (0 = contracted first, least important).
    order : numpy.ndarray of int32
        Vertex of each rank (inverse of ``rank``).
    up_ptr, up_head : numpy.ndarray
        CSR of the supergraph's arcs, by lower-rank end: arc ``a`` joins rank
        ``tail(a)`` to the higher rank ``up_head[a]``; each row sorted.
    parent : numpy.ndarray of int32
        Elimination-tree parent (rank) of each rank, ``-1`` at roots.
    n_cch_arcs : int
        Supergraph arcs (each carries an upward and a downward weight).
    """

    def __init__(self, graph: TurnGraph, order: np.ndarray):
        n = graph.n_vertices
        order = np.asarray(order, dtype=np.int64)
        if order.shape != (n,) or not np.array_equal(np.sort(order), np.arange(n)):
            msg = f"order must be a permutation of 0..{n - 1}, got shape {order.shape}"
            raise ValueError(msg)
        self.graph = graph
        self.order = order.astype(_INT)
        rank = np.empty(n, dtype=_INT)
        rank[order] = np.arange(n, dtype=_INT)
        self.rank = rank
        ru = rank[graph._src]
        rv = rank[graph._dst]
        lo, hi = np.minimum(ru, rv), np.maximum(ru, rv)
        keep = lo != hi  # self-loops never shorten a path of non-negative weights
        srt = np.lexsort((hi[keep], lo[keep]))
        o_lo, o_hi = lo[keep][srt], hi[keep][srt]
        o_ptr = np.concatenate(([0], np.cumsum(np.bincount(o_lo, minlength=n)))).astype(np.int64)
        self.up_ptr, self.up_head, self.parent = _contract(n, o_ptr, o_hi.astype(_INT))
        self.n_cch_arcs = int(self.up_head.size)
        # Turn-graph arc (CSR position) -> supergraph arc and direction, for customization.
        self._arc_cch = np.full(graph.n_arcs, -1, dtype=np.int64)
        self._arc_cch[keep] = _find_arcs(self.up_ptr, self.up_head, lo[keep], hi[keep])
        self._arc_up = ru < rv
        self.tail = np.repeat(np.arange(n, dtype=_INT), np.diff(self.up_ptr))

    def __repr__(self) -> str:
        return (
            f"Hierarchy(n_vertices={self.graph.n_vertices}, n_arcs={self.graph.n_arcs}, "
            f"n_cch_arcs={self.n_cch_arcs})"
        )

    @property
    def nbytes(self) -> int:
        """Bytes held by the preprocessing's arrays."""
        arrays = (self.rank, self.order, self.up_ptr, self.up_head, self.parent,
                  self._arc_cch, self._arc_up, self.tail)  # fmt: skip
        return int(sum(a.nbytes for a in arrays))

    def customize(self, weighting: Weighting) -> CustomizedHierarchy:
        """Bind one weight set (its reduced weights, ``>= 0``) to the hierarchy.

        Parameters
        ----------
        weighting : Weighting
            From :func:`~app.routing.search.reweight` on this hierarchy's graph.

        Returns
        -------
        CustomizedHierarchy

        Raises
        ------
        ValueError
            If the weighting is on another graph or has a negative reduced weight.
        """
        if weighting.graph is not self.graph:
            msg = "the weighting belongs to another TurnGraph than the hierarchy"
            raise ValueError(msg)
        w = np.asarray(weighting._reduced_csr, dtype=np.float64)
        if np.any(w < 0):  # reweight() guarantees this; a hierarchy would be silently wrong
            i = int(np.flatnonzero(w < 0)[0])
            msg = f"reduced weight {w[i]!r} of arc {int(self.graph._order[i])} is negative"
            raise ValueError(msg)
        up, down, mid_up, mid_down, orig_up, orig_down = _customize(
            self.up_ptr, self.up_head, self._arc_cch, self._arc_up, w
        )
        return CustomizedHierarchy(self, weighting, up, down, mid_up, mid_down, orig_up,
                                   orig_down)  # fmt: skip


def build_hierarchy(graph: TurnGraph, lat, lon, *, order=None) -> Hierarchy:
    """Preprocess a turn graph into a :class:`Hierarchy` (topology and coordinates only).

    Parameters
    ----------
    graph : TurnGraph
    lat, lon : array_like of float, shape (n_vertices,)
        A point of each vertex (road edge), degrees, e.g. the edge's midpoint;
        the nested dissection cuts the region along lines through these points.
    order : array_like of int, optional
        A contraction order (vertex of each rank) to use instead of computing one.

    Returns
    -------
    Hierarchy
    """
    n = graph.n_vertices
    if order is None:
        lat_a = np.asarray(lat, dtype=np.float64)
        lon_a = np.asarray(lon, dtype=np.float64)
        if lat_a.shape != (n,) or lon_a.shape != (n,):
            msg = f"lat and lon must have shape ({n},), got {lat_a.shape} and {lon_a.shape}"
            raise ValueError(msg)
        import routingkit_cch  # the order only; the hierarchy itself is float64 (module doc)

        order = np.asarray(
            routingkit_cch.compute_order_inertial(
                n, graph.arc_from.tolist(), graph.arc_to.tolist(), lat_a.tolist(), lon_a.tolist()
            ),
            dtype=np.int64,
        )
    return Hierarchy(graph, order)


class CustomizedHierarchy:
    """A :class:`Hierarchy` with one weight set: what the queries take.

    Attributes
    ----------
    hierarchy : Hierarchy
    weighting : Weighting
    up, down : numpy.ndarray of float64, shape (n_cch_arcs,)
        Shortest reduced cost from the lower end of each supergraph arc to the
        upper one (``up``) and back (``down``) through lower ranks; ``inf`` if none.
    """

    def __init__(self, hierarchy, weighting, up, down, mid_up, mid_down, orig_up, orig_down):
        self.hierarchy = hierarchy
        self.weighting = weighting
        self.up, self.down = up, down
        self._mid_up, self._mid_down = mid_up, mid_down
        self._orig_up, self._orig_down = orig_up, orig_down
        self._local = threading.local()  # per-thread query labels (reset after each query)

    @property
    def nbytes(self) -> int:
        """Bytes held by this weight set's arrays."""
        arrays = (self.up, self.down, self._mid_up, self._mid_down, self._orig_up,
                  self._orig_down)  # fmt: skip
        return int(sum(a.nbytes for a in arrays))

    def _scratch(self) -> _Scratch:
        s = getattr(self._local, "scratch", None)
        if s is None:
            s = _Scratch(self.hierarchy.graph.n_vertices)
            self._local.scratch = s
        return s

    def _searches(self, srcs, s_init, tgts, t_init):
        """Both upward searches; returns the scratch (labels valid until reset)."""
        h = self.hierarchy
        s = self._scratch()
        s.n_f = _upward(h.up_ptr, h.up_head, h.parent, self.up, h.rank[srcs], s_init,
                        s.dist_f, s.pred_f, s.mark, 1, s.space_f)  # fmt: skip
        s.n_b = _upward(h.up_ptr, h.up_head, h.parent, self.down, h.rank[tgts], t_init,
                        s.dist_b, s.pred_b, s.mark, 2, s.space_b)  # fmt: skip
        return s

    def _unpack(self, s, meet: int) -> np.ndarray:
        """Turn-graph vertices of the route through rank ``meet`` (both labels set)."""
        h = self.hierarchy
        g = h.graph
        pos = _unpack_route(h.up_ptr, h.up_head, h.tail, self._mid_up, self._mid_down,
                            self._orig_up, self._orig_down, s.pred_f, s.pred_b,
                            meet)  # fmt: skip
        if pos.size == 0:
            return np.array([int(h.order[meet])], dtype=np.int64)
        return np.concatenate(([g._src[pos[0]]], g._dst[pos])).astype(np.int64)


class _Scratch:
    """Labels of one thread's queries, kept at inf / -1 between queries."""

    def __init__(self, n: int):
        self.dist_f = np.full(n, np.inf)
        self.dist_b = np.full(n, np.inf)
        self.pred_f = np.full(n, -1, dtype=np.int64)
        self.pred_b = np.full(n, -1, dtype=np.int64)
        self.mark = np.zeros(n, dtype=np.int8)
        self.space_f = np.empty(n, dtype=_INT)
        self.space_b = np.empty(n, dtype=_INT)
        self.n_f = self.n_b = 0

    def reset(self) -> None:
        _reset(self.space_f, self.n_f, self.dist_f, self.pred_f, self.mark)
        _reset(self.space_b, self.n_b, self.dist_b, self.pred_b, self.mark)
        self.n_f = self.n_b = 0


def _endpoints(m: CustomizedHierarchy, sources, targets, source_costs, target_costs,
               allow_single_vertex: bool):  # fmt: skip
    """Validated endpoints and the searches' initial labels (reduced, as search.py's)."""
    g = m.hierarchy.graph
    n = g.n_vertices
    p = m.weighting.potential
    srcs, s_cost = _endpoint_costs(sources, source_costs, name="sources", n_vertices=n)
    tgts, t_cost = _endpoint_costs(targets, target_costs, name="targets", n_vertices=n)
    s_init = s_cost - p[srcs]
    s_init = s_init - s_init.min()
    t_extra = p[tgts] + t_cost
    if allow_single_vertex:
        return srcs, s_cost, tgts, t_cost, s_init, tgts, t_extra - t_extra.min(), None
    # At least one turn: end on a vertex with an arc into a target, that arc's reduced
    # weight added to the target's (search.py's _tree_best does the same at the end).
    slots, owner = _csr_runs(g._in_indptr, tgts)
    if slots.size == 0:
        msg = "no target vertex has an incoming turn"
        raise NoRouteError(msg)
    pos = g._in_pos[slots]
    last = g._src[pos]
    init = m.weighting._reduced_csr[pos] + t_extra[owner]
    # A vertex before several targets keeps its cheapest arrival.
    srt = np.lexsort((init, last))
    first = np.ones(srt.size, dtype=bool)
    first[1:] = last[srt][1:] != last[srt][:-1]
    keep = srt[first]
    t_init = init[keep]
    return srcs, s_cost, tgts, t_cost, s_init, last[keep], t_init - t_init.min(), tgts[owner[keep]]


def _priced(m: CustomizedHierarchy, verts, srcs, s_cost, tgts, t_cost) -> Path:
    g = m.hierarchy.graph
    pos = g._positions(verts)
    i_s = int(np.searchsorted(srcs, verts[0]))
    i_t = int(np.searchsorted(tgts, verts[-1]))
    cost = float(s_cost[i_s]) + float(m.weighting.weights[g._order[pos]].sum()) + float(t_cost[i_t])
    return Path(vertices=verts, arcs=g._order[pos], cost=cost)


def shortest_path(
    hierarchy: CustomizedHierarchy,
    sources,
    targets,
    *,
    source_costs=None,
    target_costs=None,
    allow_single_vertex: bool = True,
) -> Path:
    """Exact least-cost path, as :func:`app.routing.search.shortest_path` computes it.

    Parameters
    ----------
    hierarchy : CustomizedHierarchy
        From :meth:`Hierarchy.customize`.
    sources, targets, source_costs, target_costs, allow_single_vertex
        As in :func:`app.routing.search.shortest_path` (costs in the weight
        set's unit, any sign).

    Returns
    -------
    Path
        ``cost`` in the original weights, endpoint costs included.

    Raises
    ------
    NoRouteError
        If no target can be reached.
    """
    m = hierarchy
    srcs, s_cost, tgts, t_cost, s_init, ends, e_init, via = _endpoints(
        m, sources, targets, source_costs, target_costs, allow_single_vertex
    )
    s = m._searches(srcs, s_init, ends, e_init)
    try:
        meet, best = _meet(s.space_f, s.n_f, s.dist_f, s.dist_b)
        if not np.isfinite(best):
            msg = f"no target among {tgts.size} reachable from {srcs.size} source vertices"
            raise NoRouteError(msg)
        verts = m._unpack(s, meet)
    finally:
        s.reset()
    if via is not None:
        verts = np.append(verts, _arrival_target(via, ends, verts[-1]))
    return _priced(m, verts, srcs, s_cost, tgts, t_cost)


def _arrival_target(via, ends, last) -> int:
    """The target reached from end vertex ``last`` (the one its initial label came from)."""
    i = int(np.flatnonzero(ends == last)[0])
    return int(via[i])


def via_alternatives(
    hierarchy: CustomizedHierarchy,
    sources,
    targets,
    *,
    vertex_length_m,
    n_routes: int,
    source_costs=None,
    target_costs=None,
    max_overlap: float = 0.8,
    max_vias: int = 100,
) -> list[Path]:
    """Diverse near-optimal routes through the meeting vertices of the two searches.

    The via-vertex method on a hierarchy (Abraham, Delling, Goldberg, Werneck
    2013): every vertex ``x`` settled by both upward searches gives the route
    ``sources -> x -> targets`` of cost ``d_up(x) + d_down(x)``. Candidates are
    taken in increasing cost, unpacked, and kept when the route is a simple path
    of at least one turn and shares at most
    ``max_overlap`` of the shorter route's length with every route kept, as
    :func:`app.routing.alternatives.via_alternatives` keeps them.

    Parameters
    ----------
    hierarchy : CustomizedHierarchy
    sources, targets, source_costs, target_costs
        As in :func:`app.routing.search.shortest_path`.
    vertex_length_m : array_like of float, shape (n_vertices,)
        Length of each vertex (road edge), m; for the overlap test.
    n_routes : int
        Most routes returned.
    max_overlap : float
        Largest share of the shorter route's length two kept routes may share.
    max_vias : int
        Most meeting vertices unpacked (the cheapest).

    Returns
    -------
    list of Path
        In increasing cost order; the first is the optimum of at least one turn.
    """
    if not 0.0 <= max_overlap <= 1.0:
        msg = f"max_overlap must be in [0, 1], got {max_overlap}"
        raise ValueError(msg)
    m = hierarchy
    n = m.hierarchy.graph.n_vertices
    length = np.asarray(vertex_length_m, dtype=np.float64)
    if length.shape != (n,):
        msg = f"vertex_length_m must have shape ({n},), got {length.shape}"
        raise ValueError(msg)
    srcs, s_cost, tgts, t_cost, s_init, ends, e_init, via = _endpoints(
        m, sources, targets, source_costs, target_costs, False
    )
    s = m._searches(srcs, s_init, ends, e_init)
    try:
        cand, score = _meetings(s.space_f, s.n_f, s.dist_f, s.dist_b)
        if cand.size == 0 or not np.isfinite(score[0]):
            msg = f"no target among {tgts.size} reachable from {srcs.size} source vertices"
            raise NoRouteError(msg)
        routes = [m._unpack(s, int(c)) for c in cand[:max_vias]]
    finally:
        s.reset()
    kept: list[Path] = []
    kept_sets: list[tuple[set, float]] = []
    seen: set[tuple[int, ...]] = set()
    for verts in routes:
        verts = np.append(verts, _arrival_target(via, ends, verts[-1]))
        key = tuple(verts.tolist())
        if key in seen:
            continue
        seen.add(key)
        if np.unique(verts).size != verts.size:  # a via route through a loop
            continue
        vs = set(key)
        r_len = float(length[verts].sum())
        if any(
            float(length[list(vs & other)].sum()) > max_overlap * min(r_len, o_len)
            for other, o_len in kept_sets
        ):
            continue
        kept.append(_priced(m, verts, srcs, s_cost, tgts, t_cost))
        kept_sets.append((vs, r_len))
        if len(kept) >= n_routes:
            break
    return kept


# --------------------------------------------------------------------------- kernels


@numba.njit(cache=True)
def _contract(n, o_ptr, o_hi):
    """Chordal supergraph of the order: each rank's upward neighbours (sorted) are its
    original ones and its elimination-tree children's, itself removed; the lowest is
    its parent. Each child's row is read once, by its parent: O(supergraph arcs)."""
    cap = max(2 * o_hi.size, 16)
    head = np.empty(cap, dtype=np.int32)
    ptr = np.zeros(n + 1, dtype=np.int64)
    parent = np.full(n, -1, dtype=np.int32)
    child_first = np.full(n, -1, dtype=np.int64)
    child_next = np.full(n, -1, dtype=np.int64)
    mark = np.full(n, -1, dtype=np.int64)
    k = 0
    for v in range(n):
        start = k
        need = o_ptr[v + 1] - o_ptr[v]
        c = child_first[v]
        while c != -1:
            need += ptr[c + 1] - ptr[c]
            c = child_next[c]
        if k + need > cap:
            cap = max(2 * cap, k + need)
            grown = np.empty(cap, dtype=np.int32)
            grown[:k] = head[:k]
            head = grown
        for j in range(o_ptr[v], o_ptr[v + 1]):
            u = o_hi[j]
            if mark[u] != v:
                mark[u] = v
                head[k] = u
                k += 1
        c = child_first[v]
        while c != -1:
            for j in range(ptr[c], ptr[c + 1]):
                u = head[j]
                if u != v and mark[u] != v:
                    mark[u] = v
                    head[k] = u
                    k += 1
            c = child_next[c]
        if k > start:
            head[start:k] = np.sort(head[start:k])
            p = head[start]
            parent[v] = p
            child_next[v] = child_first[p]
            child_first[p] = v
        ptr[v + 1] = k
    return ptr, head[:k].copy(), parent


@numba.njit(cache=True)
def _find(head, lo, hi, x):
    """Position of ``x`` in the sorted ``head[lo:hi]`` (it must be there)."""
    while lo < hi:
        mid = (lo + hi) >> 1
        if head[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@numba.njit(cache=True)
def _find_arcs(ptr, head, lo, hi):
    out = np.empty(lo.size, dtype=np.int64)
    for i in range(lo.size):
        out[i] = _find(head, ptr[lo[i]], ptr[lo[i] + 1], hi[i])
    return out


@numba.njit(cache=True)
def _customize(ptr, head, arc_cch, arc_up, w):
    """Basic customization: input weights, then every lower triangle ``{v, x, y}``,
    ``v`` below ``x`` below ``y``, in increasing ``v`` (arcs out of ``v`` are final by
    then): ``x -> y`` via ``v`` and ``y -> x`` via ``v``."""
    m = head.size
    up = np.full(m, np.inf)
    down = np.full(m, np.inf)
    mid_up = np.full(m, -1, dtype=np.int32)
    mid_down = np.full(m, -1, dtype=np.int32)
    orig_up = np.full(m, -1, dtype=np.int64)
    orig_down = np.full(m, -1, dtype=np.int64)
    for i in range(w.size):
        a = arc_cch[i]
        if a < 0:
            continue
        if arc_up[i]:
            if w[i] < up[a]:
                up[a] = w[i]
                orig_up[a] = i
        elif w[i] < down[a]:
            down[a] = w[i]
            orig_down[a] = i
    n = ptr.size - 1
    for v in range(n):
        for i in range(ptr[v], ptr[v + 1]):
            x = head[i]
            q = ptr[x]
            for j in range(i + 1, ptr[v + 1]):
                y = head[j]
                while head[q] != y:
                    q += 1
                c = down[i] + up[j]  # x -> v -> y
                if c < up[q]:
                    up[q] = c
                    mid_up[q] = v
                c = down[j] + up[i]  # y -> v -> x
                if c < down[q]:
                    down[q] = c
                    mid_down[q] = v
    return up, down, mid_up, mid_down, orig_up, orig_down


@numba.njit(cache=True)
def _upward(ptr, head, parent, w, starts, init, dist, pred, mark, bit, space):
    """Relax the arcs out of every ancestor of ``starts`` in rank order (a DAG, so each
    label is final when its vertex is reached). Fills ``space`` with the ancestors,
    sorted; returns their count. ``pred``: the arc that set each label (-1: initial)."""
    k = 0
    for i in range(starts.size):
        r = starts[i]
        if init[i] < dist[r]:
            dist[r] = init[i]
        while r != -1 and (mark[r] & bit) == 0:
            mark[r] |= bit
            space[k] = r
            k += 1
            r = parent[r]
    space[:k] = np.sort(space[:k])
    for t in range(k):
        v = space[t]
        d = dist[v]
        if d == np.inf:
            continue
        for a in range(ptr[v], ptr[v + 1]):
            c = d + w[a]
            u = head[a]
            if c < dist[u]:
                dist[u] = c
                pred[u] = a
    return k


@numba.njit(cache=True)
def _reset(space, k, dist, pred, mark):
    for t in range(k):
        v = space[t]
        dist[v] = np.inf
        pred[v] = -1
        mark[v] = 0


@numba.njit(cache=True)
def _meet(space, k, dist_f, dist_b):
    best = np.inf
    meet = -1
    for t in range(k):
        v = space[t]
        c = dist_f[v] + dist_b[v]
        if c < best:
            best = c
            meet = v
    return meet, best


@numba.njit(cache=True)
def _meetings(space, k, dist_f, dist_b):
    """Vertices settled from both sides, by increasing ``d_up + d_down``."""
    score = np.empty(k)
    for t in range(k):
        v = space[t]
        score[t] = dist_f[v] + dist_b[v]
    idx = np.argsort(score, kind="mergesort")
    out = space[:k][idx]
    sc = score[idx]
    n_fin = 0
    while n_fin < k and sc[n_fin] < np.inf:
        n_fin += 1
    return out[:n_fin].copy(), sc[:n_fin].copy()


@numba.njit(cache=True)
def _unpack_route(ptr, head, tail, mid_up, mid_down, orig_up, orig_down, pred_f, pred_b, meet):
    """Turn-graph arcs (CSR positions) of sources -> ``meet`` (upward arcs, read back)
    then ``meet`` -> targets (downward arcs), every shortcut unpacked."""
    chain = []  # (supergraph arc, upward?) in route order
    r = meet
    while pred_f[r] != -1:
        a = pred_f[r]
        chain.append((a, True))
        r = tail[a]
    chain.reverse()
    r = meet
    while pred_b[r] != -1:
        a = pred_b[r]
        chain.append((a, False))
        r = tail[a]
    out = []
    stack = []
    for i in range(len(chain)):
        stack.append(chain[i])
        while len(stack) > 0:
            a, is_up = stack.pop()
            v = tail[a]
            u = head[a]
            if is_up:  # v -> u through mid: v -> mid (down of {mid, v}), mid -> u (up)
                mid = mid_up[a]
                if mid == -1:
                    out.append(orig_up[a])
                    continue
                a1 = _find(head, ptr[mid], ptr[mid + 1], v)
                a2 = _find(head, ptr[mid], ptr[mid + 1], u)
                stack.append((a2, True))
                stack.append((a1, False))
            else:  # u -> v through mid: u -> mid (down of {mid, u}), mid -> v (up)
                mid = mid_down[a]
                if mid == -1:
                    out.append(orig_down[a])
                    continue
                a1 = _find(head, ptr[mid], ptr[mid + 1], u)
                a2 = _find(head, ptr[mid], ptr[mid + 1], v)
                stack.append((a2, True))
                stack.append((a1, False))
    res = np.empty(len(out), dtype=np.int64)
    for i in range(len(out)):
        res[i] = out[i]
    return res


def warm_up() -> None:
    """Compile the kernels on a tiny graph (a server does it at start)."""
    g = TurnGraph([0, 1, 2, 1], [1, 2, 0, 0], n_vertices=3)
    from app.routing.search import reweight

    h = Hierarchy(g, np.array([0, 1, 2]))
    m = h.customize(reweight(g, [1.0, 1.0, 1.0, 0.5]))
    shortest_path(m, [0], [2])
    via_alternatives(m, [0], [2], vertex_length_m=np.ones(3), n_routes=2)
