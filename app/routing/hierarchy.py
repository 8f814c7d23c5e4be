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
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

import app.synthesis.capping  # noqa: F401 (chooses numba's cache folder: numba reads it on import)

# isort: split
import numba

from app.routing.alternatives import _check_lengths
from app.routing.search import (
    NoRouteError,
    Path,
    TurnGraph,
    Weighting,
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
        if graph.n_arcs >= 2**31:  # arc positions are kept as int32
            msg = f"the turn graph has {graph.n_arcs} arcs; at most 2**31 - 1 are supported"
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
        # For unpacking shortcuts (_split_arc) without per-weighting middles: each rank's
        # lower neighbours (supergraph arcs by upper end, then lower), and each
        # supergraph arc's input arcs (CSR positions, ascending).
        self._low_arc = np.lexsort((self.tail, self.up_head)).astype(_INT)
        low_n = np.bincount(self.up_head, minlength=n)
        self._low_ptr = np.concatenate(([0], np.cumsum(low_n))).astype(np.int64)
        mapped = np.flatnonzero(self._arc_cch >= 0)
        self._in_arcs = mapped[np.argsort(self._arc_cch[mapped], kind="stable")].astype(_INT)
        in_n = np.bincount(self._arc_cch[mapped], minlength=self.n_cch_arcs)
        self._in_ptr = np.concatenate(([0], np.cumsum(in_n))).astype(_INT)  # < 2**31 arcs
        # Query labels (~57 bytes per vertex), shared by the weight sets and by the threads:
        # a query takes a free set and gives it back, so there are as many as queries ever
        # ran at once, not one per thread that ever ran one (a server's thread pool has 40:
        # 2.3 GiB of labels at 10^6 edges).
        self._free_labels: list[_Scratch] = []
        self._labels_lock = threading.Lock()
        self._local = threading.local()  # this thread's last search space

    @contextmanager
    def labels(self) -> Iterator[_Scratch]:
        """A set of query labels for one query, at inf / -1 / 0 (made if none is free)."""
        with self._labels_lock:
            s = self._free_labels.pop() if self._free_labels else None
        if s is None:
            s = _Scratch(self.graph.n_vertices)
        yield s  # a query that raises keeps its labels: they may not be reset
        self._local.space = int(s.counts[0] + s.counts[1])
        with self._labels_lock:
            self._free_labels.append(s)

    def __repr__(self) -> str:
        return (
            f"Hierarchy(n_vertices={self.graph.n_vertices}, n_arcs={self.graph.n_arcs}, "
            f"n_cch_arcs={self.n_cch_arcs})"
        )

    @property
    def nbytes(self) -> int:
        """Bytes held by the preprocessing's arrays."""
        arrays = (self.rank, self.order, self.up_ptr, self.up_head, self.parent,
                  self._arc_cch, self._arc_up, self.tail, self._low_arc, self._low_ptr,
                  self._in_arcs, self._in_ptr)  # fmt: skip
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
        up, down = _customize(self.up_ptr, self.up_head, self._arc_cch, self._arc_up, w)
        return CustomizedHierarchy(self, weighting, up, down, w)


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
    last_search_space : int
        Vertices the last query of this thread on the hierarchy scanned (both searches).
    """

    def __init__(self, hierarchy, weighting, up, down, w):
        self.hierarchy = hierarchy
        self.weighting = weighting
        self.up, self.down = up, down
        g = hierarchy.graph
        self._w_csr = np.ascontiguousarray(weighting.weights[g._order])  # original, CSR order
        h = hierarchy
        self._unpack_args = (h._low_ptr, h._low_arc, h._in_ptr, h._in_arcs, h._arc_up, up, down,
                             w)  # fmt: skip

    @property
    def nbytes(self) -> int:
        """Bytes held by this weight set's arrays."""
        arrays = (self.up, self.down, self._w_csr)
        return int(sum(a.nbytes for a in arrays))

    @property
    def last_search_space(self) -> int:
        return getattr(self.hierarchy._local, "space", 0)

    def _args(self, s: _Scratch):
        """The kernels' arrays: hierarchy, weight set, graph, then the query's labels ``s``."""
        h, g = self.hierarchy, self.hierarchy.graph
        return (h.up_ptr, h.up_head, h.tail, h.parent, h.rank, h.order, self.up, self.down,
                self._unpack_args, g._src, g._dst,
                g._in_indptr, g._in_pos, self.weighting._reduced_csr, self._w_csr,
                self.weighting.potential, s.dist_f, s.dist_b, s.pred_f, s.pred_b, s.mark,
                s.space_f, s.space_b, s.end_pos, s.tag, s.counts)  # fmt: skip


class _Scratch:
    """Labels of one thread's queries, kept at inf / -1 / 0 between queries."""

    def __init__(self, n: int):
        self.dist_f = np.full(n, np.inf)
        self.dist_b = np.full(n, np.inf)
        self.pred_f = np.full(n, -1, dtype=np.int64)
        self.pred_b = np.full(n, -1, dtype=np.int64)
        self.mark = np.zeros(n, dtype=np.int8)
        self.space_f = np.empty(n, dtype=_INT)
        self.space_b = np.empty(n, dtype=_INT)
        self.end_pos = np.full(n, -1, dtype=np.int64)  # arrival arc into a target, per rank
        self.tag = np.zeros(n, dtype=np.int64)  # via routes: simple-path and overlap marks
        self.counts = np.zeros(2, dtype=np.int64)  # sizes of the last two search spaces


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
    g = m.hierarchy.graph
    srcs, s_cost = _endpoint_costs(sources, source_costs, name="sources", n_vertices=g.n_vertices)
    tgts, t_cost = _endpoint_costs(targets, target_costs, name="targets", n_vertices=g.n_vertices)
    with m.hierarchy.labels() as labels:
        found, verts, pos, cost = _route(*m._args(labels), srcs, s_cost, tgts, t_cost,
                                         bool(allow_single_vertex))  # fmt: skip
    if not found:
        msg = f"no target among {tgts.size} reachable from {srcs.size} source vertices"
        raise NoRouteError(msg)
    return Path(vertices=verts, arcs=g._order[pos], cost=cost)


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
    2013): every vertex ``x`` scanned by both upward searches (the separators
    above both ends) gives the route ``sources -> x -> targets``, here the
    shortest one through ``x``: a downward pass over each search space makes its
    labels exact distances. Candidates are taken in increasing cost, unpacked,
    and kept when the route is a simple path of at least one turn and shares at
    most ``max_overlap`` of the shorter route's length with every route kept, as
    :func:`app.routing.alternatives.via_alternatives` keeps them.

    Parameters
    ----------
    hierarchy : CustomizedHierarchy
    sources, targets, source_costs, target_costs
        As in :func:`app.routing.search.shortest_path`.
    vertex_length_m : array_like of float, shape (n_vertices,)
        Length of each vertex (road edge), m; for the overlap test.
    n_routes : int
        Most routes returned (1..63).
    max_overlap : float
        Largest share of the shorter route's length two kept routes may share.
    max_vias : int
        Most meeting vertices unpacked (the cheapest).

    Returns
    -------
    list of Path
        In increasing cost order; the first is the optimum of at least one turn
        when that optimum is a simple path.

    Raises
    ------
    NoRouteError
        If no target can be reached.
    """
    if not 0.0 <= max_overlap <= 1.0:
        msg = f"max_overlap must be in [0, 1], got {max_overlap}"
        raise ValueError(msg)
    if not 1 <= n_routes <= 63:
        msg = f"n_routes must be in 1..63, got {n_routes}"
        raise ValueError(msg)
    m = hierarchy
    g = m.hierarchy.graph
    n = g.n_vertices
    length = _check_lengths(vertex_length_m, n)
    srcs, s_cost = _endpoint_costs(sources, source_costs, name="sources", n_vertices=n)
    tgts, t_cost = _endpoint_costs(targets, target_costs, name="targets", n_vertices=n)
    opts = (float(max_overlap), int(max_vias), int(n_routes))
    with m.hierarchy.labels() as labels:
        found, verts, pos, ptr, costs = _via(*m._args(labels), srcs, s_cost, tgts, t_cost,
                                             length, *opts)  # fmt: skip
    if not found:
        msg = f"no target among {tgts.size} reachable from {srcs.size} source vertices"
        raise NoRouteError(msg)
    return [
        Path(vertices=verts[ptr[i] : ptr[i + 1]],
             arcs=g._order[pos[ptr[i] - i : ptr[i + 1] - i - 1]], cost=float(costs[i]))
        for i in range(costs.size)
    ]  # fmt: skip


# --------------------------------------------------------------------------- kernels


@numba.njit(cache=True, nogil=True)  # other threads run meanwhile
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


@numba.njit(cache=True, nogil=True)  # other threads run meanwhile
def _customize(ptr, head, arc_cch, arc_up, w):
    """Basic customization: input weights, then every lower triangle ``{v, x, y}``,
    ``v`` below ``x`` below ``y``, in increasing ``v`` (arcs out of ``v`` are final by
    then): ``x -> y`` via ``v`` and ``y -> x`` via ``v``."""
    m = head.size
    up = np.full(m, np.inf)
    down = np.full(m, np.inf)
    for i in range(w.size):
        a = arc_cch[i]
        if a < 0:
            continue
        if arc_up[i]:
            if w[i] < up[a]:
                up[a] = w[i]
        elif w[i] < down[a]:
            down[a] = w[i]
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
                c = down[j] + up[i]  # y -> v -> x
                if c < down[q]:
                    down[q] = c
    return up, down


@numba.njit(cache=True)
def _climb(ptr, head, parent, w, starts, dist, pred, mark, bit, space):
    """Relax the arcs out of every ancestor of ``starts`` (labels already set there) in
    rank order: a DAG, so each label is final when its vertex is reached. Fills
    ``space`` with the ancestors, sorted; returns their count. ``pred``: the arc that
    set each label (-1: an initial label)."""
    k = 0
    for i in range(starts.size):
        r = starts[i]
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
def _search(ptr, head, parent, rank, up, down, src_csr, in_ptr, in_pos, red_csr, pot,
            dist_f, dist_b, pred_f, pred_b, mark, space_f, space_b, end_pos, counts,
            srcs, s_cost, tgts, t_cost, single):  # fmt: skip
    """Both upward searches; returns the best meeting rank (-1 if none).

    Initial labels as :func:`app.routing.search.shortest_path`'s virtual arcs: a source
    ``s_cost - p(s)`` (shifted so the least is 0), a target ``p(t) + t_cost``; without
    ``single``, the backward search starts at the tails of the arcs into the targets,
    the arc's reduced weight added (``end_pos`` keeps that arc per start rank)."""
    mn = np.inf
    for i in range(srcs.size):
        mn = min(mn, s_cost[i] - pot[srcs[i]])
    s_rank = np.empty(srcs.size, dtype=np.int64)
    for i in range(srcs.size):
        r = rank[srcs[i]]
        s_rank[i] = r
        c = s_cost[i] - pot[srcs[i]] - mn
        if c < dist_f[r]:
            dist_f[r] = c
    counts[0] = _climb(ptr, head, parent, up, s_rank, dist_f, pred_f, mark, 1, space_f)
    if single:
        e_rank = np.empty(tgts.size, dtype=np.int64)
        for j in range(tgts.size):
            r = rank[tgts[j]]
            e_rank[j] = r
            c = pot[tgts[j]] + t_cost[j]
            if c < dist_b[r]:
                dist_b[r] = c
                end_pos[r] = -1
    else:
        n_in = 0
        for j in range(tgts.size):
            n_in += in_ptr[tgts[j] + 1] - in_ptr[tgts[j]]
        e_rank = np.empty(n_in, dtype=np.int64)
        k = 0
        for j in range(tgts.size):
            t = tgts[j]
            for q in range(in_ptr[t], in_ptr[t + 1]):
                p = in_pos[q]
                r = rank[src_csr[p]]
                e_rank[k] = r
                k += 1
                c = red_csr[p] + pot[t] + t_cost[j]
                if c < dist_b[r]:
                    dist_b[r] = c
                    end_pos[r] = p
    counts[1] = _climb(ptr, head, parent, down, e_rank, dist_b, pred_b, mark, 2, space_b)
    best = np.inf
    meet = -1
    for t in range(counts[0]):
        v = space_f[t]
        if mark[v] & 2:
            c = dist_f[v] + dist_b[v]
            if c < best:
                best = c
                meet = v
    return meet


@numba.njit(cache=True)
def _descend(ptr, head, space, k, w, dist, pred):
    """Exact distances to every vertex of a search space: after the upward pass, a pass
    in decreasing rank that also walks each arc downward. A shortest path from the
    sources to an ancestor ``v`` is upward, or ends with a downward arc from one of
    ``v``'s upward neighbours, all ancestors too and final before ``v``."""
    for t in range(k - 1, -1, -1):
        v = space[t]
        for a in range(ptr[v], ptr[v + 1]):
            c = dist[head[a]] + w[a]
            if c < dist[v]:
                dist[v] = c
                pred[v] = -(a + 2)


@numba.njit(cache=True)
def _reset(space_f, space_b, counts, dist_f, dist_b, pred_f, pred_b, mark):
    for t in range(counts[0]):
        v = space_f[t]
        dist_f[v] = np.inf
        pred_f[v] = -1
        mark[v] = 0
    for t in range(counts[1]):
        v = space_b[t]
        dist_b[v] = np.inf
        pred_b[v] = -1
        mark[v] = 0


@numba.njit(cache=True)
def _split_arc(ptr, head, tail, unp, a, v, u, is_up):
    """What supergraph arc ``a`` (ranks ``v`` below ``u``) stands for in the direction
    ``is_up``: ``(input arc, -1, -1)`` (its CSR position) if an input arc carries its
    weight, else ``(-1, a_v, a_u)``, the arcs ``mid -> v`` and ``mid -> u`` of the
    triangle through ``mid`` that does.

    The choice the customization (:func:`_customize`) made, found again instead of kept
    per weight set (four int32 per supergraph arc; docs/hierarchy.md): the first input
    arc, in CSR order, whose weight equals the arc's, else the lowest ``mid`` whose
    triangle sum equals it. The sums are the same float operations on the same final
    values as the customization's, so the equalities are exact and the path is the same."""
    low_ptr, low_arc, in_ptr, in_arcs, arc_up, up, down, w = unp
    target = up[a] if is_up else down[a]
    for p in range(in_ptr[a], in_ptr[a + 1]):
        i = in_arcs[p]
        if arc_up[i] == is_up and w[i] == target:
            return np.int64(i), np.int64(-1), np.int64(-1)
    # The common lower neighbours, by rank: those of the end with fewer, each looked up in
    # its row of upper neighbours (a mid below both ends is joined to both: chordal).
    if low_ptr[v + 1] - low_ptr[v] <= low_ptr[u + 1] - low_ptr[u]:
        lo, hi, other = low_ptr[v], low_ptr[v + 1], u
    else:
        lo, hi, other = low_ptr[u], low_ptr[u + 1], v
    for p in range(lo, hi):
        a_own = low_arc[p]
        mid = tail[a_own]
        q = _find(head, ptr[mid], ptr[mid + 1], other)
        if q == ptr[mid + 1] or head[q] != other:
            continue
        a_v, a_u = (a_own, q) if other == u else (q, a_own)
        c = down[a_v] + up[a_u] if is_up else down[a_u] + up[a_v]
        if c == target:
            return np.int64(-1), np.int64(a_v), np.int64(a_u)
    return np.int64(-1), np.int64(-1), np.int64(-1)  # not reached: every weight has a source


@numba.njit(cache=True)
def _unpack(ptr, head, tail, unp, pred_f, pred_b, meet):
    """Turn-graph arcs (CSR positions) of sources -> rank ``meet`` (upward arcs, read
    back) then ``meet`` -> the backward search's start (downward arcs), every shortcut
    unpacked; and that start's rank."""
    chain_a, chain_up = np.empty(64, dtype=np.int64), np.empty(64, dtype=np.bool_)
    chain_a, chain_up, k, r = _chain(pred_f, pred_b, tail, head, meet, chain_a, chain_up)
    out = np.empty(256, dtype=np.int64)
    n = 0
    stack_a, stack_up = np.empty(64, dtype=np.int64), np.empty(64, dtype=np.bool_)
    for i in range(k):
        out, n, stack_a, stack_up = _expand(ptr, head, tail, unp, chain_a[i], chain_up[i],
                                            out, n, stack_a, stack_up)  # fmt: skip
    return out[:n].copy(), r


@numba.njit(cache=True)
def _chain(pred_f, pred_b, tail, head, meet, chain_a, chain_up):
    """The supergraph arcs of a route through rank ``meet``, in route order: the forward
    labels' from the sources up to ``meet`` (read back), then the backward labels' down to
    the backward search's start; each with whether it is walked upward. A label's arc
    ``a >= 0`` is the arc climbed to it (forward: tail -> head; backward: head -> tail);
    ``-(a + 2)``, set by _descend, the arc walked the other way. Returns the chain (in the
    given arrays, grown), its length and the backward start's rank."""
    k = 0
    for side in range(2):
        pred = pred_f if side == 0 else pred_b
        own_up = side == 0
        r = meet
        while pred[r] != -1:
            q = pred[r]
            chain_a = _grow(chain_a, k + 1)
            chain_up = _grow(chain_up, k + 1)
            if q >= 0:
                chain_a[k], chain_up[k] = q, own_up
                r = tail[q]
            else:
                chain_a[k], chain_up[k] = -q - 2, not own_up
                r = head[-q - 2]
            k += 1
        if side == 0:  # the forward part was read from meet back to the sources
            chain_a[:k] = chain_a[:k][::-1].copy()
            chain_up[:k] = chain_up[:k][::-1].copy()
    return chain_a, chain_up, k, r


@numba.njit(cache=True)
def _expand(ptr, head, tail, unp, a, is_up, out, n, stack_a, stack_up):
    """Append the input arcs (CSR positions) supergraph arc ``a`` stands for, walked
    upward or not, to ``out`` from entry ``n``: its shortcuts unpacked depth first through
    :func:`_split_arc`. Returns ``out`` (grown), its new length and the stacks (grown)."""
    top = 1
    stack_a[0], stack_up[0] = a, is_up
    while top > 0:
        top -= 1
        b, up = stack_a[top], stack_up[top]
        orig, a_v, a_u = _split_arc(ptr, head, tail, unp, b, tail[b], head[b], up)
        if orig >= 0:
            out = _grow(out, n + 1)
            out[n] = orig
            n += 1
            continue
        stack_a = _grow(stack_a, top + 2)
        stack_up = _grow(stack_up, top + 2)
        if up:  # v -> mid (downward on {mid, v}), then mid -> u (upward)
            stack_a[top], stack_up[top] = a_u, True
            stack_a[top + 1], stack_up[top + 1] = a_v, False
        else:  # u -> mid (downward on {mid, u}), then mid -> v (upward)
            stack_a[top], stack_up[top] = a_v, True
            stack_a[top + 1], stack_up[top + 1] = a_u, False
        top += 2
    return out, n, stack_a, stack_up


@numba.njit(cache=True)
def _grow(a, k):
    """``a`` with room for at least ``k`` entries (doubled)."""
    if k <= a.size:
        return a
    b = np.empty(max(2 * a.size, k), dtype=a.dtype)
    b[: a.size] = a
    return b


@numba.njit(cache=True)
def _route_at(ptr, head, tail, order, unp, src_csr, dst_csr, w_csr, pred_f, pred_b, end_pos,
              srcs, s_cost, tgts, t_cost, meet):  # fmt: skip
    """Vertices, arcs (CSR positions) and original cost of the route through ``meet``."""
    pos, r_end = _unpack(ptr, head, tail, unp, pred_f, pred_b, meet)
    e = end_pos[r_end]
    n_pos = pos.size + (1 if e >= 0 else 0)
    arcs = np.empty(n_pos, dtype=np.int64)
    arcs[: pos.size] = pos
    if e >= 0:
        arcs[pos.size] = e
    verts = np.empty(n_pos + 1, dtype=np.int64)
    verts[0] = src_csr[arcs[0]] if n_pos else order[meet]
    for i in range(n_pos):
        verts[i + 1] = dst_csr[arcs[i]]
    cost = 0.0
    for i in range(n_pos):
        cost += w_csr[arcs[i]]
    c_s = np.inf
    for i in range(srcs.size):
        if srcs[i] == verts[0]:
            c_s = min(c_s, s_cost[i])
    c_t = np.inf
    for j in range(tgts.size):
        if tgts[j] == verts[-1]:
            c_t = min(c_t, t_cost[j])
    return verts, arcs, c_s + cost + c_t


@numba.njit(cache=True, nogil=True)  # other threads run meanwhile
def _route(ptr, head, tail, parent, rank, order, up, down, unp, src_csr, dst_csr, in_ptr,
           in_pos, red_csr, w_csr, pot, dist_f, dist_b, pred_f, pred_b, mark, space_f,
           space_b, end_pos, tag, counts, srcs, s_cost, tgts, t_cost, single):  # fmt: skip
    """One exact query: (found, vertices, arcs as CSR positions, original cost)."""
    meet = _search(ptr, head, parent, rank, up, down, src_csr, in_ptr, in_pos, red_csr, pot,
                   dist_f, dist_b, pred_f, pred_b, mark, space_f, space_b, end_pos, counts,
                   srcs, s_cost, tgts, t_cost, single)  # fmt: skip
    if meet == -1:
        _reset(space_f, space_b, counts, dist_f, dist_b, pred_f, pred_b, mark)
        return False, np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.inf
    verts, arcs, cost = _route_at(ptr, head, tail, order, unp, src_csr, dst_csr, w_csr, pred_f,
                                  pred_b, end_pos, srcs, s_cost, tgts, t_cost, meet)  # fmt: skip
    _reset(space_f, space_b, counts, dist_f, dist_b, pred_f, pred_b, mark)
    return True, verts, arcs, cost


_CURRENT = np.int64(1) << np.int64(62)  # tag bit: on the candidate being checked


@numba.njit(cache=True, nogil=True)  # other threads run meanwhile
def _via(ptr, head, tail, parent, rank, order, up, down, unp, src_csr, dst_csr, in_ptr,
         in_pos, red_csr, w_csr, pot, dist_f, dist_b, pred_f, pred_b, mark, space_f,
         space_b, end_pos, tag, counts, srcs, s_cost, tgts, t_cost, length, max_overlap,
         max_vias, n_routes):  # fmt: skip
    """Via-vertex routes (at least one turn): (found, vertices, arcs, route offsets, costs).

    ``tag`` bit ``k`` marks the vertices of kept route ``k`` (shared length in one pass
    over a candidate); bit 62 the candidate's own vertices (a vertex twice: a loop)."""
    meet = _search(ptr, head, parent, rank, up, down, src_csr, in_ptr, in_pos, red_csr, pot,
                   dist_f, dist_b, pred_f, pred_b, mark, space_f, space_b, end_pos, counts,
                   srcs, s_cost, tgts, t_cost, False)  # fmt: skip
    all_v = [np.int64(0)]
    all_v.pop()
    all_a = [np.int64(0)]
    all_a.pop()
    offs = [np.int64(0)]
    costs = [0.0]
    costs.pop()
    if meet == -1:
        _reset(space_f, space_b, counts, dist_f, dist_b, pred_f, pred_b, mark)
        return (
            False,
            np.zeros(0, np.int64),
            np.zeros(0, np.int64),
            np.zeros(1, np.int64),
            np.zeros(0),
        )
    # Exact d(sources, x) and d(x, targets) for both spaces: a via route is then the
    # shortest route through x, as with alternatives.via_alternatives' full trees.
    _descend(ptr, head, space_f, counts[0], down, dist_f, pred_f)
    _descend(ptr, head, space_b, counts[1], up, dist_b, pred_b)
    k = counts[0]
    score = np.full(k, np.inf)
    for t in range(k):
        v = space_f[t]
        if mark[v] & 2:
            score[t] = dist_f[v] + dist_b[v]
    idx = np.argsort(score, kind="mergesort")
    kept_len = np.zeros(n_routes)
    kept_n = np.zeros(n_routes, dtype=np.int64)
    shared = np.zeros(n_routes)
    shared_n = np.zeros(n_routes, dtype=np.int64)
    n_kept = 0
    for c in range(min(max_vias, k)):
        if score[idx[c]] == np.inf or n_kept >= n_routes:
            break
        x = space_f[idx[c]]
        verts, arcs, cost = _route_at(ptr, head, tail, order, unp, src_csr, dst_csr, w_csr,
                                      pred_f, pred_b, end_pos, srcs, s_cost, tgts, t_cost,
                                      x)  # fmt: skip
        simple = True
        for v in verts:
            if tag[v] & _CURRENT:
                simple = False
            tag[v] |= _CURRENT
        for v in verts:
            tag[v] &= ~_CURRENT
        if not simple:
            continue
        r_len = 0.0
        shared[:n_kept] = 0.0
        shared_n[:n_kept] = 0
        for v in verts:
            r_len += length[v]
            bits = tag[v]
            for q in range(n_kept):
                if (bits >> q) & 1:
                    shared[q] += length[v]
                    shared_n[q] += 1
        ok = True
        for q in range(n_kept):
            if shared[q] > max_overlap * min(r_len, kept_len[q]):
                ok = False
            if shared_n[q] == verts.size and kept_n[q] == verts.size:
                ok = False  # the same route (possible only at max_overlap 1)
        if not ok:
            continue
        for v in verts:
            tag[v] |= np.int64(1) << np.int64(n_kept)
            all_v.append(v)
        for a in arcs:
            all_a.append(a)
        offs.append(offs[-1] + verts.size)
        costs.append(cost)
        kept_len[n_kept] = r_len
        kept_n[n_kept] = verts.size
        n_kept += 1
    for v in all_v:
        tag[v] = 0
    _reset(space_f, space_b, counts, dist_f, dist_b, pred_f, pred_b, mark)
    return True, np.array(all_v), np.array(all_a), np.array(offs), np.array(costs)


def warm_up() -> None:
    """Compile the kernels on a tiny graph (a server does it at start)."""
    g = TurnGraph([0, 1, 2, 1], [1, 2, 0, 0], n_vertices=3)
    from app.routing.search import reweight

    h = Hierarchy(g, np.array([0, 1, 2]))
    m = h.customize(reweight(g, [1.0, 1.0, 1.0, 0.5]))
    shortest_path(m, [0], [2])
    via_alternatives(m, [0], [2], vertex_length_m=np.ones(3), n_routes=2)
