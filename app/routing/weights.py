"""Additive energy and time weights of a region for one vehicle, driver and signal case.

docs/model.md §5: a route's synthesized energy is, to good accuracy, the sum of

* a *cruise* weight per edge: the predictive battery energy (traction with
  the conditional powertrain coefficient, plus accessory power) of driving
  the edge at its cruise speed over its grade profile, and its time;
* a *transition* weight per turn (pair of consecutive edges): the extra
  energy and time of the speed change or stop between them over cruising
  the same distance: braking into a slower edge happens at the end of the
  first, accelerating into a faster one at the start of the second; a stop
  is a brake to rest, a dwell and a launch;
* a *start* (launch from rest) and an *end* (brake to rest) weight per edge,
  for the route's two ends.

**Cruise speeds: the likely run, checked.** The synthesis merges consecutive
same-limit edges without a stop into one stretch and lowers its plateau only
where the stretch is too short for its launch and braking
(:mod:`app.synthesis.route_profile`). An arc ``a → b`` knows only ``a`` and ``b``, so
every edge is given a *likely continuation* both ways (:func:`continuations`:
among its turns, one at the same limit, then the least heading change; docs/routing.md
measures how often it is the route's own next edge), and
cruises at the plateau of the run it would be merged into along them
(:func:`likely_run_speeds`, the planner's plateau rule); a transition longer
than its edge runs on over the likely next edges (a launch) or back over the
likely previous ones (a braking), on their grades, as the synthesis places it
past a junction (docs/routing.md compares this with the other choices tried). A launch
into
an edge off its likely run, where the run ahead is too short for the launch and its
braking, is charged at the plateau that fits (:func:`_short_entry_runs`).

Such weights are no longer a proof against negative cycles: on a small
roundabout, launches and brakings too long for 10 m edges of ±20 % grade,
charged on the guessed continuation, can sum to less than nothing around the
loop, and exact search needs none. So they are *checked*: every edge on a
negative cycle (:func:`app.routing.search.negative_cycles`, all those one
Bellman–Ford pass finds) falls back to its *sustainable* speed, the highest
plateau, at most its limit, that leaves room on the edge (or its forced chain,
:class:`Chains`) for the launch from the slowest speed it can be entered at and
the braking to the slowest speed it can be left at (0 where it stops), solved
as a fixed point over the graph (:func:`sustainable_speeds`); the check repeats
until no negative cycle is left (docs/routing.md counts the rounds). It ends: a cycle
whose edges are all at sustainable speeds describes a real, continuous profile on its
own geometry (its transitions fit without spilling), whose predictive energy is at least
its road load (docs/model.md §5), so it is not negative; and the weights returned have
passed the check.

Transitions are evaluated on the profile itself: each is sampled at
:data:`TRANSITION_SAMPLES` mid-step points (:func:`app.synthesis.hill.launch_samples`,
the synthesis's own kinematics), with the grade read from the edge's grade profile
at the position of each sample; each distinct (edge, speed) braking or launch once,
:data:`CHUNK_SAMPLES` samples at a time, so a weight set costs a few arrays per arc
whatever the region's size. Each row of samples is integrated in one compiled pass
(grades, traction check, battery power, the cruise it replaces) on the energy and
synthesis layers' compiled twins of their numpy models
(:func:`app.energy.predictive.power_one_w`, :func:`app.synthesis.capping.max_forces_n`).
The launch from rest and the braking to rest inside an edge, where a route starts and
ends, are tabulated on demand for the edges a query snaps to (:class:`EndpointTables`).
Measurements: ``docs/cost_model.md`` (``python -m benchmarks weights``).

The planner still re-synthesizes every candidate end to end with the true
limits and ranks by that.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

import app.synthesis.capping  # noqa: F401 (chooses numba's cache folder: numba reads it on import)

# isort: split
import numba

from app import parallel
from app.energy.predictive import PredictivePower, power_one_w
from app.energy.tractive import glider_params, tractive_force_one_n
from app.graph.region import RegionGraph
from app.routing.path_plan import dwell_table
from app.routing.search import TurnGraph, negative_cycles
from app.synthesis import DriverModel
from app.synthesis.capping import (
    TractionLimits,
    cap_launches,
    max_forces_n,
    top_speeds_mps,
)
from app.synthesis.hill import launch_samples, max_plateaus_mps, transition_pieces

SIGNAL_MODES = ("red", "green", "expected")
TRANSITION_SAMPLES = 48
"""Mid-step samples per transition (0 → 90 km/h in 21 s: 0.44 s steps; the integrand is
smooth but for the coefficient switching where the power changes sign)."""
FIXPOINT_ROUNDS = 500
MAX_SPILL_HOPS = 64
RUN_CAP_M = 5000.0
REPAIR_ROUNDS = 50
CRAWL_MPS = 1.0
"""Cruise speed charged on a grade the vehicle cannot hold (a stall in the synthesis)."""
CAP_GRADE_POINTS = 48
"""Grade samples along a capped launch (its grade grid, for the kernel)."""
CAP_EXTENT_FACTOR = 3.0
CAP_EXTENT_M = 100.0
"""A capped launch is followed over at most this factor of the wish's distance plus this."""
CHUNK_SAMPLES = 1 << 16
"""Transition samples integrated at once (a few MiB of temporaries, whatever the region)."""
PLATEAU_SPLIT = 1 << 15
"""Runs at or above which the plateau bisection is split over the cores
(:mod:`app.parallel`; the transition chunks always are)."""
ENDPOINT_CACHE = 1 << 14
"""Edges whose endpoint tables a weight set keeps, per side (then the cache restarts)."""
ENDPOINT_PREFILL_EDGES = 20_000
"""Regions up to this many edges tabulate every edge's ends once a set is served
(:meth:`EndpointTables.prefill`); larger ones only the edges their queries end on."""
ENDPOINT_OFFSETS = 5
"""Offsets per edge (0, L/4, …, L) at which the launch from rest (the route's start) and the
braking to rest (its end) are tabulated; a snapped point's are interpolated between them."""


class EndpointTables:
    """The launch from rest starting, and the braking to rest ending, at
    :data:`ENDPOINT_OFFSETS` offsets ``i·L/(ENDPOINT_OFFSETS − 1)`` of edges, computed
    on demand for the edges a query ends on and kept (up to :data:`ENDPOINT_CACHE`
    edges per side): a route has two ends, and tabulating every edge of a region would
    be most of a weight set's work and memory.

    ``compute(edges, start)`` gives the energies (J) and times (s), each
    ``(len(edges), ENDPOINT_OFFSETS)``.
    """

    def __init__(self, compute: Callable[[np.ndarray, bool], tuple[np.ndarray, np.ndarray]]):
        self._compute = compute
        self._cache: tuple[dict[int, np.ndarray], dict[int, np.ndarray]] = ({}, {})
        self._dense: list[tuple[np.ndarray, np.ndarray] | None] = [None, None]
        self._lock = threading.Lock()

    def prefill(self, n_edges: int, *, chunk_edges: int = 4096) -> None:
        """Tabulate every edge (in chunks), so that no query computes its ends: for small
        regions, where the tables cost little (Andorra: ~0.5 s CPU, 160 bytes per
        edge; a 27.5k-edge grid 2.8 s), e.g. from a background thread once the weight
        set is served."""
        for start in (False, True):
            parts = [self._compute(np.arange(i, min(i + chunk_edges, n_edges)), start)
                     for i in range(0, n_edges, chunk_edges)]  # fmt: skip
            self._dense[start] = (np.concatenate([p[0] for p in parts]),
                                  np.concatenate([p[1] for p in parts]))  # fmt: skip

    def rows(self, edges, *, start: bool) -> tuple[np.ndarray, np.ndarray]:
        """Energies (J) and times (s) of ``edges`` at the offsets, ``(len(edges), K)``."""
        dense = self._dense[start]
        if dense is not None:
            e = np.asarray(edges, dtype=np.int64).ravel()
            return dense[0][e], dense[1][e]
        keys = np.asarray(edges, dtype=np.int64).ravel().tolist()
        cache = self._cache[start]
        with self._lock:
            missing = sorted({k for k in keys if k not in cache})
        new: dict[int, np.ndarray] = {}
        if missing:
            en, ti = self._compute(np.asarray(missing, dtype=np.int64), start)
            new = {k: np.stack((en[i], ti[i])) for i, k in enumerate(missing)}
        with self._lock:
            tab = [new[k] if k in new else cache[k] for k in keys]
            if len(cache) + len(new) > ENDPOINT_CACHE:
                cache.clear()
            cache.update(new)
        if not tab:
            return np.zeros((0, ENDPOINT_OFFSETS)), np.zeros((0, ENDPOINT_OFFSETS))
        both = np.stack(tab)
        return both[:, 0], both[:, 1]

    def all(self, n_edges: int, *, start: bool) -> tuple[np.ndarray, np.ndarray]:
        """The tables of every edge (for inspection; not cached)."""
        return self._compute(np.arange(n_edges), start)

    @staticmethod
    def blend(a: EndpointTables, b: EndpointTables, p: float) -> EndpointTables:
        """``p·a + (1 − p)·b`` (the expected value of two signal cases)."""

        def compute(edges, start):
            (ae, at), (be, bt) = a._compute(edges, start), b._compute(edges, start)
            return p * ae + (1.0 - p) * be, p * at + (1.0 - p) * bt

        return EndpointTables(compute)


@dataclass(frozen=True)
class Weights:
    """Additive weights of every edge and turn (energies in J, times in s).

    ``turn_*`` are indexed like ``region.turn_from_edge``; ``edge_*`` and
    ``cruise_speed_mps`` like the edges; ``piece_cruise_j`` is the cruise energy of
    every grade piece (``region.gp_*``), for the part of an end edge a route drives,
    ``piece_cruise_s`` its time. ``ends`` (:class:`EndpointTables`) gives the launch
    from rest and the braking to rest inside an edge, where a route starts and ends
    (:meth:`endpoint`); ``start_*`` / ``end_*`` are those at every edge's start and end.
    """

    cruise_speed_mps: np.ndarray
    edge_energy_j: np.ndarray
    edge_time_s: np.ndarray
    turn_energy_j: np.ndarray
    turn_time_s: np.ndarray
    piece_cruise_j: np.ndarray
    piece_cruise_s: np.ndarray
    ends: EndpointTables

    def endpoint(
        self, region: RegionGraph, edges, offsets_m, *, start: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """Energy (J) and time (s) of a route's first (``start``) or last edges, at offsets.

        Start: the launch from rest beginning at the offset, and cruising from the offset
        to the edge's end. End: the braking to rest ending at the offset, minus cruising
        from the offset to the edge's end (the arc into an edge charges all of it). So
        start + arcs + end is the additive cost of a route between two snapped points.
        The transitions are interpolated between the tabulated offsets; the cruise is
        summed over the edge's grade pieces.
        """
        e = np.asarray(edges, dtype=np.int64)
        L = np.asarray(region.edge_length_m[e], dtype=np.float64)
        x = np.clip(np.asarray(offsets_m, dtype=np.float64), 0.0, L)
        k = ENDPOINT_OFFSETS - 1
        f = np.divide(x, L, out=np.zeros(e.size), where=L > 0) * k
        i = np.minimum(f.astype(np.int64), k - 1)
        w = f - i
        tab_e, tab_t = self.ends.rows(e, start=start)
        rows = np.arange(e.size)
        trans_e = (1.0 - w) * tab_e[rows, i] + w * tab_e[rows, i + 1]
        trans_t = (1.0 - w) * tab_t[rows, i] + w * tab_t[rows, i + 1]
        pieces = (self.piece_cruise_j, self.piece_cruise_s)
        rest_e, rest_t = _cruise_beyond(
            region, pieces, (self.edge_energy_j, self.edge_time_s), e, x
        )
        if start:
            return trans_e + rest_e, trans_t + rest_t
        return trans_e - rest_e, trans_t - rest_t

    @property
    def start_energy_j(self) -> np.ndarray:
        """The launch from rest at every edge's start, J (all edges: for inspection)."""
        return self.ends.all(self.edge_energy_j.size, start=True)[0][:, 0]

    @property
    def start_time_s(self) -> np.ndarray:
        return self.ends.all(self.edge_energy_j.size, start=True)[1][:, 0]

    @property
    def end_energy_j(self) -> np.ndarray:
        """The braking to rest at every edge's end, J (all edges: for inspection)."""
        return self.ends.all(self.edge_energy_j.size, start=False)[0][:, -1]

    @property
    def end_time_s(self) -> np.ndarray:
        return self.ends.all(self.edge_energy_j.size, start=False)[1][:, -1]

    @property
    def nbytes(self) -> int:
        """Bytes of the arrays of this weight set (the endpoint cache aside)."""
        return sum(getattr(self, f).nbytes for f in self.__dataclass_fields__ if f != "ends")

    @staticmethod
    def blend(a: Weights, b: Weights, p: float) -> Weights:
        """``p·a + (1 − p)·b`` for every weight (expected value of two cases)."""
        arrays = {
            name: p * getattr(a, name) + (1.0 - p) * getattr(b, name)
            for name in Weights.__dataclass_fields__ if name != "ends"
        }  # fmt: skip
        return Weights(**arrays, ends=EndpointTables.blend(a.ends, b.ends, p))


# ---------------------------------------------------------------------- forced chains
@dataclass(frozen=True)
class Chains:
    """Edges joined by *forced* turns, numbered in driving order.

    A turn ``e → f`` is forced when it is the only turn out of ``e``, the only
    turn into ``f``, both have the same speed limit and the vehicle does not stop
    between them: every path that drives ``e`` drives ``f`` next, and the
    synthesis merges the two into one stretch (:mod:`app.synthesis.route_profile`). A
    chain is a maximal run of such edges (most are one edge long).

    Attributes
    ----------
    chain_of_edge
        Chain id of every edge.
    start_m
        Each edge's start in a coordinate where the chains lie end to end
        (chain ``c`` spans ``[base[c], base[c] + length[c]]``).
    base, length
        Start and length of each chain in that coordinate, m.
    order
        Edges sorted by ``start_m`` (chain by chain, in driving order).
    order_start_m
        ``start_m[order]`` (sorted, for lookups).
    forced_turn
        Per turn id given to :func:`find_chains`: is it forced.
    """

    chain_of_edge: np.ndarray
    start_m: np.ndarray
    base: np.ndarray
    length: np.ndarray
    order: np.ndarray
    order_start_m: np.ndarray
    forced_turn: np.ndarray


def find_chains(region: RegionGraph, turn_ids: np.ndarray, stops_at_end: np.ndarray) -> Chains:
    """The forced chains of ``region`` for the allowed ``turn_ids`` (see :class:`Chains`)."""
    r = region
    n = r.n_edges
    frm = r.turn_from_edge[turn_ids]
    to = r.turn_to_edge[turn_ids]
    limit = np.asarray(r.edge_speed_kph)
    out_deg = np.bincount(frm, minlength=n)
    in_deg = np.bincount(to, minlength=n)
    forced = (
        (out_deg[frm] == 1) & (in_deg[to] == 1) & (limit[frm] == limit[to])
        & ~stops_at_end[frm] & (frm != to)
    )  # fmt: skip
    nxt = np.full(n, -1, dtype=np.int64)
    nxt[frm[forced]] = to[forced]
    has_prev = np.zeros(n, dtype=bool)
    has_prev[to[forced]] = True
    # Walk each chain from its head (compiled: one short walk per edge, and the pure
    # cycles, a loop of forced turns with no way out, need the same treatment).
    chain, order_a, n_chains = _walk_chains(nxt, np.flatnonzero(~has_prev))
    lengths = np.asarray(r.edge_length_m, dtype=np.float64)
    cum = np.concatenate(([0.0], np.cumsum(lengths[order_a])))
    start = np.empty(n)
    start[order_a] = cum[:-1]
    length = np.bincount(chain, weights=lengths, minlength=n_chains)
    base = np.concatenate(([0.0], np.cumsum(length)[:-1]))
    return Chains(chain, start, base, length, order_a, cum[:-1], forced)


@numba.njit(cache=True)
def _walk_chains(nxt, heads):
    """Chain id of every edge and the edges in chain order: walked from each head, then
    from every edge not reached (the pure cycles)."""
    n = nxt.size
    chain = np.full(n, -1, dtype=np.int64)
    order = np.empty(n, dtype=np.int64)
    k = 0
    n_chains = 0
    for j in range(heads.size + n):
        head = heads[j] if j < heads.size else j - heads.size
        if chain[head] >= 0:
            continue
        x = head
        while x >= 0 and chain[x] < 0:
            chain[x] = n_chains
            order[k] = x
            k += 1
            x = nxt[x]
        n_chains += 1
    return chain, order[:k], n_chains


# ---------------------------------------------------------------------- continuations
@dataclass(frozen=True)
class Continuations:
    """Per edge, the edge a transition running past its end (``next_edge``) or before its
    start (``prev_edge``) is read on, and the run it is merged into continues on: -1
    where there is none (:func:`continuations`)."""

    next_edge: np.ndarray
    prev_edge: np.ndarray


def continuations(region: RegionGraph, turn_ids: np.ndarray) -> Continuations:
    """The likely continuation of every edge, both ways (module docstring): among its
    allowed turns other than U-turns, one at the same speed limit if there is one, then
    the least heading change. A forced chain's next edge is its only continuation."""
    r = region
    n = r.n_edges
    frm = r.turn_from_edge[turn_ids]
    to = r.turn_to_edge[turn_ids]
    keep = ~r.turn_uturn[turn_ids] & (frm != to)
    frm, to = frm[keep], to[keep]
    limit = np.asarray(r.edge_speed_kph, dtype=np.float64)
    score = np.abs(np.asarray(r.turn_angle_deg[turn_ids][keep], dtype=np.float64)) + np.where(
        limit[frm] == limit[to], 0.0, 1000.0
    )
    nxt = np.full(n, -1)
    prv = np.full(n, -1)
    for own, other, out in ((frm, to, nxt), (to, frm, prv)):
        _least_score(own, score, other, out, np.empty(n))
    return Continuations(nxt, prv)


@numba.njit(cache=True)
def _least_score(own, score, other, out, best):
    """``out[e]``: ``other`` of the turn of least ``score`` among those with ``own == e``,
    the first of equals (a stable sort's first; NaN scores last), in one pass."""
    for i in range(own.size):
        e, sc = own[i], score[i]
        if out[e] < 0 or sc < best[e] or (best[e] != best[e] and sc == sc):
            out[e] = other[i]
            best[e] = sc


def likely_run_speeds(
    region: RegionGraph, stops_at_end: np.ndarray, cont: Continuations, driver: DriverModel
) -> np.ndarray:
    """Plateau (m/s) of every edge on the run the synthesis would merge it into if the
    route went on along the likely continuations both ways (same limit, no stop)."""
    r = region
    lim = np.asarray(r.edge_speed_kph, dtype=np.float64) / 3.6
    L = np.asarray(r.edge_length_m, dtype=np.float64)
    nxt, prv = cont.next_edge, cont.prev_edge
    ns, ps = np.maximum(nxt, 0), np.maximum(prv, 0)
    jf = (nxt >= 0) & ~stops_at_end & (lim[ns] == lim)
    jb = (prv >= 0) & ~stops_at_end[ps] & (lim[ps] == lim)
    fwd, back, tail, head = _runs(L, ns, ps, jf, jb, MAX_SPILL_HOPS, RUN_CAP_M)
    run_len = fwd + back - L
    after_e = nxt[tail]
    before_e = prv[head]
    out_stop = stops_at_end[tail] | (after_e < 0)
    in_stop = (before_e < 0) | stops_at_end[np.maximum(before_e, 0)]
    v = lim.copy()
    seen = None
    for _ in range(FIXPOINT_ROUNDS):
        v_in = np.where(in_stop, 0.0, np.minimum(v[np.maximum(before_e, 0)], v))
        v_out = np.where(out_stop, 0.0, np.minimum(v[np.maximum(after_e, 0)], v))
        # Only the runs whose inputs changed since the last round can change now.
        c = _changed(seen, (v_in, v_out, v))
        seen = (v_in, v_out, v)
        best = _plateaus_mps(v_in[c], v_out[c], run_len[c], v[c], driver)
        if not np.any(best < v[c] - 1e-12):
            break
        v = v.copy()
        v[c] = np.minimum(v[c], best)
    return v


def _runs(L, ns, ps, jf, jb, hops, cap_m):
    """Length of every edge's run ahead (``fwd``) and behind (``back``), itself included,
    capped at ``cap_m``, and the edges the run ends on, as :func:`_runs_by_rounds` gives
    them, walked once per chain (:func:`_chain_runs`) instead of ``hops`` rounds over
    every edge. The two agree when all those rounds run, which they do when some run is
    longer than ``hops`` edges or than ``cap_m`` (every real region: Andorra, Monaco);
    otherwise the rounds are run."""
    fwd, tail, deep_f = _chain_runs(L, ns, jf, hops, cap_m)
    back, head, deep_b = _chain_runs(L, ps, jb, hops, cap_m)
    capped = np.any(jf & (fwd[ns] == cap_m)) or np.any(jb & (back[ps] == cap_m))
    if L.size and L.min() > 0.0 and (deep_f or deep_b or capped):
        return fwd, back, tail, head
    return _runs_by_rounds(L, ns, ps, jf, jb, hops, cap_m)


@numba.njit(cache=True)
def _chain_runs(L, nxt, joins, hops, cap_m):
    """One direction of :func:`_runs`: ``min(L[i] + (L[n1] + (… + L[n_h])), cap_m)`` along
    the chain ``i, n1 = nxt[i], …`` while ``joins``, to its end or ``h = hops`` edges on
    (the rounds' nested sum: a cap applied at every round caps the whole), the edge it
    ends on, and whether any chain is longer than ``hops`` (or a cycle)."""
    n = L.size
    # The chain's predecessors of every edge (a counting sort), then breadth-first from the
    # chain ends backwards: each edge after the one it continues on.
    start = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        if joins[i]:
            start[nxt[i] + 1] += 1
    for i in range(n):
        start[i + 1] += start[i]
    fill = start[:-1].copy()
    pred = np.empty(max(start[n], 1), dtype=np.int64)
    for i in range(n):
        if joins[i]:
            pred[fill[nxt[i]]] = i
            fill[nxt[i]] += 1
    total = np.empty(n)
    end = np.empty(n, dtype=np.int64)
    depth = np.full(n, -1, dtype=np.int64)
    queue = np.empty(n, dtype=np.int64)
    q_n = 0
    for i in range(n):
        if not joins[i]:
            depth[i] = 0
            total[i] = L[i] + 0.0
            end[i] = i
            queue[q_n] = i
            q_n += 1
    q = 0
    while q < q_n:
        u = queue[q]
        q += 1
        for j in range(start[u], start[u + 1]):
            p = pred[j]
            if depth[u] + 1 <= hops:
                depth[p] = depth[u] + 1
                total[p] = L[p] + total[u]
                end[p] = end[u]
                queue[q_n] = p
                q_n += 1
    deep = False
    path = np.empty(hops + 1, dtype=np.int64)
    for i in range(n):
        if depth[i] < 0:  # more than hops edges on, or a cycle: the first hops + 1 edges
            deep = True
            path[0] = i
            for k in range(hops):
                path[k + 1] = nxt[path[k]]
            acc = L[path[hops]]
            for k in range(hops - 1, -1, -1):
                acc = L[path[k]] + acc
            total[i] = acc
            end[i] = path[hops]
    for i in range(n):
        total[i] = min(total[i], cap_m)
    return total, end, deep


@numba.njit(cache=True)
def _runs_by_rounds(L, ns, ps, jf, jb, hops, cap_m):
    """Length of every edge's run ahead (``fwd``) and behind (``back``), itself included,
    capped at ``cap_m``, and the edges the run ends on: rounds in which each edge takes
    its continuation's figures (at most ``hops``, until the lengths stop changing)."""
    n = L.size
    fwd, back = L.copy(), L.copy()
    tail, head = np.arange(n), np.arange(n)
    fwd_new, back_new = np.empty(n), np.empty(n)
    tail_new, head_new = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
    for _ in range(hops):
        same = True
        for i in range(n):
            fwd_new[i] = L[i] + (fwd[ns[i]] if jf[i] else 0.0)
            back_new[i] = L[i] + (back[ps[i]] if jb[i] else 0.0)
            tail_new[i] = tail[ns[i]] if jf[i] else tail[i]
            head_new[i] = head[ps[i]] if jb[i] else head[i]
            same = same and fwd_new[i] == fwd[i] and back_new[i] == back[i]
        tail, tail_new = tail_new, tail
        head, head_new = head_new, head
        if same:
            break
        for i in range(n):
            fwd[i] = min(fwd_new[i], cap_m)
            back[i] = min(back_new[i], cap_m)
    return fwd, back, tail, head


def _changed(seen, now) -> np.ndarray:
    """Indices where any array of ``now`` differs from ``seen`` (all when ``seen`` is None)."""
    if seen is None:
        return np.arange(now[0].size)
    diff = np.zeros(now[0].size, dtype=bool)
    for a, b in zip(seen, now, strict=True):
        diff |= a != b
    return np.flatnonzero(diff)


# ---------------------------------------------------------------------- grades
class _GradeLookup:
    """Grade at a position along an edge, from the region's grade-profile CSR."""

    def __init__(self, region: RegionGraph) -> None:
        self.lengths = np.ascontiguousarray(region.edge_length_m, dtype=np.float64)
        self.gp_ptr = np.ascontiguousarray(region.gp_ptr, dtype=np.int64)
        self.gp_offset = np.ascontiguousarray(region.gp_offset_m, dtype=np.float64)
        self.piece_grade = np.ascontiguousarray(region.gp_grade, dtype=np.float64)
        self.edge_grade = np.ascontiguousarray(region.edge_grade, dtype=np.float64)
        self._none = np.full(1, -1, dtype=np.int64)

    def at(self, edge, x_m, cont: Continuations | None = None):
        """Grade on ``edge`` at ``x_m`` from its start, broadcasting.

        Without ``cont`` the position is clamped to the edge. With it
        (:func:`continuations`), a position before the edge's start or past its end is
        read on the likely previous (or next) edges, hop by hop, clamped where there is
        none; along a forced chain those are the chain's own edges (its only road).
        The piece is found among the edge's own pieces, in its own coordinate.
        """
        edge, x = np.broadcast_arrays(np.asarray(edge, dtype=np.int64),
                                      np.asarray(x_m, dtype=np.float64))  # fmt: skip
        nxt = self._none if cont is None else np.asarray(cont.next_edge, dtype=np.int64)
        prv = self._none if cont is None else np.asarray(cont.prev_edge, dtype=np.int64)
        out = _grade_at(np.ascontiguousarray(edge).ravel(), np.ascontiguousarray(x).ravel(),
                        self.lengths, self.gp_ptr, self.gp_offset, self.piece_grade,
                        self.edge_grade, nxt, prv, cont is not None, MAX_SPILL_HOPS)  # fmt: skip
        return out.reshape(edge.shape)

    def kernel_args(self, cont: Continuations | None):
        """The arrays :func:`_grades` reads, in its order (``cont`` as in :meth:`at`)."""
        nxt = self._none if cont is None else np.asarray(cont.next_edge, dtype=np.int64)
        prv = self._none if cont is None else np.asarray(cont.prev_edge, dtype=np.int64)
        return (self.lengths, self.gp_ptr, self.gp_offset, self.piece_grade, self.edge_grade,
                nxt, prv, cont is not None, MAX_SPILL_HOPS)  # fmt: skip


@numba.njit(cache=True, nogil=True)  # the weight pool's threads run it side by side
def _grade_at(edge, x_m, lengths, ptr, offset, piece_grade, edge_grade, nxt, prv, spill, hops):
    out = np.empty(edge.size)
    _grades(edge, x_m, out, lengths, ptr, offset, piece_grade, edge_grade, nxt, prv, spill, hops)
    return out


@numba.njit(cache=True, nogil=True)  # the weight pool's threads run it side by side
def _grades(edge, x_m, out, lengths, ptr, offset, piece_grade, edge_grade, nxt, prv, spill, hops):
    """:meth:`_GradeLookup.at` of the positions ``x_m`` on ``edge``, into ``out`` (the loop
    body written out: a compiled call per position, passing these arrays, costs ~10x it)."""
    for i in range(edge.size):
        e, x = edge[i], x_m[i]
        if spill:
            for _ in range(hops):
                if x >= lengths[e] and nxt[e] >= 0:
                    x -= lengths[e]
                    e = nxt[e]
                elif x < 0.0 and prv[e] >= 0:
                    e = prv[e]
                    x += lengths[e]
                else:
                    break
        lo, hi = ptr[e], ptr[e + 1]
        if hi == lo:
            out[i] = edge_grade[e]
            continue
        x = min(max(x, 0.0), lengths[e] * (1 - 1e-12))
        # The last piece starting at or before x (its first starts at 0), by bisection of
        # the edge's own piece starts.
        a, b = lo + 1, hi
        while a < b:
            mid = (a + b) >> 1
            if offset[mid] <= x:
                a = mid + 1
            else:
                b = mid
        out[i] = piece_grade[a - 1]


# ---------------------------------------------------------------------- pieces of the model
def sustainable_speeds(
    region: RegionGraph,
    turn_ids: np.ndarray,
    stops_at_end: np.ndarray,
    driver: DriverModel,
    chains: Chains | None = None,
) -> np.ndarray:
    """Cruise speed per edge (m/s) that fits its worst-case launch and braking (module doc).

    With ``chains`` (:func:`find_chains`) the rule applies to whole forced chains, as
    the synthesis drives them: one plateau per chain, whose launch and braking must
    fit in the chain's length, with the worst-case neighbours of its first and last
    edge. Without, every edge is its own chain.

    Parameters
    ----------
    turn_ids
        The turns the router allows (indices into ``region.turn_*``).
    stops_at_end
        Per edge: the vehicle stops at its end (in the signal case at hand).
    """
    r = region
    if chains is None:
        chains = find_chains(r, turn_ids, np.ones(r.n_edges, dtype=bool))  # no forced turns
    cid = chains.chain_of_edge
    n = chains.length.size
    external = ~chains.forced_turn
    frm = cid[r.turn_from_edge[turn_ids][external]]
    to = cid[r.turn_to_edge[turn_ids][external]]
    stop_turn = stops_at_end[r.turn_from_edge[turn_ids][external]]
    tail_stops = np.zeros(n, dtype=bool)
    tail_stops[cid[stops_at_end]] = True  # only a chain's last edge can stop
    v = np.zeros(n)
    v[cid] = np.asarray(r.edge_speed_kph, dtype=np.float64) / 3.6  # one limit per chain
    seen = None
    for _ in range(FIXPOINT_ROUNDS):
        # Slowest speed at each chain's start (over its predecessors) and end (successors).
        before, after = _slowest_ends(v, frm, to, stop_turn, tail_stops)
        # Only the chains whose inputs changed since the last round can change now.
        c = _changed(seen, (before, after, v))
        seen = (before, after, v)
        best = _plateaus_mps(before[c], after[c], chains.length[c], v[c], driver)
        if not np.any(best < v[c]):
            break
        v = v.copy()
        v[c] = np.minimum(v[c], best)
    return v[cid]


@numba.njit(cache=True)
def _slowest_ends(v, frm, to, stop_turn, tail_stops):
    """Per chain, the slowest junction speed over its predecessors (``before``) and its
    successors (``after``; 0 where it stops), 0 where it has none (from or to rest): the
    junction speed is 0 at a stop, else the slower chain's speed (one pass over the turns,
    instead of two ``np.minimum.at``)."""
    n = v.size
    before = np.full(n, np.inf)
    after = np.full(n, np.inf)
    for c in range(n):
        if tail_stops[c]:
            after[c] = 0.0
    for i in range(frm.size):
        s = 0.0 if stop_turn[i] else min(v[frm[i]], v[to[i]])
        if s < before[to[i]]:
            before[to[i]] = s
        if s < after[frm[i]]:
            after[frm[i]] = s
    for c in range(n):
        if not np.isfinite(before[c]):
            before[c] = 0.0
        if not np.isfinite(after[c]):
            after[c] = 0.0
    return before, after


def _plateaus_mps(before, after, length_m, cap_mps, driver: DriverModel) -> np.ndarray:
    """:func:`~app.synthesis.hill.max_plateaus_mps` of 1-D arrays, split over the weight
    pool when large (each element is its own bisection: the same floats)."""
    n = len(before)
    if n < PLATEAU_SPLIT or parallel.THREADS < 2:
        return max_plateaus_mps(before, after, length_m, cap_mps, driver)
    out = np.empty(n)
    step = -(-n // parallel.THREADS)

    def part(lo: int) -> None:
        s = slice(lo, lo + step)
        out[s] = max_plateaus_mps(before[s], after[s], length_m[s], cap_mps[s], driver)

    parallel.run_all(part, range(0, n, step), pool="weights")
    return out


def _transition_costs(
    v_lo, v_hi, edge, grades: _GradeLookup, power: PredictivePower, driver: DriverModel, *,
    braking: bool, v_cruise, at_m=None, cont: Continuations | None = None,
    traction: TractionLimits | None = None,
):  # fmt: skip
    """Extra energy (J) and time (s) of launches (at an edge's start) or brakings (at its end).

    The transition runs between ``v_lo`` and ``v_hi`` on ``edge``, positioned at its start
    (launch) or ending at its end (braking); the extra is over cruising the same distance
    at ``v_cruise`` (the edge's own cruise speed, or less where the vehicle cannot hold
    it: :meth:`~app.synthesis.capping.TractionLimits.sustainable_speed_mps`) on the same
    grades. With ``cont`` (:func:`continuations`), a transition longer than its edge runs
    on into (launch) or back over (braking) the likely next or previous edges, on their
    grades. ``at_m`` (optional, shape ``(N, K)`` for ``N`` transitions) moves the
    launch's start, or the braking's end, from the edge's start or end to each of ``K``
    offsets: the results are then ``(N, K)``. With ``traction``, a launch that asks for
    more force than the vehicle has is driven at its limit, as the synthesis drives it
    (:func:`~app.synthesis.capping.cap_launches`); brakings are never limited.

    The transitions are integrated :data:`CHUNK_SAMPLES` samples at a time, so memory
    stays bounded whatever their number.
    """
    v_lo = np.asarray(v_lo, dtype=np.float64)
    v_hi = np.asarray(v_hi, dtype=np.float64)
    edge = np.asarray(edge, dtype=np.int64)
    v_cruise = np.asarray(v_cruise, dtype=np.float64)
    if at_m is None:
        ends = np.asarray(grades.lengths[edge] if braking else np.zeros(v_lo.shape))[:, None]
    else:
        ends = np.asarray(at_m, dtype=np.float64)
    e_out = np.zeros(ends.shape)
    t_out = np.zeros(ends.shape)
    idx = np.flatnonzero(v_hi > v_lo)
    step = max(1, CHUNK_SAMPLES // (ends.shape[1] * TRANSITION_SAMPLES))

    def chunk(c: int) -> None:  # rows of its own: the threads write disjoint slices
        i = idx[c : c + step]
        e_out[i], t_out[i] = _transition_chunk(
            v_lo[i], v_hi[i], edge[i], ends[i], v_cruise[i], grades, power, driver,
            braking=braking, cont=cont, traction=traction,
        )  # fmt: skip

    parallel.run_all(chunk, range(0, idx.size, step), pool="weights")
    if at_m is None:
        return e_out[:, 0], t_out[:, 0]
    return e_out, t_out


def _transition_chunk(lo, hi, ed, ends, vc, grades, power, driver, *, braking, cont, traction):
    """:func:`_transition_costs` of active transitions (``hi > lo``): (N, K) J and s.

    One compiled pass per row (transition × offset): the samples' grades, the traction
    check, the power integral and the cruise of the same stretch; the launches the
    vehicle cannot follow are capped (:func:`_capped_launches`) and integrated after."""
    _, x, v, a, total, dist = launch_samples(lo, hi, driver, TRANSITION_SAMPLES)
    lookup = grades.kernel_args(cont)
    tabs = _traction_args(traction)
    e, t, short = _transition_rows(x, v, a, total, dist, np.ascontiguousarray(ends), ed, vc,
                                   braking, lookup, power.params, tabs)  # fmt: skip
    if traction is not None and not braking and short.any():
        n_i, k_i = np.nonzero(short)
        dt_c, x_c, v_c, a_c, total_c, dist_c = _capped_launches(
            lo[n_i], hi[n_i], ed[n_i], ends[n_i, k_i], dist[n_i], grades, cont, traction, driver
        )
        g_c = grades.at(ed[n_i][:, None], ends[n_i, k_i][:, None] + x_c, cont)
        e[n_i, k_i], t[n_i, k_i] = _integrate_rows(dt_c, v_c, a_c, g_c, vc[n_i], total_c,
                                                   dist_c, power.params, tabs)  # fmt: skip
    return e, t


def _traction_args(traction: TractionLimits | None):
    """What the compiled integrals read of ``traction``: (on?, its tables, its glider)."""
    if traction is None:
        none = np.zeros(1)
        return (False, none, none, none, none, (0.0,) * 5)
    return (True, *traction.tables(), glider_params(traction))


@numba.njit(cache=True)
def _pairwise_sum(a, lo, n):
    """``np.sum`` of ``a[lo : lo + n]`` (n <= 128) by numpy's pairwise order (the same
    float as the numpy integrals this replaced)."""
    if n < 8:
        res = -0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    while i < n - (n % 8):
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@numba.njit(cache=True)
def _integral(dt, v, a, g, vc, total, dist, pw, tabs, w):
    """Extra energy (J) and time (s) of one sampled transition over cruising its stretch:
    the power integral minus the cruise at ``vc`` (or the sustainable speed, where less)
    of each run of one grade, summed in the order the numpy integrals summed. ``w``: a
    (4, n) work array."""
    on, top_g, top_v = tabs[0], tabs[3], tabs[4]
    n = v.size
    buf, vdt, run_g, top = w[0], w[1], w[2], w[3]
    for s in range(n):
        buf[s] = power_one_w(v[s], a[s], g[s], pw) * dt[s]
        vdt[s] = v[s] * dt[s]
    e_trans = _pairwise_sum(buf, 0, n)
    # Runs of one grade: their distances (into buf) and grades.
    n_run = 0
    s0 = 0
    while s0 < n:
        s1 = s0 + 1
        while s1 < n and g[s1] == g[s0]:
            s1 += 1
        buf[n_run] = vdt[s0] + _pairwise_sum(vdt, s0 + 1, s1 - s0 - 1) if s1 - s0 > 1 else vdt[s0]
        run_g[n_run] = g[s0]
        n_run += 1
        s0 = s1
    if on:
        top_speeds_mps(run_g[:n_run], top_g, top_v, top)
    e_cruise = 0.0
    t_run = 0.0
    slow = False
    for j in range(n_run):
        vs = min(vc, top[j]) if on else vc
        e_cruise += power_one_w(vs, 0.0, run_g[j], pw) * buf[j] / vs
        t_run += buf[j] / vs
        slow = slow or vs < vc
    if not on:
        return e_trans - e_cruise, total - dist / vc
    return e_trans - e_cruise, total - (t_run if slow else dist / vc)


@numba.njit(cache=True, nogil=True)  # the weight pool's threads run it side by side
def _transition_rows(x, v, a, total, dist, ends, ed, vc, braking, lookup, pw, tabs):
    """Every (transition, offset) row of a chunk (:func:`_transition_chunk`): energies and
    times (N, K), and which launches ask for more than the vehicle has (left at 0, for
    the caller to cap)."""
    lengths, ptr, offset, piece_grade, edge_grade, nxt, prv, spill, hops = lookup
    on, speeds, forces, gpar = tabs[0], tabs[1], tabs[2], tabs[5]
    rows, n_s = v.shape
    k_n = ends.shape[1]
    e_out = np.zeros((rows, k_n))
    t_out = np.zeros((rows, k_n))
    short = np.zeros((rows, k_n), dtype=np.bool_)
    dt = np.empty(n_s)
    vv, aa, xx, g = np.empty(n_s), np.empty(n_s), np.empty(n_s), np.empty(n_s)
    pos, f_max = np.empty(n_s), np.empty(n_s)
    e_row = np.empty(n_s, dtype=np.int64)
    work = np.empty((4, n_s))
    check = on and not braking
    for r in range(rows):
        h = total[r] / n_s
        for s in range(n_s):
            dt[s] = h
            e_row[s] = ed[r]
            if braking:  # the time mirror of the launch, ending at the offset
                vv[s], aa[s] = v[r, n_s - 1 - s], -a[r, n_s - 1 - s]
                xx[s] = (dist[r] - x[r, n_s - 1 - s]) - dist[r]
            else:
                vv[s], aa[s], xx[s] = v[r, s], a[r, s], x[r, s]
        if check:
            max_forces_n(vv, speeds, forces, f_max)
        for k in range(k_n):
            for s in range(n_s):
                pos[s] = ends[r, k] + xx[s]
            _grades(e_row, pos, g, lengths, ptr, offset, piece_grade, edge_grade, nxt, prv,
                    spill, hops)  # fmt: skip
            if check:
                for s in range(n_s):
                    room = f_max[s] - tractive_force_one_n(vv[s], 0.0, g[s], gpar)
                    if room / gpar[4] < aa[s]:
                        short[r, k] = True
                        break
                if short[r, k]:
                    continue
            e_out[r, k], t_out[r, k] = _integral(dt, vv, aa, g, vc[r], total[r], dist[r],
                                                 pw, tabs, work)  # fmt: skip
    return e_out, t_out, short


@numba.njit(cache=True, nogil=True)  # the weight pool's threads run it side by side
def _integrate_rows(dt, v, a, g, vc, total, dist, pw, tabs):
    """:func:`_integral` of sampled rows (the capped launches)."""
    rows, n_s = v.shape
    e_out, t_out = np.empty(rows), np.empty(rows)
    work = np.empty((4, n_s))
    for r in range(rows):
        e_out[r], t_out[r] = _integral(dt[r], v[r], a[r], g[r], vc[r], total[r], dist[r], pw,
                                       tabs, work)  # fmt: skip
    return e_out, t_out


def _capped_launches(lo, hi, edge, start_m, dist, grades, cont, traction, driver):
    """:func:`~app.synthesis.capping.cap_launches` of the launches ``lo → hi`` starting at
    ``start_m`` on ``edge``, their grade read along the likely continuations (on a grid
    of :data:`CAP_GRADE_POINTS` over a few times the wish's distance). Returns their
    (dt, x, v, a) samples, duration and distance."""
    peak, t1, t2, t3, _ = transition_pieces(lo, hi, driver)
    extent = CAP_EXTENT_FACTOR * dist + CAP_EXTENT_M
    step = extent / CAP_GRADE_POINTS
    at = start_m[:, None] + step[:, None] * np.arange(CAP_GRADE_POINTS)[None, :]
    g = grades.at(edge[:, None], at, cont)
    return cap_launches(lo, hi, peak, t1, t2, t3, step, g, traction, driver.max_accel_mps2,
                        driver.taper_ratio * driver.peak_jerk_mps3, TRANSITION_SAMPLES)  # fmt: skip


def cruise_energy_j(
    region: RegionGraph, speed_mps: np.ndarray, power: PredictivePower,
    traction: TractionLimits | None = None,
) -> np.ndarray:  # fmt: skip
    """Energy (J) of cruising every edge at ``speed_mps`` over its grade profile."""
    return _cruise_pieces(region, speed_mps, power, traction)[0]


def _cruise_pieces(
    region: RegionGraph, speed_mps: np.ndarray, power: PredictivePower,
    traction: TractionLimits | None, *, update=None,
):  # fmt: skip
    """Cruise energy (J) and time (s) of every edge and of every grade piece at ``speed_mps``
    (with ``traction``, at the speed the vehicle sustains on a piece where that is less,
    at least :data:`CRAWL_MPS`): (edge J, piece J, edge s, piece s). ``update``
    ``(previous result, edges)``: only those edges' speeds changed since it."""
    ptr = np.ascontiguousarray(region.gp_ptr, dtype=np.int64)
    grade = np.ascontiguousarray(region.gp_grade, dtype=np.float64)
    n = region.n_edges
    if update is not None:
        (energy, e_piece, time, t_piece), edges = update
        energy, e_piece, time, t_piece = energy.copy(), e_piece.copy(), time.copy(), t_piece.copy()
        blocks = [np.ascontiguousarray(edges, dtype=np.int64)]
    else:
        energy, time = np.empty(n), np.empty(n)
        e_piece, t_piece = np.empty(ptr[-1]), np.empty(ptr[-1])
        # Blocks of edges of about CHUNK_SAMPLES pieces (no array over every edge or piece
        # beyond the results).
        blocks, e0 = [], 0
        while e0 < n:
            e1 = min(max(int(np.searchsorted(ptr, ptr[e0] + CHUNK_SAMPLES, side="right")) - 1,
                         e0 + 1), n)  # fmt: skip
            blocks.append(np.arange(e0, e1))
            e0 = e1
    top_bare = np.zeros(1)
    if traction is not None and np.any(ptr[1:] == ptr[:-1]):  # edges without grade pieces
        top_bare = traction.top_speed_mps(np.asarray(region.edge_grade, dtype=np.float64))
    for block in blocks:  # the top speeds of a block's pieces (one compiled pass), its cruise
        counts = ptr[block + 1] - ptr[block]
        pos = np.cumsum(counts) - counts  # each edge's first piece in the block's tops
        top = np.zeros(0)
        if traction is not None:
            _, _, top_g, top_v = traction.tables()
            pieces = np.repeat(ptr[block] - pos, counts) + np.arange(counts.sum())
            top = np.empty(pieces.size)
            top_speeds_mps(grade[pieces], top_g, top_v, top)
        _cruise_of(block, ptr, np.ascontiguousarray(region.gp_offset_m, dtype=np.float64),
                   np.ascontiguousarray(region.edge_length_m, dtype=np.float64), grade,
                   np.ascontiguousarray(region.edge_grade, dtype=np.float64),
                   np.ascontiguousarray(speed_mps, dtype=np.float64), top, pos, top_bare,
                   traction is not None, CRAWL_MPS, power.params, energy, e_piece, time,
                   t_piece)  # fmt: skip
    return energy, e_piece, time, t_piece


@numba.njit(cache=True)
def _cruise_of(edges, ptr, offset, length, grade, edge_grade, speed, top, top_pos, top_bare,
               on, crawl, pw, energy, e_piece, time, t_piece):  # fmt: skip
    """:func:`_cruise_pieces` of ``edges`` (each piece to the next piece's start, the last to
    the edge's end; the edge's sums in piece order), into the output arrays. ``top``: the
    top speed on each piece of ``edges[i]`` from ``top_pos[i]`` on."""
    for i in range(edges.size):
        e = edges[i]
        v0 = speed[e]
        lo, hi = ptr[e], ptr[e + 1]
        if hi == lo:  # no grade profile (none in built regions): the net grade
            vb = max(min(v0, top_bare[e]), min(crawl, v0)) if on else v0
            time[e] = length[e] / vb
            energy[e] = time[e] * power_one_w(vb, 0.0, edge_grade[e], pw)
            continue
        en, ti = 0.0, 0.0
        for p in range(lo, hi):
            end = length[e] if p == hi - 1 else offset[p + 1]
            piece_len = max(end - offset[p], 0.0)
            v = max(min(v0, top[top_pos[i] + p - lo]), min(crawl, v0)) if on else v0
            t = piece_len / v
            t_piece[p] = t
            e_piece[p] = t * power_one_w(v, 0.0, grade[p], pw)
            en += e_piece[p]
            ti += t
        energy[e], time[e] = en, ti


def _cruise_beyond(region: RegionGraph, piece_vals, edge_vals, e: np.ndarray, x: np.ndarray):
    """Cruise figures from ``x`` to the end of each edge ``e``, over its grade pieces: for
    each pair of per-piece and per-edge arrays (energy J, time s), one array over ``e``."""
    ptr = region.gp_ptr
    L = np.asarray(region.edge_length_m[e], dtype=np.float64)
    frac_bare = np.divide(L - x, L, out=np.zeros(e.size), where=L > 0)
    outs = [frac_bare * ev[e] for ev in edge_vals]  # edges without pieces
    for m in np.flatnonzero(ptr[e + 1] > ptr[e]):  # a route has two ends: a loop is fine
        lo, hi = ptr[e[m]], ptr[e[m] + 1]
        start = np.asarray(region.gp_offset_m[lo:hi], dtype=np.float64)
        # This edge's piece lengths, as _cruise_of gives them (the last to its end):
        # per query, only the few end edges' pieces, not the region's.
        length = np.maximum(np.append(start[1:], L[m]) - start, 0.0)
        frac = np.divide(np.clip(start + length - x[m], 0.0, length), length,
                         out=np.zeros(hi - lo), where=length > 0)  # fmt: skip
        for out, pv in zip(outs, piece_vals, strict=True):
            out[m] = float(np.einsum("i,i->", frac, pv[lo:hi]))
    return outs


def _turn_weights(r, v, turns, stops, dwell, grades, cont, power, driver, accessory_w, traction):
    """Energy (J) and time (s) of the region's ``turns`` at cruise speeds ``v``.

    A braking depends only on its edge and the speed it ends at, a launch on its edge
    and the speed it starts from: each distinct one is integrated once."""
    frm = r.turn_from_edge[turns]
    to = r.turn_to_edge[turns]
    stop_turn = stops[frm]
    node_v = np.where(stop_turn, 0.0, np.minimum(v[frm], v[to]))
    out = []
    for edge, braking in ((frm, True), (to, False)):
        first, inverse = _distinct_pairs(edge, node_v)
        e_u, vl = edge[first], node_v[first]
        en, ti = _transition_costs(vl, v[e_u], e_u, grades, power, driver, braking=braking,
                                   v_cruise=v[e_u], cont=cont, traction=traction)  # fmt: skip
        if not braking:  # a launch into a run too short for it and the run's braking
            _short_entry_runs(r, e_u, vl, v, stops, en, ti, grades, cont, power, driver,
                              traction)  # fmt: skip
        out.append((en[inverse], ti[inverse]))
    (e_brake, t_brake), (e_launch, t_launch) = out
    turn_dwell = np.where(stop_turn, dwell[frm], 0.0)
    return e_brake + e_launch + turn_dwell * accessory_w, t_brake + t_launch + turn_dwell


def _short_entry_runs(r, edge, v_lo, v, stops, energy, time, grades, cont, power, driver,
                      traction):  # fmt: skip
    """Correct, in place, the launches ``v_lo → v[edge]`` (``energy`` J, ``time`` s, one per
    launch) whose run ahead is too short for them and its braking.

    An edge's cruise speed is the plateau of its likely run (:func:`likely_run_speeds`).
    Entered otherwise (from a slower limit, or from a stop, not along its likely previous
    edge), the run the synthesis drives starts at the edge and may be too short for the
    launch to ``v`` and the braking to the run's exit speed: it then holds the lower
    plateau ``p`` that fits (the planner's rule), and never reaches ``v``. Charging the
    launch to ``v`` and the braking from ``v`` (the exit turn's weight) overlaps the two
    on the same road; where that happens the launch is charged instead as what the run
    costs over cruising it at ``v``, less the braking from ``v`` charged at its exit:
    launch ``v_lo → p`` plus braking ``p → v_out`` minus braking ``v → v_out``, the
    run's end and exit read along the likely continuations. Elsewhere nothing changes.
    """
    lim = np.asarray(r.edge_speed_kph, dtype=np.float64)
    L = np.asarray(r.edge_length_m, dtype=np.float64)
    ve = v[edge]
    # Only a launch and a braking to rest longer than the edge itself can miss.
    need = transition_pieces(v_lo, ve, driver)[4] + transition_pieces(0.0 * ve, ve, driver)[4]
    idx = np.flatnonzero((v_lo < ve) & (need > L[edge]))
    if not idx.size:
        return
    # The run ahead along the likely continuations (same limit, no stop, same cruise),
    # followed until it is long enough or ends.
    run_m = L[edge[idx]].copy()
    tail = edge[idx].copy()
    uniform = np.ones(idx.size, dtype=bool)
    nxt = cont.next_edge
    for _ in range(MAX_SPILL_HOPS):
        n_e = nxt[tail]
        go = (n_e >= 0) & ~stops[tail] & (run_m < need[idx])
        go &= lim[np.maximum(n_e, 0)] == lim[tail]
        if not go.any():
            break
        uniform[go] &= v[n_e[go]] == ve[idx[go]]
        tail[go] = n_e[go]
        run_m[go] += L[n_e[go]]
    after = nxt[tail]
    v_out = np.where(stops[tail] | (after < 0), 0.0, np.minimum(v[np.maximum(after, 0)], v[tail]))
    p = _plateaus_mps(v_lo[idx], v_out, run_m, ve[idx], driver)
    # Left slower than v_out, the run hands its deficit to the next one, which the weights
    # do not see: those launches are left as they are.
    miss = uniform & (p < ve[idx] - 1e-9) & (p >= v_out)
    if not miss.any():
        return
    i, p, v_out, run_m = idx[miss], p[miss], v_out[miss], run_m[miss]
    p = np.maximum(p, v_lo[i])  # entered faster than it fits: no launch (a longer braking)
    e_u, vc = edge[i], ve[i]
    kw = {"cont": cont, "traction": traction, "v_cruise": vc}
    e_l, t_l = _transition_costs(v_lo[i], p, e_u, grades, power, driver, braking=False, **kw)
    at = run_m[:, None]
    e_p, t_p = _transition_costs(v_out, p, e_u, grades, power, driver, braking=True, at_m=at,
                                 **kw)  # fmt: skip
    e_v, t_v = _transition_costs(v_out, vc, e_u, grades, power, driver, braking=True, at_m=at,
                                 **kw)  # fmt: skip
    energy[i] = e_l + e_p[:, 0] - e_v[:, 0]
    time[i] = t_l + t_p[:, 0] - t_v[:, 0]


def _launch_reads(cont: Continuations, stops: np.ndarray, changed: np.ndarray) -> np.ndarray:
    """Per edge: does a launch onto it read a ``changed`` edge (the edge itself included)?

    :func:`_short_entry_runs` follows a launch's run ahead along ``cont.next_edge``, through
    edges that do not stop, for up to ``MAX_SPILL_HOPS`` edges, and reads the speed of the
    one after: a launch must be integrated again when any of those changed. (A superset:
    the run's limits and lengths, which end the walk sooner, are not looked at.)"""
    return _reaching(np.asarray(cont.next_edge, dtype=np.int64), stops, changed,
                     MAX_SPILL_HOPS + 1)  # fmt: skip


@numba.njit(cache=True)
def _reaching(nxt, stops, changed, hops):
    """Edges from which at most ``hops`` steps along ``nxt``, each from an edge that does not
    stop, reach a ``changed`` edge: a breadth-first search backwards from the changed ones
    over the inverse of ``nxt`` (a counting sort)."""
    n = nxt.size
    start = np.zeros(n + 1, dtype=np.int64)
    for e in range(n):
        if nxt[e] >= 0:
            start[nxt[e] + 1] += 1
    for e in range(n):
        start[e + 1] += start[e]
    fill = start[:-1].copy()
    back = np.empty(start[n], dtype=np.int64)
    for e in range(n):
        if nxt[e] >= 0:
            back[fill[nxt[e]]] = e
            fill[nxt[e]] += 1
    mark = changed.copy()
    queue = np.flatnonzero(changed)
    for _ in range(hops):
        if queue.size == 0:
            break
        grown = np.empty(n, dtype=np.int64)
        k = 0
        for x in queue:
            for j in range(start[x], start[x + 1]):
                p = back[j]
                if not mark[p] and not stops[p]:
                    mark[p] = True
                    grown[k] = p
                    k += 1
        queue = grown[:k].copy()
    return mark


def _distinct_pairs(edge: np.ndarray, speed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the distinct (edge, speed) pairs (the first of each, in the order of
    their edges) and, per pair, the index of its own: a counting sort on the edge ids,
    then the few speeds of each edge compared in turn."""
    edge = np.ascontiguousarray(edge, dtype=np.int64)
    if edge.size == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    return _distinct(edge, np.ascontiguousarray(speed, dtype=np.float64), int(edge.max()) + 1)


@numba.njit(cache=True)
def _distinct(edge, speed, n_edges):
    m = edge.size
    start = np.zeros(n_edges + 1, dtype=np.int64)
    for i in range(m):
        start[edge[i] + 1] += 1
    for e in range(n_edges):
        start[e + 1] += start[e]
    fill = start[:-1].copy()
    order = np.empty(m, dtype=np.int64)
    for i in range(m):  # stable: each edge's turns in index order
        order[fill[edge[i]]] = i
        fill[edge[i]] += 1
    first = np.empty(m, dtype=np.int64)
    inverse = np.empty(m, dtype=np.int64)
    k = 0
    for e in range(n_edges):
        g0 = k
        for j in range(start[e], start[e + 1]):
            i = order[j]
            found = -1
            for q in range(g0, k):
                if speed[first[q]] == speed[i]:
                    found = q
                    break
            if found < 0:
                first[k] = i
                found = k
                k += 1
            inverse[i] = found
    return first[:k].copy(), inverse


@dataclass(frozen=True)
class _Case:
    """One signal case's weights and what they were computed from (for the other case)."""

    weights: Weights
    stops: np.ndarray
    dwell: np.ndarray


def _case_weights(
    region: RegionGraph,
    turn_ids: np.ndarray,
    driver: DriverModel,
    power: PredictivePower,
    accessory_w: float,
    *,
    red: bool,
    traction: TractionLimits | None,
    cont: Continuations | None = None,
    other: _Case | None = None,
    potential_j: np.ndarray | None = None,
) -> _Case:
    """Weights for one signal case (all red or all green). With ``other`` (the other case,
    same driver and vehicle), a turn whose two edges have the same speeds and stop as
    there is taken from it instead of integrated again (most turns: a case changes
    only the speeds near its signals)."""
    r = region
    stops_tab, dwell_tab = dwell_table(red)  # the same rule as path_plan's
    stops = stops_tab[r.edge_end_stop]
    dwell = dwell_tab[r.edge_end_stop]
    # A U-turn (allowed at dead ends only) is a stop: every edge into a dead end stops.
    stops[r.turn_from_edge[turn_ids][r.turn_uturn[turn_ids]]] = True

    chains = find_chains(r, turn_ids, stops)
    cont = continuations(r, turn_ids) if cont is None else cont
    grades = _GradeLookup(r)
    # Run speeds, checked for negative cycles; an edge on one falls back to its
    # sustainable speed (module docstring), until none is left.
    v_safe = sustainable_speeds(r, turn_ids, stops, driver, chains)
    v_run = np.maximum(likely_run_speeds(r, stops, cont, driver), v_safe)
    graph = TurnGraph(r.turn_from_edge[turn_ids], r.turn_to_edge[turn_ids], n_vertices=r.n_edges)
    v = v_run.copy()
    frm, to = r.turn_from_edge, r.turn_to_edge

    def turn_weights(turns):
        return _turn_weights(r, v, turns, stops, dwell, grades, cont, power, driver,
                             accessory_w, traction)  # fmt: skip

    if other is None:
        turn_e, turn_t = turn_weights(np.arange(frm.size))
    else:
        ow = other.weights
        # A turn is taken as is where its edges and every edge its launch reads ahead
        # (_short_entry_runs) have the same speed and stop as there.
        differs = (v != ow.cruise_speed_mps) | (stops != other.stops)
        same = (~differs[frm] & (dwell[frm] == other.dwell[frm])
                & ~_launch_reads(cont, stops, differs)[to])  # fmt: skip
        turn_e, turn_t = ow.turn_energy_j.copy(), ow.turn_time_s.copy()
        redo = np.flatnonzero(~same)
        turn_e[redo], turn_t[redo] = turn_weights(redo)
    if other is None:
        cruise = _cruise_pieces(r, v, power, traction)
    else:  # the other case's cruise, but on the edges whose speed differs
        ow = other.weights
        prev = (ow.edge_energy_j, ow.piece_cruise_j, ow.edge_time_s, ow.piece_cruise_s)
        changed = np.flatnonzero(v != ow.cruise_speed_mps)
        cruise = _cruise_pieces(r, v, power, traction, update=(prev, changed))
    arc_frm, arc_to = r.turn_from_edge[turn_ids], r.turn_to_edge[turn_ids]
    for _ in range(REPAIR_ROUNDS):
        edge_energy = cruise[0]
        arc_e = turn_e[turn_ids] + edge_energy[arc_to]
        # On the reduced costs of a potential where there is one: a cycle weighs the same
        # under both, and with far fewer negative arcs Bellman-Ford converges, or finds
        # its cycles, in a few rounds (on the plain weights, seconds per round at 10^6
        # edges: docs/cost_model.md).
        if potential_j is not None:
            arc_e = arc_e + potential_j[arc_frm] - potential_j[arc_to]
        cycles = negative_cycles(graph, arc_e)
        if not cycles:
            break
        on_cycle = np.zeros(r.n_edges, dtype=bool)
        on_cycle[np.concatenate(cycles)] = True
        if np.array_equal(v[on_cycle], v_safe[on_cycle]):
            v = None  # lowering these edges changes nothing: the fallback below, at once
            break
        v = np.where(on_cycle, v_safe, v)
        # Only the brakings out of a lowered edge change, the launches that read one, and
        # the lowered edges' cruise.
        redo = np.flatnonzero(on_cycle[frm] | _launch_reads(cont, stops, on_cycle)[to])
        turn_e[redo], turn_t[redo] = turn_weights(redo)
        cruise = _cruise_pieces(r, v, power, traction, update=(cruise, np.flatnonzero(on_cycle)))
    else:
        v = None
    if v is None:  # not seen: the all-sustainable weights have no negative cycle (module doc)
        v = v_safe
        cruise = _cruise_pieces(r, v, power, traction)
        turn_e, turn_t = turn_weights(np.arange(frm.size))
    edge_energy, piece_energy, edge_time, piece_time = cruise

    def ends(edges: np.ndarray, start: bool) -> tuple[np.ndarray, np.ndarray]:
        # The route's ends lie inside edges: the launch from rest starting, or the
        # braking to rest ending, at ENDPOINT_OFFSETS offsets of each edge (a launch that
        # runs past the edge's end reads its forced chain's grades, as any other).
        at = np.linspace(0.0, 1.0, ENDPOINT_OFFSETS)[None, :] * r.edge_length_m[edges][:, None]
        ve = v[edges]
        return _transition_costs(np.zeros(edges.size), ve, edges, grades, power, driver,
                                 braking=not start, v_cruise=ve, at_m=at, cont=cont,
                                 traction=traction)  # fmt: skip

    w = Weights(v, edge_energy, edge_time, turn_e, turn_t, piece_energy, piece_time,
                EndpointTables(ends))  # fmt: skip
    return _Case(w, stops, dwell)


def compute_weights(
    region: RegionGraph,
    driver: DriverModel,
    power: PredictivePower,
    accessory_w: float,
    *,
    turn_ids: np.ndarray | None = None,
    signals: str = "red",
    p_red: float = 0.5,
    traction: TractionLimits | None = None,
    potential_j: np.ndarray | None = None,
) -> Weights:
    """Cruise, transition, start and end weights of ``region`` (module docstring).

    Parameters
    ----------
    power
        The vehicle's battery power including the accessory load, W
        (:class:`~app.energy.predictive.PredictivePower`: a numpy function of speed,
        acceleration and grade, and its compiled twin for the transitions' samples).
    accessory_w
        The accessory load alone, W: what standing at a stop costs per second.
    turn_ids
        The turns the router allows (default: all).
    signals
        ``"red"`` (every signal stops, 25 s), ``"green"`` (none does) or
        ``"expected"`` (each stops with probability ``p_red``: the expected energy
        and time, i.e. the ``p_red`` blend of the two cases).
    traction
        The vehicle's limits: launches it cannot follow are driven at its limit and
        cruises it cannot hold at its sustainable speed, as the synthesis drives them.
    potential_j
        Optional, per edge (J): a potential at each edge's end, e.g. the height energy
        ``m·g·h``, under which most arcs are non-negative. It only speeds up the check
        for negative cycles (their weight does not depend on it); the weights are the
        same with or without.
    """
    if signals not in SIGNAL_MODES:
        msg = f"signals must be one of {', '.join(SIGNAL_MODES)}, got {signals!r}"
        raise ValueError(msg)
    if turn_ids is None:
        turn_ids = np.arange(len(region.turn_from_edge))
    args = (region, turn_ids, driver, power, accessory_w)
    kw = {"traction": traction, "potential_j": potential_j}
    if signals != "expected":
        return _case_weights(*args, red=signals == "red", **kw).weights
    cont = continuations(region, turn_ids)
    red = _case_weights(*args, red=True, cont=cont, **kw)
    green = _case_weights(*args, red=False, cont=cont, other=red, **kw)
    return Weights.blend(red.weights, green.weights, p_red)
