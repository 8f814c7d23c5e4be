"""Many-to-many tables on the customized hierarchy: every source to every target at once.

One upward search per source and one per target over their elimination-tree ancestors
(:mod:`app.routing.hierarchy`), met over the common vertices by the bucket method: each
target's backward labels are filed under their vertex, and each source's forward search
reads the buckets of the vertices it reaches. A table of ``n_s × n_t`` cells costs
``n_s + n_t`` upward searches, never ``n_s · n_t`` path queries. Each cell is the exact
least-cost path :func:`app.routing.hierarchy.shortest_path` finds between the same
endpoints (the same labels, ties broken the same way), with the duration (s) and length
(m) of that path carried along the labels: every supergraph arc knows the time and length
of the path its energy weight stands for (:func:`arc_sums`, once per weight set).

Two levels:

* :func:`many_to_many`: arrays in, arrays out (:class:`Ends` per side, a
  :class:`Table` back; :func:`table_path` unpacks a cell's path, :func:`table_paths`
  many cells' at once). A charging plan's
  (stations + 2)² legs are one such call instead of one query per leg.
* :func:`snapped_table`: the router's snapped points in (their start and end edges and
  the additive end costs, :meth:`~app.routing.router.RegionRouter.endpoint_costs`), the
  energy (J), duration (s) and distance (m) matrices out, with the same rules as
  :meth:`~app.routing.router.RegionRouter.route`: a route uses at least one turn, or
  drives one edge from the origin onward to the destination; a point to itself is 0.
  :func:`resynthesize` re-synthesizes its cells end to end as ``/route`` prices a route,
  all at once from the pieces their sections share (:mod:`app.routing.pieces`).

Usage::

    bundle = rr.weights(vehicle, options)
    t = snapped_table(rr, bundle, origins, destinations)   # t.energy_j[i, j], ...
    t = resynthesize(rr, t, vehicle, options, bundle=bundle)  # the routes' own figures

docs/table.md says why it is exact and what it measures.
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

import app.synthesis.capping  # noqa: F401 (chooses numba's cache folder: numba reads it on import)

# isort: split
import numba
from numba import types
from numba.typed import Dict

from app.parallel import run_all
from app.routing import hierarchy as hier
from app.routing.evaluation import _traction, signal_cases
from app.routing.pieces import FlatPaths, path_figures
from app.routing.router import J_PER_KWH, RegionRouter, WeightBundle
from app.routing.search import Path, TurnGraph, _endpoint_costs
from app.routing.snap import Snap, same_point

__all__ = [
    "Ends",
    "SnappedTable",
    "Table",
    "arc_sums",
    "many_to_many",
    "resynthesize",
    "snapped_table",
    "table_path",
    "table_paths",
]


@dataclass(frozen=True)
class Ends:
    """One side of a table: point ``k`` is the vertices ``vertices[ptr[k]:ptr[k + 1]]``
    with their endpoint costs (as ``source_costs`` / ``target_costs`` of
    :func:`~app.routing.hierarchy.shortest_path`, in the weight set's unit), times (s) and
    lengths (m). A point with no vertex reaches nothing."""

    ptr: np.ndarray
    vertices: np.ndarray
    cost: np.ndarray
    time_s: np.ndarray
    length_m: np.ndarray

    @property
    def n(self) -> int:
        return int(self.ptr.size - 1)

    @classmethod
    def of(cls, points, n_vertices: int) -> Ends:
        """From ``(vertices, costs, times_s, lengths_m)`` per point (a vertex given twice
        keeps its cheaper cost, as the path queries do)."""
        ptr, parts = [0], []
        for k, (v, c, t, ln) in enumerate(points):
            v, c = np.asarray(v, dtype=np.int64), np.asarray(c, dtype=np.float64)
            t, ln = np.asarray(t, dtype=np.float64), np.asarray(ln, dtype=np.float64)
            if not (c.shape == t.shape == ln.shape == v.shape):
                msg = f"point {k}: {v.size} vertices but {c.size}, {t.size}, {ln.size} costs"
                raise ValueError(msg)
            if v.size:
                _endpoint_costs(v, c, name=f"point {k}", n_vertices=n_vertices)  # checks
                order = np.lexsort((c, v))  # the choice _endpoint_costs makes: the cheaper
                first = np.ones(v.size, dtype=bool)
                first[1:] = v[order][1:] != v[order][:-1]
                keep = order[first]
                parts.append((v[keep], c[keep], t[keep], ln[keep]))
            ptr.append(ptr[-1] + (int(keep.size) if v.size else 0))
        cols = [np.concatenate([p[i] for p in parts]) if parts else np.zeros(0) for i in range(4)]
        return cls(np.asarray(ptr, dtype=np.int64), cols[0].astype(np.int64), *cols[1:])


@dataclass(frozen=True)
class Table:
    """Least-cost paths from every source point to every target point.

    Attributes
    ----------
    cost : numpy.ndarray of float64, shape (n_sources, n_targets)
        Endpoint costs plus arc weights, in the weight set's unit (``inf``: unreachable).
    time_s, length_m : numpy.ndarray of float64, same shape
        Duration (s) and length (m) of that path, endpoint parts included (``nan``:
        unreachable).
    meet : numpy.ndarray of int64, same shape
        Rank where the cell's two searches met (-1: unreachable).
    source_space, target_space : numpy.ndarray of int64
        Vertices each upward search scanned.
    hierarchy : CustomizedHierarchy
        The weight set searched.
    """

    cost: np.ndarray
    time_s: np.ndarray
    length_m: np.ndarray
    meet: np.ndarray
    source_space: np.ndarray
    target_space: np.ndarray
    hierarchy: hier.CustomizedHierarchy
    _labels: tuple  # each search's finite labels (rank, arc that set it), for table_path
    _ends: tuple[Ends, Ends]


_ARC_SUMS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def arc_sums(m: hier.CustomizedHierarchy, time_s, length_m) -> tuple[np.ndarray, ...]:
    """Time and length of the path each supergraph arc's weight stands for, both ways.

    The customization's triangle pass again, in the same order and with the same strict
    comparisons, carrying two more sums: each arc's least weight comes from the same
    input arc or triangle as in :meth:`~app.routing.hierarchy.Hierarchy.customize` (its
    weights are checked equal). Kept per customized hierarchy (float32: 16 bytes per
    supergraph arc), computed on first use.

    Parameters
    ----------
    m : CustomizedHierarchy
    time_s, length_m : array_like of float, shape (n_arcs,)
        Each turn-graph arc's time (s) and length (m), in the caller's arc order.

    Returns
    -------
    (up_time_s, up_length_m, down_time_s, down_length_m) : numpy.ndarray of float32
    """
    cached = _ARC_SUMS.get(m)
    if cached is not None and cached[0] is time_s and cached[1] is length_m:
        return cached[2]
    h, g = m.hierarchy, m.hierarchy.graph
    t_csr = np.ascontiguousarray(np.asarray(time_s, dtype=np.float64)[g._order])
    l_csr = np.ascontiguousarray(np.asarray(length_m, dtype=np.float64)[g._order])
    w = np.asarray(m.weighting._reduced_csr, dtype=np.float64)
    up, down, *sums = _customize_sums(h.up_ptr, h.up_head, h._arc_cch, h._arc_up, w, t_csr, l_csr)
    if not (np.array_equal(up, m.up) and np.array_equal(down, m.down)):  # a kernel drifted
        msg = "the table's customization differs from the hierarchy's: its sums would be wrong"
        raise RuntimeError(msg)
    out = tuple(s.astype(np.float32) for s in sums)
    _ARC_SUMS[m] = (time_s, length_m, out)
    return out


def many_to_many(
    m: hier.CustomizedHierarchy,
    sources: Ends,
    targets: Ends,
    *,
    time_s,
    length_m,
) -> Table:
    """Every source point's least-cost path to every target point, at least one turn long.

    The rule of :func:`~app.routing.hierarchy.shortest_path` with
    ``allow_single_vertex=False``: a vertex that is both a source and a target is not a
    path by itself (:func:`snapped_table` adds those one-edge routes).

    Parameters
    ----------
    m : CustomizedHierarchy
        The weight set searched (e.g. the router's energy hierarchy, kWh).
    sources, targets : Ends
        Endpoints with their costs in ``m``'s unit.
    time_s, length_m : array_like of float, shape (n_arcs,)
        Each arc's time (s) and length (m), carried along (:func:`arc_sums`).

    Returns
    -------
    Table
    """
    h, g = m.hierarchy, m.hierarchy.graph
    sums = arc_sums(m, time_s, length_m)
    t_csr = np.ascontiguousarray(np.asarray(time_s, dtype=np.float64)[g._order])
    l_csr = np.ascontiguousarray(np.asarray(length_m, dtype=np.float64)[g._order])
    wt = m.weighting
    out = _table(h.up_ptr, h.up_head, h.parent, h.rank, m.up, m.down, *sums, g._src,
                 g._in_indptr, g._in_pos, wt._reduced_csr, wt.potential, t_csr, l_csr,
                 sources.ptr, sources.vertices, sources.cost, sources.time_s, sources.length_m,
                 targets.ptr, targets.vertices, targets.cost, targets.time_s, targets.length_m,
                 g.n_vertices)  # fmt: skip
    cost, time_out, length_out, meet, s_space, t_space, *labels = out
    return Table(cost, time_out, length_out, meet, s_space, t_space, m, tuple(labels),
                 (sources, targets))  # fmt: skip


def table_path(table: Table, i: int, j: int) -> Path | None:
    """Cell ``(i, j)``'s path (the one :func:`~app.routing.hierarchy.shortest_path` finds
    between those endpoints), unpacked from the table's labels; None if unreachable."""
    meet = int(table.meet[i, j])
    if meet < 0:
        return None
    m = table.hierarchy
    h, g = m.hierarchy, m.hierarchy.graph
    f_ptr, f_rank, f_pred, b_ptr, b_rank, b_pred, b_end = table._labels
    pred_f, pred_b, end_pos = _unpack_scratch(g.n_vertices)
    sf, sb = slice(f_ptr[i], f_ptr[i + 1]), slice(b_ptr[j], b_ptr[j + 1])
    pred_f[f_rank[sf]] = f_pred[sf]
    pred_b[b_rank[sb]] = b_pred[sb]
    end_pos[b_rank[sb]] = b_end[sb]
    src, tgt = table._ends
    s, t = slice(src.ptr[i], src.ptr[i + 1]), slice(tgt.ptr[j], tgt.ptr[j + 1])
    try:
        verts, pos, cost = hier._route_at(h.up_ptr, h.up_head, h.tail, h.order,
                                          m._unpack_args, g._src, g._dst, m._w_csr, pred_f,
                                          pred_b, end_pos, src.vertices[s], src.cost[s],
                                          tgt.vertices[t], tgt.cost[t], meet)  # fmt: skip
    finally:  # back to all -1 where this cell wrote, for the next one
        pred_f[f_rank[sf]] = -1
        pred_b[b_rank[sb]] = -1
        end_pos[b_rank[sb]] = -1
    return Path(vertices=verts, arcs=g._order[pos], cost=float(cost))


def table_paths(table: Table, cells_i: np.ndarray, cells_j: np.ndarray) -> tuple[np.ndarray, ...]:
    """The paths of many cells at once, as :func:`table_path` finds each: their vertices
    one after another (``vertices[ptr[c]:ptr[c + 1]]`` for cell ``(cells_i[c], cells_j[c])``,
    empty if unreachable).

    One compiled pass: each supergraph arc a table's paths climb or descend is unpacked
    once and copied into every path that uses it (a 100 × 100 table's 10^4 paths share
    the arcs of 100 searches each way; unpacked per cell they took 6 s on the big region).
    """
    m = table.hierarchy
    h, g = m.hierarchy, m.hierarchy.graph
    pred_f, pred_b, end_pos = _unpack_scratch(g.n_vertices)
    return _cells_paths(h.up_ptr, h.up_head, h.tail, h.order, m._unpack_args, g._src, g._dst,
                        pred_f, pred_b, end_pos, *table._labels, table.meet,
                        np.asarray(cells_i, dtype=np.int64),
                        np.asarray(cells_j, dtype=np.int64))  # fmt: skip


_SCRATCH = threading.local()


def _unpack_scratch(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """This thread's three label arrays of ``n`` vertices, all -1: allocated once, not
    per cell (at 10^6 vertices filling them was most of an unpacking's time)."""
    arrays = getattr(_SCRATCH, "arrays", None)
    if arrays is None or arrays[0].size != n:
        arrays = tuple(np.full(n, -1, dtype=np.int64) for _ in range(3))
        _SCRATCH.arrays = arrays
    return arrays


# --------------------------------------------------------------------------- snapped points


@dataclass(frozen=True)
class SnappedTable:
    """A table between snapped points, in the router's units.

    ``energy_j``, ``time_s``, ``length_m``: (n_origins, n_destinations) matrices of the
    least-energy route's additive energy (J), duration (s) and distance (m), ``nan``
    where no route joins the two points, 0 from a point to itself. ``edges``,
    ``start_offset_m``, ``end_offset_m`` give each cell's path where it was asked for
    (:func:`resynthesize`). ``resynthesized``: whether the figures are end-to-end ones.
    """

    energy_j: np.ndarray
    time_s: np.ndarray
    length_m: np.ndarray
    table: Table
    direct: dict[tuple[int, int], tuple[int, float, float]]
    """Cells whose route is one edge driven onward: (edge, start offset m, end offset m)."""
    origins: tuple[Snap, ...]
    destinations: tuple[Snap, ...]
    resynthesized: bool = False
    ranked: bool = False
    """Re-synthesized with the bundle: each cell is its ranked candidates' first."""
    paths: FlatPaths | None = None
    """Re-synthesized: the cells' paths (each cell's ranked one), path ``k`` that of cell
    ``path_cells[k]`` (i, j)."""
    path_cells: np.ndarray | None = None


def _side(rr: RegionRouter, bundle: WeightBundle, snaps, *, start: bool):
    """Each point's start (or end) edges with their additive energy (kWh), time and
    length from (to) the point, and the offsets."""
    L = rr.region.edge_length_m
    points, offsets = [], []
    for s in snaps:
        edges = s.start_edges if start else s.end_edges
        offs = np.asarray(s.start_offsets_m if start else s.end_offsets_m, dtype=np.float64)
        e = np.asarray(edges, dtype=np.int64)
        if e.size:
            energy_j, time_s = rr.endpoint_costs(bundle.weights, e, offs, start=start)
        else:
            energy_j = time_s = np.zeros(0)
        length_m = L[e] - offs if start else offs - L[e]
        points.append((e, energy_j / J_PER_KWH, time_s, length_m))
        offsets.append(dict(zip(e.tolist(), offs.tolist(), strict=True)))
    return points, offsets


def snapped_table(
    rr: RegionRouter,
    bundle: WeightBundle,
    origins: Sequence[Snap],
    destinations: Sequence[Snap],
) -> SnappedTable:
    """The additive least-energy table between snapped points (module docstring's rules).

    Parameters
    ----------
    rr : RegionRouter
    bundle : WeightBundle
        ``rr.weights(vehicle, options)``: the setting's weight sets.
    origins, destinations : sequence of Snap
        From ``rr.snap``.

    Returns
    -------
    SnappedTable
    """
    n = rr.graph.n_vertices
    dests = [rr._with_copies(d) for d in destinations]  # arrivals on restricted copies too
    src_pts, src_off = _side(rr, bundle, origins, start=True)
    dst_pts, dst_off = _side(rr, bundle, dests, start=False)
    arc_t = bundle.time.weights  # turn time + entered edge's time (the router's time weights)
    arc_l = bundle.length.weights  # the entered edge's length
    table = many_to_many(bundle.energy_h, Ends.of(src_pts, n), Ends.of(dst_pts, n),
                         time_s=arc_t, length_m=arc_l)  # fmt: skip
    energy = table.cost * J_PER_KWH
    time_s, length_m = table.time_s.copy(), table.length_m.copy()
    direct: dict[tuple[int, int], tuple[int, float, float]] = {}
    for i, (o, so) in enumerate(zip(origins, src_off, strict=True)):
        for j, (d, do) in enumerate(zip(destinations, dst_off, strict=True)):
            if same_point(o, d):
                energy[i, j] = time_s[i, j] = length_m[i, j] = 0.0
                continue
            for e in so.keys() & do.keys():  # one edge driven onward, as the router adds
                if do[e] < so[e]:
                    continue
                a = src_pts[i][0].tolist().index(e)
                b = dst_pts[j][0].tolist().index(e)
                c = (src_pts[i][1][a] + dst_pts[j][1][b]) * J_PER_KWH
                if not c >= energy[i, j]:  # cheaper, or the search found nothing
                    energy[i, j] = c
                    time_s[i, j] = src_pts[i][2][a] + dst_pts[j][2][b]
                    length_m[i, j] = do[e] - so[e]
                    direct[(i, j)] = (e, so[e], do[e])
    energy[~np.isfinite(energy)] = np.nan
    return SnappedTable(energy, time_s, length_m, table, direct, tuple(origins), tuple(dests))


def resynthesize(
    rr: RegionRouter,
    st: SnappedTable,
    vehicle,
    options,
    *,
    bundle: WeightBundle | None = None,
) -> SnappedTable:
    """The table's cells re-synthesized end to end and priced as ``/route`` prices a route
    (predictive energy, TTT, length), all the cells' paths at once from the pieces their
    sections share (:func:`~app.routing.pieces.path_figures`: the figures of
    :meth:`~app.routing.router.RegionRouter.evaluate_paths` to the sampling of each piece
    on its own grid).

    Without ``bundle``, each cell's path is the additive least-energy one. With it (the
    weight sets the table was searched on), each cell ranks the candidates ``/route``
    with k = 1 ranks: that path, the time optimum, the shortest path (both from tables on
    the bundle's other hierarchies) and the one edge driven onward if there is one, the
    first least by :func:`~app.routing.evaluation.rank_key` kept (a path the vehicle can
    drive first, then by energy). Cells 0 or unreachable stay.
    """
    ci, cj = np.nonzero(np.isfinite(st.energy_j) & (st.length_m > 0.0))
    tables = [st.table]
    if bundle is not None:
        n = rr.graph.n_vertices
        src, _ = _side(rr, bundle, st.origins, start=True)
        dst, _ = _side(rr, bundle, st.destinations, start=False)
        by_time = [(Ends.of([(e, t, t, ln) for e, _, t, ln in pts], n)) for pts in (src, dst)]
        by_length = [Ends.of([(e, 0 * t, t, ln) for e, _, t, ln in pts], n) for pts in (src, dst)]
        sums = {"time_s": bundle.time.weights, "length_m": bundle.length.weights}
        tables += [many_to_many(bundle.time_h, *by_time, **sums),
                   many_to_many(bundle.length_h, *by_length, **sums)]  # fmt: skip
    unpacked = [table_paths(tab, ci, cj) for tab in tables]
    origin_off = [dict(zip(o.start_edges, o.start_offsets_m, strict=True)) for o in st.origins]
    dest_off = [dict(zip(d.end_edges, d.end_offsets_m, strict=True)) for d in st.destinations]
    parts, owner, start, end = [], [], [], []
    for c, (i, j) in enumerate(zip(ci.tolist(), cj.tolist(), strict=True)):
        if bundle is None and (i, j) in st.direct:  # one edge driven onward: the table's
            found = [np.array([st.direct[(i, j)][0]], dtype=np.int64)]
        else:
            found = [f[p[c] : p[c + 1]] for f, p in unpacked if p[c + 1] > p[c]]
        if bundle is not None:
            shared = origin_off[i].keys() & dest_off[j].keys()
            found += [np.array([e], dtype=np.int64) for e in sorted(shared)
                      if dest_off[j][e] >= origin_off[i][e]]  # fmt: skip
        kept: list[np.ndarray] = []
        for f in found:  # each path once, in the router's order
            if not any(f.size == k.size and np.array_equal(f, k) for k in kept):
                kept.append(f)
                owner.append(c)
                start.append(origin_off[i][int(f[0])])
                end.append(dest_off[j][int(f[-1])])
        parts += kept
    sizes = np.array([p.size for p in parts], dtype=np.int64)
    paths = FlatPaths(np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64),
                      np.concatenate(([0], np.cumsum(sizes))), np.array(start, dtype=np.float64),
                      np.array(end, dtype=np.float64))  # fmt: skip
    energy, time_s, length_m = st.energy_j.copy(), st.time_s.copy(), st.length_m.copy()
    if not paths.n:
        return replace(st, resynthesized=True, ranked=bundle is not None, paths=paths,
                       path_cells=np.zeros((0, 2), dtype=np.int64))  # fmt: skip
    e_j, t_s, stalled = _case_figures(rr, paths, vehicle, options)
    owner_a = np.asarray(owner)
    # Per cell, the first of its least (stalled, energy): candidates are in the router's
    # order, and a stable sort keeps it among equals.
    order = np.lexsort((e_j, stalled, owner_a))
    best = order[np.concatenate(([True], owner_a[order][1:] != owner_a[order][:-1]))]
    cell = owner_a[best]
    energy[ci[cell], cj[cell]], time_s[ci[cell], cj[cell]] = e_j[best], t_s[best]
    chosen = paths.take(best)
    length_m[ci[cell], cj[cell]] = chosen.lengths_m(rr.region)
    return replace(st, energy_j=energy, time_s=time_s, length_m=length_m, resynthesized=True,
                   ranked=bundle is not None, paths=chosen,
                   path_cells=np.column_stack((ci[cell], cj[cell])))  # fmt: skip


def _case_figures(rr: RegionRouter, paths: FlatPaths, vehicle, options):
    """Each path's energy (J), TTT (s) and whether it stalls, over its signal cases as
    :meth:`~app.routing.evaluation.RouteEvaluator.evaluate_paths` weighs them."""
    inner = np.ones(paths.edges.size, dtype=bool)
    inner[paths.ptr[1:] - 1] = False
    cond = np.logical_or.reduceat(rr._conditional_end[paths.edges] & inner, paths.ptr[:-1])
    w_red, in_red, in_green = signal_cases(cond, options)
    energy, time_s = np.zeros(paths.n), np.zeros(paths.n)
    traction = _traction(vehicle, options)
    cases = [(True, w_red, np.flatnonzero(in_red)), (False, 1.0 - w_red, np.flatnonzero(in_green))]
    cases = [c for c in cases if c[2].size]

    def case(c):  # the two cases write nothing in common: one thread each
        red, _, keep = c
        return path_figures(rr.region, paths.take(keep), options.driver, vehicle, red=red,
                            dt_s=options.dt_s, traction=traction)  # fmt: skip

    stalled = np.zeros(paths.n, dtype=bool)
    for (_, w, keep), f in zip(cases, run_all(case, cases, pool="table"), strict=True):
        energy[keep] += w[keep] * f.energy_j
        time_s[keep] += w[keep] * f.duration_s
        stalled[keep] |= f.stalled
    return energy, time_s, stalled


# --------------------------------------------------------------------------- kernels


@numba.njit(cache=True, nogil=True)  # other threads run meanwhile
def _customize_sums(ptr, head, arc_cch, arc_up, w, t_in, l_in):
    """:func:`app.routing.hierarchy._customize` with the witness's time and length."""
    m = head.size
    up = np.full(m, np.inf)
    down = np.full(m, np.inf)
    ut = np.full(m, np.nan)
    ul = np.full(m, np.nan)
    dt = np.full(m, np.nan)
    dl = np.full(m, np.nan)
    for i in range(w.size):
        a = arc_cch[i]
        if a < 0:
            continue
        if arc_up[i]:
            if w[i] < up[a]:
                up[a] = w[i]
                ut[a] = t_in[i]
                ul[a] = l_in[i]
        elif w[i] < down[a]:
            down[a] = w[i]
            dt[a] = t_in[i]
            dl[a] = l_in[i]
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
                    ut[q] = dt[i] + ut[j]
                    ul[q] = dl[i] + ul[j]
                c = down[j] + up[i]  # y -> v -> x
                if c < down[q]:
                    down[q] = c
                    dt[q] = dt[j] + ut[i]
                    dl[q] = dl[j] + ul[i]
    return up, down, ut, ul, dt, dl


@numba.njit(cache=True)
def _climb_sums(ptr, head, parent, w, wt, wl, starts, dist, tim, lng, pred, mark, space):
    """:func:`app.routing.hierarchy._climb` carrying time and length with each label."""
    k = 0
    for i in range(starts.size):
        r = starts[i]
        while r != -1 and mark[r] == 0:
            mark[r] = 1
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
                tim[u] = tim[v] + wt[a]
                lng[u] = lng[v] + wl[a]
                pred[u] = a
    return k


@numba.njit(cache=True)
def _cells_paths(ptr, head, tail, order, unp, src_csr, dst_csr, pred_f, pred_b, end_pos,
                 f_ptr, f_rank, f_pred, b_ptr, b_rank, b_pred, b_end, meet, cells_i,
                 cells_j):  # fmt: skip
    """:func:`table_paths`: per cell, the chain of supergraph arcs through its meeting rank
    (as ``hierarchy._unpack`` walks it), each arc's input arcs from a memo filled on its
    first use, the path's vertices from those arcs."""
    n = cells_i.size
    out_ptr = np.zeros(n + 1, dtype=np.int64)
    out = np.empty(1 << 16, dtype=np.int64)
    memo = Dict.empty(key_type=types.int64, value_type=types.int64)
    m_start = np.empty(1 << 12, dtype=np.int64)
    m_len = np.empty(1 << 12, dtype=np.int64)
    m_buf = np.empty(1 << 16, dtype=np.int64)
    n_memo = 0
    m_used = 0
    chain_a = np.empty(256, dtype=np.int64)
    chain_up = np.empty(256, dtype=np.bool_)
    stack_a = np.empty(256, dtype=np.int64)
    stack_up = np.empty(256, dtype=np.bool_)
    arcs = np.empty(1 << 12, dtype=np.int64)
    used = 0
    for c in range(n):
        i, j = cells_i[c], cells_j[c]
        mt = meet[i, j]
        if mt < 0:
            out_ptr[c + 1] = used
            continue
        for p in range(f_ptr[i], f_ptr[i + 1]):
            pred_f[f_rank[p]] = f_pred[p]
        for p in range(b_ptr[j], b_ptr[j + 1]):
            pred_b[b_rank[p]] = b_pred[p]
            end_pos[b_rank[p]] = b_end[p]
        chain_a, chain_up, k, r = hier._chain(pred_f, pred_b, tail, head, mt, chain_a,
                                              chain_up)  # fmt: skip
        n_arcs = 0
        for x in range(k):
            key = 2 * chain_a[x] + (1 if chain_up[x] else 0)
            slot = np.int64(-1)
            if key in memo:
                slot = memo[key]
            else:  # unpack this arc once, into the memo's buffer
                start = m_used
                m_buf, m_used, stack_a, stack_up = hier._expand(
                    ptr, head, tail, unp, chain_a[x], chain_up[x], m_buf, m_used, stack_a, stack_up
                )
                slot = n_memo
                m_start = hier._grow(m_start, n_memo + 1)
                m_len = hier._grow(m_len, n_memo + 1)
                m_start[slot], m_len[slot] = start, m_used - start
                memo[key] = slot
                n_memo += 1
            ln = m_len[slot]
            arcs = hier._grow(arcs, n_arcs + ln + 1)
            arcs[n_arcs : n_arcs + ln] = m_buf[m_start[slot] : m_start[slot] + ln]
            n_arcs += ln
        e = end_pos[r]
        if e >= 0:
            arcs[n_arcs] = e
            n_arcs += 1
        out = hier._grow(out, used + n_arcs + 1)
        out[used] = src_csr[arcs[0]] if n_arcs else order[mt]
        for x in range(n_arcs):
            out[used + 1 + x] = dst_csr[arcs[x]]
        used += n_arcs + 1
        out_ptr[c + 1] = used
        for p in range(f_ptr[i], f_ptr[i + 1]):
            pred_f[f_rank[p]] = -1
        for p in range(b_ptr[j], b_ptr[j + 1]):
            pred_b[b_rank[p]] = -1
            end_pos[b_rank[p]] = -1
    return out[:used].copy(), out_ptr


@numba.njit(cache=True, nogil=True)  # other threads run meanwhile
def _table(ptr, head, parent, rank, up, down, ut, ul, dt, dl, src_csr, in_ptr, in_pos,
           red_csr, pot, t_csr, l_csr, s_ptr, s_v, s_c, s_t, s_l, g_ptr, g_v, g_c, g_t, g_l,
           n):  # fmt: skip
    """Backward searches from every target point into buckets, then a forward search from
    every source point reading them (initial labels as hierarchy._search's)."""
    n_s, n_t = s_ptr.size - 1, g_ptr.size - 1
    dist = np.full(n, np.inf)
    tim = np.zeros(n)
    lng = np.zeros(n)
    pred = np.full(n, -1, dtype=np.int64)
    end_pos = np.full(n, -1, dtype=np.int64)
    mark = np.zeros(n, dtype=np.int8)
    space = np.empty(n, dtype=np.int32)
    # Backward: every target point's labels, (rank, point, dist, time, length, pred, end arc).
    cap = 1024
    b_rank = np.empty(cap, dtype=np.int64)
    b_pt = np.empty(cap, dtype=np.int64)
    b_d = np.empty(cap)
    b_t = np.empty(cap)
    b_l = np.empty(cap)
    b_pred = np.empty(cap, dtype=np.int64)
    b_end = np.empty(cap, dtype=np.int64)
    b_ptr = np.zeros(n_t + 1, dtype=np.int64)
    t_space = np.zeros(n_t, dtype=np.int64)
    k_all = 0
    for j in range(n_t):
        n_in = 0
        for q in range(g_ptr[j], g_ptr[j + 1]):
            n_in += in_ptr[g_v[q] + 1] - in_ptr[g_v[q]]
        e_rank = np.empty(n_in, dtype=np.int64)
        k = 0
        for q in range(g_ptr[j], g_ptr[j + 1]):
            tv = g_v[q]
            for z in range(in_ptr[tv], in_ptr[tv + 1]):
                p = in_pos[z]
                r = rank[src_csr[p]]
                e_rank[k] = r
                k += 1
                c = red_csr[p] + pot[tv] + g_c[q]
                if c < dist[r]:
                    dist[r] = c
                    tim[r] = t_csr[p] + g_t[q]
                    lng[r] = l_csr[p] + g_l[q]
                    end_pos[r] = p
        ks = _climb_sums(ptr, head, parent, down, dt, dl, e_rank, dist, tim, lng, pred, mark,
                         space)  # fmt: skip
        t_space[j] = ks
        b_rank = hier._grow(b_rank, k_all + ks)
        b_pt = hier._grow(b_pt, k_all + ks)
        b_d = hier._grow(b_d, k_all + ks)
        b_t = hier._grow(b_t, k_all + ks)
        b_l = hier._grow(b_l, k_all + ks)
        b_pred = hier._grow(b_pred, k_all + ks)
        b_end = hier._grow(b_end, k_all + ks)
        for t in range(ks):
            v = space[t]
            if dist[v] < np.inf:
                b_rank[k_all] = v
                b_pt[k_all] = j
                b_d[k_all] = dist[v]
                b_t[k_all] = tim[v]
                b_l[k_all] = lng[v]
                b_pred[k_all] = pred[v]
                b_end[k_all] = end_pos[v]
                k_all += 1
            dist[v] = np.inf
            pred[v] = -1
            end_pos[v] = -1
            mark[v] = 0
        b_ptr[j + 1] = k_all
    # Buckets: the backward labels by rank (stable: by target point within a rank).
    order = np.argsort(b_rank[:k_all], kind="mergesort")
    bucket_ptr = np.zeros(n + 1, dtype=np.int64)
    for e in range(k_all):
        bucket_ptr[b_rank[e] + 1] += 1
    for r in range(n):
        bucket_ptr[r + 1] += bucket_ptr[r]
    cost = np.full((n_s, n_t), np.inf)
    time_out = np.full((n_s, n_t), np.nan)
    length_out = np.full((n_s, n_t), np.nan)
    meet = np.full((n_s, n_t), -1, dtype=np.int64)
    s_space = np.zeros(n_s, dtype=np.int64)
    f_ptr = np.zeros(n_s + 1, dtype=np.int64)
    f_rank = np.empty(cap, dtype=np.int64)
    f_pred = np.empty(cap, dtype=np.int64)
    kf = 0
    for i in range(n_s):
        lo, hi = s_ptr[i], s_ptr[i + 1]
        mn = np.inf
        for q in range(lo, hi):
            mn = min(mn, s_c[q] - pot[s_v[q]])
        s_rank = np.empty(hi - lo, dtype=np.int64)
        for q in range(lo, hi):
            r = rank[s_v[q]]
            s_rank[q - lo] = r
            c = s_c[q] - pot[s_v[q]] - mn
            if c < dist[r]:
                dist[r] = c
                tim[r] = s_t[q]
                lng[r] = s_l[q]
        ks = _climb_sums(ptr, head, parent, up, ut, ul, s_rank, dist, tim, lng, pred, mark,
                         space)  # fmt: skip
        s_space[i] = ks
        f_rank = hier._grow(f_rank, kf + ks)
        f_pred = hier._grow(f_pred, kf + ks)
        for t in range(ks):
            v = space[t]
            d = dist[v]
            if d < np.inf:
                f_rank[kf] = v
                f_pred[kf] = pred[v]
                kf += 1
                for e in range(bucket_ptr[v], bucket_ptr[v + 1]):
                    b = order[e]
                    j = b_pt[b]
                    c = d + b_d[b]
                    if c < cost[i, j]:
                        cost[i, j] = c
                        meet[i, j] = v
                        time_out[i, j] = tim[v] + b_t[b]
                        length_out[i, j] = lng[v] + b_l[b]
            dist[v] = np.inf
            pred[v] = -1
            mark[v] = 0
        f_ptr[i + 1] = kf
        for j in range(n_t):
            cost[i, j] += mn  # back to the original weights (hierarchy._search's shift)
    # Each search's labels by rank within its point, for table_path.
    return (cost, time_out, length_out, meet, s_space, t_space, f_ptr, f_rank[:kf].copy(),
            f_pred[:kf].copy(), b_ptr, b_rank[:k_all].copy(), b_pred[:k_all].copy(),
            b_end[:k_all].copy())  # fmt: skip


def warm_up() -> None:
    """Compile (or load from numba's cache) the table kernels on a tiny graph, as
    :func:`app.routing.hierarchy.warm_up` does for the path queries (a server does it at
    start, so its first table does not)."""
    from app.routing.search import reweight

    g = TurnGraph([0, 1, 2, 1], [1, 2, 0, 0], n_vertices=3)
    m = hier.Hierarchy(g, np.array([0, 1, 2])).customize(reweight(g, [1.0, 1.0, 1.0, 0.5]))
    ends = Ends.of([([0], [0.0], [0.0], [0.0]), ([2], [0.0], [0.0], [0.0])], 3)
    ones = np.ones(g.n_arcs)
    table = many_to_many(m, ends, ends, time_s=ones, length_m=ones)
    table_path(table, 0, 1)
    table_paths(table, np.array([0, 1]), np.array([1, 0]))
