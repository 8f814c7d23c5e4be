"""Exact shortest paths on the edge-expanded (turn) graph, with negative weights.

This module knows nothing about energy or vehicles (STYLE.md: *what* an edge or
turn costs is the weights module's business, *how* we search is this one's).
It takes arrays and returns arrays:

* a :class:`TurnGraph` is built once per region from the allowed turns
  ``(arc_from[i], arc_to[i])`` between turn-graph vertices (the road graph's
  directed edges, numbered ``0 .. n_vertices - 1``);
* :func:`reweight` turns one weight set (one number per arc, in the caller's
  arc order; e.g. energy in kWh, possibly negative, or time in s) into a
  :class:`Weighting` whose *reduced* arc weights are all ``>= 0``;
* :func:`shortest_path` runs Dijkstra on the reduced weights from a set of
  source vertices (with initial costs) to a set of target vertices (with final
  costs) and reports the path's cost in the ORIGINAL weights.

Negative weights (docs/model.md §5)
------------------------------
Downhill edges and speed drops regenerate, so energy arcs can be negative, but
no cycle is negative. We never clamp a negative weight to zero (that changes
which route is optimal; ``tests/routing`` has a graph where it does). Instead,
a potential ``p`` per vertex makes every arc non-negative,
``w'(u, v) = w(u, v) + p(u) - p(v) >= 0``, which shifts the cost of every
``s -> t`` path by the same ``p(s) - p(t)`` and so keeps their order:

1. the caller's physical potential ``phi`` (``c·[m g h + ½ m_i v²]`` at the end
   of each edge) removes most negative arcs at no search cost;
2. one Bellman–Ford pass (frontier-based, vectorized with numpy) from a virtual
   source with 0-weight arcs to every vertex gives Johnson's potential for the
   arcs still negative; it detects a negative cycle and raises
   :class:`NegativeCycleError` naming one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

import app.synthesis.capping  # noqa: F401 (chooses numba's cache folder: numba reads it on import)

# isort: split
import numba

__all__ = [
    "NegativeCycleError",
    "NoRouteError",
    "Path",
    "TurnGraph",
    "Weighting",
    "negative_cycles",
    "reweight",
    "shortest_path",
]

#: Relative size below which a negative reduced weight is floating-point
#: round-off (set to exactly 0); see :func:`reweight`.
ROUND_OFF_RTOL = 1e-12

_NO_PRED = -9999  # scipy.sparse.csgraph's "no predecessor" marker


class NegativeCycleError(ValueError):
    """The weight set has a cycle of negative total weight: no shortest path exists.

    Attributes
    ----------
    cycle : numpy.ndarray or None
        Turn-graph vertices of one negative cycle, in order (the arc from the
        last back to the first closes it), when one could be extracted.
    cycle_weight : float or None
        Total weight of that cycle in the original units (< 0).
    """

    def __init__(self, msg: str, *, cycle: np.ndarray | None = None, cycle_weight=None):
        super().__init__(msg)
        self.cycle = cycle
        self.cycle_weight = cycle_weight


class NoRouteError(LookupError):
    """No target vertex can be reached from any source vertex."""


def _as_vertex_array(values, *, name: str, n_vertices: int) -> np.ndarray:
    arr = np.asarray(values)
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        msg = f"{name} must be one-dimensional, got shape {arr.shape}"
        raise ValueError(msg)
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        msg = f"{name} must hold integer vertex ids, got dtype {arr.dtype}"
        raise ValueError(msg)
    arr = arr.astype(np.int64, copy=False)
    bad = (arr < 0) | (arr >= n_vertices)
    if bad.any():
        msg = f"{name} has vertex id {int(arr[bad][0])} outside 0..{n_vertices - 1}"
        raise ValueError(msg)
    return arr


class TurnGraph:
    """Topology of the turn graph in CSR form, shared by all its weight sets.

    Parameters
    ----------
    arc_from, arc_to : array_like of int, shape (n_arcs,)
        Tail and head vertex of each allowed turn. Arc ``i`` is referred to by
        ``i`` everywhere (weight arrays, :attr:`Path.arcs`). Each ``(from, to)``
        pair may appear only once; self-loops are allowed.
    n_vertices : int
        Number of vertices (the road graph's directed edges).

    Raises
    ------
    ValueError
        On mismatched lengths, out-of-range vertex ids or a repeated arc.
    """

    def __init__(self, arc_from, arc_to, *, n_vertices: int):
        n_vertices = int(n_vertices)
        if n_vertices < 1:
            msg = f"n_vertices must be >= 1, got {n_vertices}"
            raise ValueError(msg)
        src = _as_vertex_array(arc_from, name="arc_from", n_vertices=n_vertices)
        dst = _as_vertex_array(arc_to, name="arc_to", n_vertices=n_vertices)
        if src.shape != dst.shape:
            msg = f"arc_from has {src.size} arcs but arc_to has {dst.size}"
            raise ValueError(msg)
        self.n_vertices = n_vertices
        self.n_arcs = int(src.size)
        self.arc_from = src
        self.arc_to = dst
        self.arc_from.setflags(write=False)
        self.arc_to.setflags(write=False)

        key = src * n_vertices + dst
        order = np.argsort(key, kind="stable")
        key_sorted = key[order]
        dup = np.flatnonzero(key_sorted[1:] == key_sorted[:-1])
        if dup.size:
            i, j = sorted((int(order[dup[0]]), int(order[dup[0] + 1])))
            msg = f"arc ({int(src[i])}, {int(dst[i])}) is given twice, as arcs {i} and {j}"
            raise ValueError(msg)
        # CSR position -> caller's arc id, and back.
        self._order = order
        self._key = key_sorted
        self._src = src[order]
        self._dst = dst[order]
        self._indices = self._dst.astype(np.int32)
        counts = np.bincount(self._src, minlength=n_vertices)
        self._indptr = np.concatenate(([0], np.cumsum(counts))).astype(np.int32)
        # Incoming arcs per vertex (CSR positions grouped by head), for arrival costs.
        self._in_pos = np.argsort(self._dst, kind="stable")
        in_counts = np.bincount(self._dst, minlength=n_vertices)
        self._in_indptr = np.concatenate(([0], np.cumsum(in_counts)))
        # The reversed graph in CSR form (arcs grouped by head), for backward trees.
        self._in_indices = self._src[self._in_pos].astype(np.int32)

    def __repr__(self) -> str:
        return f"TurnGraph(n_vertices={self.n_vertices}, n_arcs={self.n_arcs})"

    def arc_ids(self, vertices) -> np.ndarray:
        """Arc ids joining consecutive vertices of a path.

        Parameters
        ----------
        vertices : array_like of int, shape (n,)
            A vertex sequence.

        Returns
        -------
        numpy.ndarray of int64, shape (n - 1,)
            ``arc_ids[i]`` is the arc from ``vertices[i]`` to ``vertices[i + 1]``.

        Raises
        ------
        ValueError
            If two consecutive vertices are not joined by an arc.
        """
        v = _as_vertex_array(vertices, name="vertices", n_vertices=self.n_vertices)
        return self._order[self._positions(v)]

    def _positions(self, v: np.ndarray) -> np.ndarray:
        """CSR positions of the arcs joining consecutive vertices of ``v``."""
        if v.size < 2:
            return np.zeros(0, dtype=np.int64)
        key = v[:-1] * self.n_vertices + v[1:]
        pos = np.searchsorted(self._key, key)
        # A key past the last arc's is clipped onto it and differs (fewer calls: ~30 a query).
        bad = self._key.take(pos, mode="clip") != key if self.n_arcs else np.ones_like(pos)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            msg = f"no arc from vertex {int(v[i])} to vertex {int(v[i + 1])} (path position {i})"
            raise ValueError(msg)
        return pos


@dataclass(frozen=True, eq=False)  # holds arrays: compare by identity (or Path.key())
class Weighting:
    """One weight set on a :class:`TurnGraph`, with its non-negative reweighting.

    Build it with :func:`reweight`. All per-arc arrays are in the caller's arc
    order; units are those of the weights given (e.g. kWh or s).

    Attributes
    ----------
    graph : TurnGraph
    weights : numpy.ndarray, shape (n_arcs,)
        Original arc weights (``+inf`` = arc not usable in this weight set).
    potential : numpy.ndarray, shape (n_vertices,)
        Total potential ``p = phi + p_johnson``; ``reduced = weights + p[from] - p[to]``.
    reduced : numpy.ndarray, shape (n_arcs,)
        Reduced arc weights, all ``>= 0``.
    n_negative : int
        Arcs negative in the original weights.
    n_negative_after_phi : int
        Arcs still negative after the physical potential (what Johnson fixed).
    bellman_ford_rounds : int
        Frontier rounds of the Bellman–Ford pass (0 when none was needed).
    n_rounded_to_zero : int
        Reduced weights in ``[-tol, 0)`` set to exactly 0 as round-off.
    tolerance : float
        That ``tol = ROUND_OFF_RTOL * scale`` (same unit as the weights).
    """

    graph: TurnGraph
    weights: np.ndarray
    potential: np.ndarray
    reduced: np.ndarray
    n_negative: int
    n_negative_after_phi: int
    bellman_ford_rounds: int
    n_rounded_to_zero: int
    tolerance: float
    _reduced_csr: np.ndarray = field(repr=False)

    def path_cost(self, vertices, *, source_cost: float = 0.0, target_cost: float = 0.0) -> float:
        """Cost of a vertex sequence in the original weights.

        Parameters
        ----------
        vertices : array_like of int
            A path in the turn graph (consecutive vertices joined by arcs).
        source_cost, target_cost : float
            Initial cost on the first vertex and final cost on the last one.

        Returns
        -------
        float
            ``source_cost + sum of arc weights + target_cost``, in weight units.
        """
        arcs = self.graph.arc_ids(vertices)
        return float(source_cost) + float(self.weights[arcs].sum()) + float(target_cost)


def _check_weights(weights, *, n_arcs: int, name: str) -> np.ndarray:
    w = np.asarray(weights, dtype=np.float64)
    if w.shape != (n_arcs,):
        msg = f"{name} must have shape ({n_arcs},), one per arc, got {w.shape}"
        raise ValueError(msg)
    bad = np.isnan(w) | (w == -np.inf)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        msg = f"{name}[{i}] is {w[i]}; weights must be finite or +inf (unusable arc)"
        raise ValueError(msg)
    return w


def reweight(graph: TurnGraph, weights, *, phi=None) -> Weighting:
    """Make one weight set non-negative by a vertex potential, exactly.

    Parameters
    ----------
    graph : TurnGraph
    weights : array_like of float, shape (n_arcs,)
        Arc weights in the caller's arc order, any sign (energy in kWh, time in
        s, ...). ``+inf`` marks an arc unusable in this weight set.
    phi : array_like of float, shape (n_vertices,), optional
        A physical potential in the same unit (e.g. ``c·[m g h + ½ m_i v²]`` in
        kWh at the end of each road edge), applied first. Any ``phi`` is valid
        (a potential never changes path order); a good one leaves few negative
        arcs for the Bellman–Ford pass.

    Returns
    -------
    Weighting
        With ``reduced = weights + p[from] - p[to] >= 0`` for ``p = phi + p_j``,
        ``p_j <= 0`` Johnson's potential (shortest distance from a virtual
        source joined to every vertex by a 0-weight arc).

    Raises
    ------
    NegativeCycleError
        If some cycle has negative total weight (no shortest path exists).
    ValueError
        On malformed inputs.

    Notes
    -----
    Round-off: after an exact Bellman–Ford fixpoint, ``w + p(u) - p(v)`` can
    still come out a few ulps below zero. Such values, with magnitude below
    ``tol = ROUND_OFF_RTOL · scale`` (``scale`` = the largest finite
    ``|weight|``, ``|phi|`` or ``|potential|``), are set to exactly 0, both
    after ``phi`` (so that a zero-weight cycle cannot pass for a negative one)
    and after Johnson; they are arithmetic
    noise, not road physics. A more negative reduced weight is never clamped:
    it would mean a broken potential, and raises ``ValueError``.
    """
    n = graph.n_vertices
    w_in = _check_weights(weights, n_arcs=graph.n_arcs, name="weights")
    w = w_in[graph._order]
    u, v = graph._src, graph._dst
    if phi is None:
        phi_arr = np.zeros(n)
    else:
        phi_arr = np.asarray(phi, dtype=np.float64)
        if phi_arr.shape != (n,):
            msg = f"phi must have shape ({n},), one per vertex, got {phi_arr.shape}"
            raise ValueError(msg)
        if not np.all(np.isfinite(phi_arr)):
            i = int(np.flatnonzero(~np.isfinite(phi_arr))[0])
            msg = f"phi[{i}] is {phi_arr[i]}; the potential must be finite"
            raise ValueError(msg)
    w1 = w + phi_arr[u] - phi_arr[v]
    n_negative = int(np.count_nonzero(w < 0))
    finite_w = w_in[np.isfinite(w_in)]
    w_scale = float(np.abs(finite_w).max()) if finite_w.size else 0.0
    # An arc whose weight is exactly the potential difference (zero-cost cycles,
    # a time set with phi = 0 aside) comes out as ±ulps: snap that noise to 0 before
    # Bellman–Ford, or a zero-weight cycle could look like a negative one.
    tiny_phi = (w1 < 0) & (w1 >= -ROUND_OFF_RTOL * max(w_scale, float(np.abs(phi_arr).max())))
    w1[tiny_phi] = 0.0
    n_neg_phi = int(np.count_nonzero(w1 < 0))

    if n_neg_phi:
        p_j, rounds = _bellman_ford_potential(graph, w1, w)
    else:
        p_j, rounds = np.zeros(n), 0
    p = phi_arr + p_j
    reduced = w1 + p_j[u] - p_j[v]

    scale = max(w_scale, float(np.abs(p).max()), float(np.abs(phi_arr).max()))
    tol = ROUND_OFF_RTOL * scale
    neg = reduced < 0
    tiny = neg & (reduced >= -tol)
    if np.any(neg & ~tiny):
        i = int(np.flatnonzero(neg & ~tiny)[0])
        msg = (
            f"reduced weight {reduced[i]!r} of arc {int(graph._order[i])} is negative beyond "
            f"round-off (tol {tol:.3g}); the potential is inconsistent"
        )
        raise ValueError(msg)
    reduced[tiny] = 0.0
    reduced_user = np.empty_like(reduced)
    reduced_user[graph._order] = reduced
    for arr in (w_in, p, reduced_user, reduced):
        arr.setflags(write=False)
    return Weighting(
        graph=graph,
        weights=w_in,
        potential=p,
        reduced=reduced_user,
        n_negative=n_negative,
        n_negative_after_phi=n_neg_phi,
        bellman_ford_rounds=rounds,
        n_rounded_to_zero=int(np.count_nonzero(tiny | tiny_phi)),
        tolerance=tol,
        _reduced_csr=reduced,
    )


def _bellman_ford_potential(
    graph: TurnGraph, w: np.ndarray, w_orig: np.ndarray
) -> tuple[np.ndarray, int]:
    """Johnson's potential for CSR-ordered weights ``w``: distances from a virtual source.

    Frontier Bellman–Ford, vectorized: each round relaxes, at once, the arcs
    leaving the vertices whose distance dropped in the previous round. With a
    good physical potential only a few arcs are negative and it converges in a
    handful of rounds. A simple path never weighs less than the sum of all
    negative arcs, so a distance below that bound (or still dropping after
    ``n_vertices`` rounds) proves a negative cycle.
    """
    n = graph.n_vertices
    d = np.zeros(n)
    pred = np.full(n, -1, dtype=np.int64)  # CSR position of the arc that set d
    finite = np.isfinite(w)
    neg_w = w[finite & (w < 0)]
    floor = float(neg_w.sum()) * (1.0 + 1e-9) - 1e-300
    # Round 1: only arcs with negative weight can improve on d = 0.
    frontier_arcs = np.flatnonzero(w < 0)
    rounds = 0
    while frontier_arcs.size:
        rounds += 1
        changed = _relax(graph, w, d, pred, frontier_arcs, 0.0)
        if changed is None:
            break
        if d[changed].min() < floor or rounds > n:
            start = int(changed[np.argmin(d[changed])])
            raise _negative_cycle_error(graph, pred, start, w_orig)
        frontier_arcs = _arcs_out_of(graph, changed)
    return d, rounds


def _relax(graph: TurnGraph, w, d, pred, frontier_arcs, tol: float) -> np.ndarray | None:
    """One frontier Bellman–Ford round: relax ``frontier_arcs`` (CSR positions) at once,
    keeping the best candidate per head; ``d``, ``pred`` updated in place. Returns the
    vertices whose distance dropped by more than ``tol``, or None if none did."""
    cand = d[graph._src[frontier_arcs]] + w[frontier_arcs]
    heads = graph._dst[frontier_arcs]
    better = cand < d[heads] - tol
    if not better.any():
        return None
    arcs_b, cand_b, heads_b = frontier_arcs[better], cand[better], heads[better]
    order = np.lexsort((cand_b, heads_b))
    heads_s = heads_b[order]
    first = np.ones(heads_s.size, dtype=bool)
    first[1:] = heads_s[1:] != heads_s[:-1]
    sel = order[first]
    changed = heads_b[sel]
    d[changed] = cand_b[sel]
    pred[changed] = arcs_b[sel]
    return changed


def _arcs_out_of(graph: TurnGraph, vertices: np.ndarray) -> np.ndarray:
    """CSR positions of every arc leaving ``vertices`` (the next Bellman–Ford frontier)."""
    return _csr_runs(graph._indptr, vertices)[0]


def negative_cycles(graph: TurnGraph, weights, *, check_every: int = 8) -> list[np.ndarray]:
    """Negative cycles of a weight set, several at once (empty when there is none).

    Frontier Bellman–Ford from a virtual source (as :func:`reweight`), but instead of
    stopping at the first sign of a negative cycle it looks, every ``check_every``
    rounds, for cycles in the predecessor graph, each of which is negative (every
    predecessor arc satisfies ``d(v) >= d(u) + w(u, v)``, strictly for the last one
    set), and returns all of them; a caller can then repair every cycle found in one
    go. An empty list means the pass converged: no negative cycle exists.

    Returns
    -------
    list of numpy.ndarray
        Each the turn-graph vertices of one negative cycle, in order.
    """
    n = graph.n_vertices
    w_in = _check_weights(weights, n_arcs=graph.n_arcs, name="weights")
    w = w_in[graph._order]
    finite = w[np.isfinite(w)]
    tol = ROUND_OFF_RTOL * (float(np.abs(finite).max()) if finite.size else 0.0)
    d = np.zeros(n)
    pred = np.full(n, -1, dtype=np.int64)
    frontier_arcs = np.flatnonzero(w < -tol)
    rounds = 0
    best = np.full(n, np.inf)
    best_arc = np.full(n, -1, dtype=np.int64)
    indptr = np.asarray(graph._indptr, dtype=np.int64)
    while frontier_arcs.size:
        # The rounds up to the next check, compiled: each is _relax then _arcs_out_of.
        stop = min((rounds // check_every + 1) * check_every, n + 1)
        frontier_arcs, rounds, converged = _relax_rounds(
            indptr, graph._src, graph._dst, w, d, pred, frontier_arcs, tol, rounds, stop,
            best, best_arc,
        )  # fmt: skip
        if converged:
            return []
        cycles = _predecessor_cycles(graph, pred, w, tol)
        if cycles or rounds > n:
            return cycles
    return []


@numba.njit(cache=True)
def _relax_rounds(indptr, src, dst, w, d, pred, frontier, tol, rounds, stop, best, best_arc):
    """Frontier Bellman–Ford rounds as :func:`_relax` and :func:`_arcs_out_of` make them (the
    same distances and predecessors: every candidate from the distances before the round,
    the least per head, the first frontier arc among equals; heads in ascending order),
    until round ``stop``. Returns (next frontier, rounds done, done without a check).
    ``best`` (inf)
    and ``best_arc`` are scratch arrays over the vertices, returned as given."""
    n = d.size
    heads = np.empty(n, dtype=np.int64)
    while frontier.size and rounds < stop:
        rounds += 1
        k = 0
        for i in range(frontier.size):
            f = frontier[i]
            c = d[src[f]] + w[f]
            h = dst[f]
            if c < d[h] - tol and c < best[h]:
                if best_arc[h] < 0:
                    heads[k] = h
                    k += 1
                best[h] = c
                best_arc[h] = f
        if k == 0:
            return frontier[:0], rounds, True
        changed = np.sort(heads[:k])
        total = 0
        for i in range(k):
            h = changed[i]
            d[h] = best[h]
            pred[h] = best_arc[h]
            best[h] = np.inf
            best_arc[h] = -1
            total += indptr[h + 1] - indptr[h]
        frontier = np.empty(total, dtype=np.int64)
        m = 0
        for i in range(k):
            h = changed[i]
            for a in range(indptr[h], indptr[h + 1]):
                frontier[m] = a
                m += 1
    # An empty frontier ends the search unchecked unless this was a check round.
    return frontier, rounds, frontier.size == 0 and rounds < stop


def _predecessor_cycles(
    graph: TurnGraph, pred: np.ndarray, w: np.ndarray, tol: float
) -> list[np.ndarray]:
    """The cycles of the predecessor graph (vertex -> tail of the arc that set it)."""
    n = graph.n_vertices
    p = np.where(pred >= 0, graph._src[np.maximum(pred, 0)], -1)
    cycles = []
    seen = np.zeros(n, dtype=bool)
    for x in _landing_points(p).tolist():
        if seen[x]:
            continue
        walk = [x]
        seen[x] = True
        y = int(p[x])
        while y != x:
            walk.append(y)
            seen[y] = True
            y = int(p[y])
        cyc = np.array(walk[::-1], dtype=np.int64)
        weight = float(w[graph._positions(np.concatenate((cyc, cyc[:1])))].sum())
        if weight < -tol:
            cycles.append(cyc)
    return cycles


@numba.njit(cache=True)
def _landing_points(p):
    """The distinct vertices ``p^(2^k)(v)`` (ascending) for the first ``2^k >= n``: a vertex
    ``n`` or more steps up the predecessor graph lies on a cycle, so every cycle of it has
    one of them."""
    n = p.size
    jump, nxt = p.copy(), np.empty(n, dtype=p.dtype)
    span = 1
    while span < n:
        for i in range(n):
            nxt[i] = jump[jump[i]] if jump[i] >= 0 else -1
        jump, nxt = nxt, jump
        span *= 2
    hit = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        if jump[i] >= 0:
            hit[jump[i]] = True
    return np.flatnonzero(hit)


def _concat_ranges(starts: np.ndarray, lens: np.ndarray) -> np.ndarray:
    """``concatenate([arange(s, s + k) for s, k in zip(starts, lens)])``, vectorized."""
    total = int(lens.sum())
    offsets = np.repeat(starts - np.concatenate(([0], np.cumsum(lens)[:-1])), lens)
    return np.arange(total) + offsets


def _csr_runs(indptr: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions ``indptr[r] … indptr[r + 1] - 1`` of every row ``r`` in ``rows``, and the
    index in ``rows`` each position belongs to (the rows' runs, concatenated)."""
    lo = np.asarray(indptr[rows], dtype=np.int64)
    cnt = np.asarray(indptr[rows + 1], dtype=np.int64) - lo
    return _concat_ranges(lo, cnt), np.repeat(np.arange(len(rows)), cnt)


def _negative_cycle_error(
    graph: TurnGraph, pred: np.ndarray, start: int, w_orig: np.ndarray
) -> NegativeCycleError:
    """Walk predecessor arcs from ``start`` into the negative cycle they must contain."""
    n = graph.n_vertices
    seen: dict[int, int] = {}
    walk: list[int] = []
    x = start
    while x not in seen and pred[x] >= 0 and len(walk) <= n:
        seen[x] = len(walk)
        walk.append(x)
        x = int(graph._src[pred[x]])
    if x in seen:
        cyc = np.array(walk[seen[x] :][::-1], dtype=np.int64)
        # Weight in the original units: arcs cyc[i] -> cyc[i+1] and back to cyc[0].
        closed = np.concatenate((cyc, cyc[:1]))
        weight = float(w_orig[graph._positions(closed)].sum())
        shown = ", ".join(str(int(c)) for c in cyc[:12]) + (" ..." if cyc.size > 12 else "")
        msg = (
            f"negative cycle of total weight {weight:.6g} through {cyc.size} vertices "
            f"[{shown}]: no shortest path exists; check the weights of these turns"
        )
        return NegativeCycleError(msg, cycle=cyc, cycle_weight=weight)
    msg = f"negative cycle reachable through vertex {start}: no shortest path exists"
    return NegativeCycleError(msg)


@dataclass(frozen=True, eq=False)  # holds arrays: compare by identity (or Path.key())
class Path:
    """A route in the turn graph.

    Attributes
    ----------
    vertices : numpy.ndarray of int64
        Turn-graph vertices (road-graph directed edges) from source to target.
    arcs : numpy.ndarray of int64
        Arc ids (caller's order) between consecutive vertices; one fewer.
    cost : float
        ``source cost + sum of original arc weights + target cost``, in the
        weight set's unit (e.g. kWh); exact, not recovered from potentials.
    """

    vertices: np.ndarray
    arcs: np.ndarray
    cost: float

    @property
    def source(self) -> int:
        """First vertex."""
        return int(self.vertices[0])

    @property
    def target(self) -> int:
        """Last vertex."""
        return int(self.vertices[-1])

    def key(self) -> tuple[int, ...]:
        """Hashable identity of the vertex sequence (for deduplication)."""
        return tuple(int(x) for x in self.vertices)


def _endpoint_costs(vertices, costs, *, name: str, n_vertices: int):
    """Validated unique endpoint vertices with their (minimum) costs."""
    verts = _as_vertex_array(vertices, name=name, n_vertices=n_vertices)
    if verts.size == 0:
        msg = f"{name} is empty; give at least one vertex"
        raise ValueError(msg)
    if costs is None:
        c = np.zeros(verts.size)
    else:
        c = np.asarray(costs, dtype=np.float64).reshape(-1)
        if c.shape != verts.shape:
            msg = f"{name} has {verts.size} vertices but its costs have {c.size} values"
            raise ValueError(msg)
        if not np.all(np.isfinite(c)):
            i = int(np.flatnonzero(~np.isfinite(c))[0])
            msg = f"cost {c[i]} of {name}[{i}] (vertex {int(verts[i])}) is not finite"
            raise ValueError(msg)
    # A vertex given twice keeps its cheaper cost.
    order = np.lexsort((c, verts))
    vs = verts[order]
    first = np.ones(vs.size, dtype=bool)
    first[1:] = vs[1:] != vs[:-1]
    return vs[first], c[order][first]


def _arc_mask(graph: TurnGraph, arcs, *, name: str) -> np.ndarray:
    a = np.asarray(arcs).reshape(-1)
    if a.size and not np.issubdtype(a.dtype, np.integer):
        msg = f"{name} must hold integer arc ids, got dtype {a.dtype}"
        raise ValueError(msg)
    a = a.astype(np.int64)
    bad = (a < 0) | (a >= graph.n_arcs)
    if bad.any():
        msg = f"{name} has arc id {int(a[bad][0])} outside 0..{graph.n_arcs - 1}"
        raise ValueError(msg)
    mask = np.zeros(graph.n_arcs, dtype=bool)
    mask[a] = True
    return mask


def _search_weights(
    weighting: Weighting, *, arc_factor, arc_surcharge, blocked_arcs, blocked_vertices
) -> np.ndarray:
    """Reduced weights in CSR order after penalties and blocking (all >= 0 or +inf)."""
    g = weighting.graph
    w = weighting._reduced_csr
    if arc_factor is None and arc_surcharge is None and blocked_arcs is None:
        if blocked_vertices is None:
            return w  # read-only; no copy needed
    w = w.copy()
    if arc_factor is not None:
        f = np.asarray(arc_factor, dtype=np.float64)
        if f.shape != (g.n_arcs,) or not np.all(np.isfinite(f)) or np.any(f < 0):
            msg = f"arc_factor must be {g.n_arcs} finite values >= 0, got shape {f.shape}"
            raise ValueError(msg)
        finite = np.isfinite(w)
        w[finite] *= f[g._order][finite]
    if arc_surcharge is not None:
        s = np.asarray(arc_surcharge, dtype=np.float64)
        if s.shape != (g.n_arcs,) or not np.all(np.isfinite(s)) or np.any(s < 0):
            msg = f"arc_surcharge must be {g.n_arcs} finite values >= 0, got shape {s.shape}"
            raise ValueError(msg)
        w += s[g._order]
    if blocked_arcs is not None:
        w[_arc_mask(g, blocked_arcs, name="blocked_arcs")[g._order]] = np.inf
    if blocked_vertices is not None:
        bv = _as_vertex_array(blocked_vertices, name="blocked_vertices", n_vertices=g.n_vertices)
        vm = np.zeros(g.n_vertices, dtype=bool)
        vm[bv] = True
        w[vm[g._src] | vm[g._dst]] = np.inf
    return w


def shortest_path(
    weighting: Weighting,
    sources,
    targets,
    *,
    source_costs=None,
    target_costs=None,
    arc_factor=None,
    arc_surcharge=None,
    blocked_arcs=None,
    blocked_vertices=None,
    allow_single_vertex: bool = True,
    bound_paths=(),
) -> Path:
    """Exact least-cost path from any source vertex to any target vertex.

    Minimizes ``source_cost[s] + sum of arc weights + target_cost[t]`` over
    paths from a source ``s`` to a target ``t``, by Dijkstra
    (``scipy.sparse.csgraph.dijkstra``) from a virtual vertex joined to the
    sources, on the reduced weights (plus penalties, if any).

    Parameters
    ----------
    weighting : Weighting
        From :func:`reweight`.
    sources, targets : array_like of int
        Turn-graph vertices where the route may start / end (e.g. the road
        edges an origin or destination was snapped onto).
    source_costs, target_costs : array_like of float, optional
        Cost, in the weight set's unit, from the origin point to the end of
        each source vertex, and from the start of each target vertex to the
        destination point (default 0). Any sign.
    arc_factor : array_like of float, shape (n_arcs,), optional
        Multiplies each arc's *reduced* weight (``>= 0``; for alternatives).
    arc_surcharge : array_like of float, shape (n_arcs,), optional
        Added to each arc's reduced weight (``>= 0``, weight units).
    blocked_arcs : array_like of int, optional
        Arc ids that may not be used.
    blocked_vertices : array_like of int, optional
        Vertices that may not be used (nor start nor end the route).
    allow_single_vertex : bool
        If True (default) a vertex in both ``sources`` and ``targets`` is a
        route by itself, of cost ``source_cost + target_cost``. Set it False
        when that is not a valid route (destination behind the origin on the
        same road edge): the route must then use at least one turn, and may
        come back to its first vertex.
    bound_paths : sequence of Path, optional
        Known routes between these endpoints (e.g. earlier alternatives). The
        cheapest of them, under the current weights and penalties, bounds the
        search radius; the result is still exact, only faster.

    Returns
    -------
    Path
        Its ``cost`` is in the ORIGINAL weights (summed, not undone from the
        potentials) and includes the source and target costs. With penalties
        the path minimizes the penalized cost; ``cost`` stays unpenalized.

    Raises
    ------
    NoRouteError
        If no target can be reached.
    """
    g = weighting.graph
    n = g.n_vertices
    srcs, s_cost = _endpoint_costs(sources, source_costs, name="sources", n_vertices=n)
    tgts, t_cost = _endpoint_costs(targets, target_costs, name="targets", n_vertices=n)
    w = _search_weights(
        weighting,
        arc_factor=arc_factor,
        arc_surcharge=arc_surcharge,
        blocked_arcs=blocked_arcs,
        blocked_vertices=blocked_vertices,
    )
    if blocked_vertices is not None:
        bv = _as_vertex_array(blocked_vertices, name="blocked_vertices", n_vertices=n)
        keep_s, keep_t = ~np.isin(srcs, bv), ~np.isin(tgts, bv)
        srcs, s_cost, tgts, t_cost = srcs[keep_s], s_cost[keep_s], tgts[keep_t], t_cost[keep_t]
        if srcs.size == 0 or tgts.size == 0:
            msg = "every source or every target vertex is blocked"
            raise NoRouteError(msg)
    return _search(weighting, w, srcs, s_cost, tgts, t_cost, allow_single_vertex, bound_paths)


def _search(
    weighting: Weighting,
    w: np.ndarray,
    srcs: np.ndarray,
    s_cost: np.ndarray,
    tgts: np.ndarray,
    t_cost: np.ndarray,
    allow_single_vertex: bool,
    bound_paths=(),
) -> Path:
    g = weighting.graph
    p = weighting.potential
    # Virtual source S = vertex n, arcs S -> s of reduced weight s_cost - p(s) + c >= 0.
    # Then dist(v) = (true cost to v) - p(v) + c for every v, so a target's total is
    # dist(t) + p(t) + t_cost - c: the constant c does not change the argmin.
    s_red = s_cost - p[srcs]
    s_red = s_red - s_red.min()
    mat = virtual_source_csr(g, w, srcs, s_red)
    t_extra = p[tgts] + t_cost
    # Any known route bounds the optimum's score, so Dijkstra may stop at the radius
    # that route would need (``limit``): exact, and it skips the far side of the graph.
    limit = np.inf
    for bp in bound_paths:
        i_s = np.searchsorted(srcs, bp.vertices[0])
        i_t = np.searchsorted(tgts, bp.vertices[-1])
        if i_s < srcs.size and srcs[i_s] == bp.vertices[0] and i_t < tgts.size:
            if tgts[i_t] == bp.vertices[-1]:
                score = s_red[i_s] + w[g._positions(bp.vertices)].sum() + t_extra[i_t]
                limit = min(limit, score - t_extra.min())
    if np.isfinite(limit):
        # Slack for summation order (relative) and the cancellation of p(t) (absolute).
        limit = max(limit, 0.0) * (1.0 + 1e-9) + 1e3 * weighting.tolerance + 1e-300
    dist, pred = dijkstra(mat, directed=True, indices=g.n_vertices, return_predecessors=True,
                          limit=limit)  # fmt: skip
    return _tree_best(weighting, w, dist, pred, srcs, s_cost, tgts, t_cost, allow_single_vertex)


def virtual_source_csr(
    g: TurnGraph, w: np.ndarray, vertices: np.ndarray, w_virtual: np.ndarray, *,
    reverse: bool = False,
) -> sp.csr_matrix:  # fmt: skip
    """The turn graph (``reverse``: its arcs reversed) as a CSR matrix of reduced weights
    ``w`` (CSR order), plus a virtual vertex ``n`` with arcs to ``vertices`` of weights
    ``w_virtual``: built from the graph's own CSR arrays (the row of ``n`` appended), not
    from coordinates, which scipy would sort for every query."""
    if reverse:
        data, indices, indptr = w[g._in_pos], g._in_indices, g._in_indptr
    else:
        data, indices, indptr = w, g._indices, g._indptr
    n = g.n_vertices
    return sp.csr_matrix(
        (np.concatenate((data, w_virtual)),
         np.concatenate((indices, np.asarray(vertices, dtype=np.int32))),
         np.append(indptr, indptr[-1] + len(vertices)).astype(np.int32)),
        shape=(n + 1, n + 1),
    )  # fmt: skip


def path_in_tree(
    weighting: Weighting,
    dist: np.ndarray,
    pred: np.ndarray,
    sources,
    targets,
    *,
    source_costs=None,
    target_costs=None,
    allow_single_vertex: bool = True,
) -> Path:
    """:func:`shortest_path` read off a shortest-path tree already grown from the same
    sources and source costs (``dist``, ``pred`` of a Dijkstra from the virtual vertex
    ``n`` on the reduced weights, as :func:`~app.routing.alternatives.via_alternatives`
    grows its forward tree): the same path, without a second search."""
    n = weighting.graph.n_vertices
    srcs, s_cost = _endpoint_costs(sources, source_costs, name="sources", n_vertices=n)
    tgts, t_cost = _endpoint_costs(targets, target_costs, name="targets", n_vertices=n)
    w = weighting._reduced_csr
    return _tree_best(weighting, w, dist, pred, srcs, s_cost, tgts, t_cost, allow_single_vertex)


def _tree_best(weighting, w, dist, pred, srcs, s_cost, tgts, t_cost, allow_single_vertex):
    """The least-cost route to a target in the tree ``dist``/``pred`` (grown from the
    virtual vertex ``n``), its cost in the original weights, endpoints included."""
    g = weighting.graph
    n = g.n_vertices
    t_extra = weighting.potential[tgts] + t_cost
    if allow_single_vertex:
        score = dist[tgts] + t_extra
        best = int(np.argmin(score))
        if not np.isfinite(score[best]):
            msg = f"no target among {tgts.size} reachable from {srcs.size} source vertices"
            raise NoRouteError(msg)
        last, via = int(tgts[best]), None
    else:
        # Arrive at a target through one of its incoming arcs (at least one turn).
        slots, owner = _csr_runs(g._in_indptr, tgts)
        if slots.size == 0:
            msg = "no target vertex has an incoming turn"
            raise NoRouteError(msg)
        pos = g._in_pos[slots]
        score = dist[g._src[pos]] + w[pos] + t_extra[owner]
        best = int(np.argmin(score))
        if not np.isfinite(score[best]):
            msg = f"no target among {tgts.size} reachable from {srcs.size} source vertices"
            raise NoRouteError(msg)
        last, via = int(g._src[pos[best]]), int(tgts[owner[best]])
    rev = [last]
    x = last
    while True:
        x = int(pred[x])
        if x == n or x == _NO_PRED:
            break
        rev.append(x)
    verts = np.array(rev[::-1] + ([via] if via is not None else []), dtype=np.int64)
    pos_path = g._positions(verts)
    s_map = dict(zip(srcs.tolist(), s_cost.tolist(), strict=True))
    t_map = dict(zip(tgts.tolist(), t_cost.tolist(), strict=True))
    cost = (
        s_map[int(verts[0])]
        + float(weighting.weights[g._order[pos_path]].sum())
        + t_map[int(verts[-1])]
    )
    return Path(vertices=verts, arcs=g._order[pos_path], cost=cost)
