"""Many paths' end-to-end figures at once, their sections cut into pieces they share.

A table's paths (10^4 cells of hours each on the big region) share most of their road,
but in the green signal case few of their *sections* (:mod:`app.routing.sections`): a
section runs stop to stop, and the paths from one source part before their next stop
sign. Inside a section, though, a run of edges with one limit that fits the transitions
from rest to its limit and from it back to rest holds that limit whatever its
neighbours do (an *anchor*: the plan only ever lowers a plateau that does not fit,
:func:`~app.synthesis.route_profile.plan_plateaus`), and in the middle of it the vehicle
cruises at its limit whatever comes before or after. So the section's profile is, from
the middle of one anchor to the middle of the next, the profile of the *piece* from the
first anchor's start to the second's end synthesized on its own from rest to rest: the
plan between the two anchors is the same, and each anchor, entered from rest or left to
rest, still cruises at its middle. Pieces are planned and synthesized once per table
and their portions summed per path.

The cut holds for the vehicle's capped profile (:mod:`app.synthesis.capping`, forward
and on the wish again wherever it can follow it) when the vehicle is on its wish at the
cut in both pieces; a section where it is not at some cut, or where a piece stalls (a
stall leaves a whole stop-to-stop part as the wish), is synthesized whole instead.
Each piece is sampled on its own grid (as a section is), so a path's figures differ
from its sections' by the sampling of its transitions at another phase of the 0.1 s
grid: float-level in time, within 1e-4 of the energy plus 100 J (tested; docs/table.md
measures them).

Pieces are named by content, not by Python tuples (a table has 10^6 section
instances): a polynomial hash of each piece's edges over one prefix sum, grouped with
numpy and then checked edge by edge against the group's first member, so the grouping
is exact whatever the hash does.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from app import deadline
from app.energy import Steps, Vehicle
from app.graph.region import RegionGraph
from app.routing.path_plan import KPH_PER_MPS, edge_end_stops, plan_runs
from app.routing.sections import cumulative_energy_j
from app.synthesis import DriverModel, synthesize_runs
from app.synthesis.capping import TractionLimits
from app.synthesis.hill import transition_distances_m

ANCHOR_MARGIN_M = 1.0
"""An anchor's run is at least this much longer than its transitions from and to rest
need (m): a run that just fits is left to the plan's own float test."""

CHUNK_EDGES = 1_000_000
"""Edges of paths figured at once (memory: a few hundred bytes per edge)."""

BATCH_S = 50_000.0
"""Driving synthesized in one call, s: at dt 0.1 s a tenth of the samples one synthesized
profile may hold (app.synthesis.trajectory.MAX_SAMPLES)."""

CUT_TOL_M = 1e-6
"""A cut's sample lies within this of the cut (m): it is a grade break of the batch."""


@dataclass(frozen=True)
class FlatPaths:
    """Paths laid one after another: ``edges[ptr[k]:ptr[k + 1]]`` is path ``k`` (at least
    one edge each), driven from ``start_offset_m[k]`` on its first edge to
    ``end_offset_m[k]`` on its last (m from each edge's start)."""

    edges: np.ndarray
    ptr: np.ndarray
    start_offset_m: np.ndarray
    end_offset_m: np.ndarray

    @property
    def n(self) -> int:
        return int(self.ptr.size - 1)

    def take(self, keep: np.ndarray) -> FlatPaths:
        """The paths ``keep`` (indices), in that order."""
        sizes = np.diff(self.ptr)[keep]
        starts = self.ptr[:-1][keep]
        idx = np.repeat(starts - np.cumsum(sizes) + sizes, sizes) + np.arange(int(sizes.sum()))
        return FlatPaths(self.edges[idx], np.concatenate(([0], np.cumsum(sizes))),
                         self.start_offset_m[keep], self.end_offset_m[keep])  # fmt: skip

    def seg_lengths_m(self, region: RegionGraph) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each edge's driven length (m): whole, but from the origin's offset on a path's
        first edge and to the destination's on its last (never negative); and where on
        each edge that starts and ends (m from its start)."""
        first, last = self.ptr[:-1], self.ptr[1:] - 1
        length = np.asarray(region.edge_length_m[self.edges], dtype=np.float64)
        start = np.zeros(length.size)
        end = length.copy()
        start[first] = np.minimum(np.maximum(self.start_offset_m, 0.0), length[first])
        end[last] = np.minimum(np.maximum(self.end_offset_m, 0.0), length[last])
        return np.maximum(end - start, 0.0), start, end

    def lengths_m(self, region: RegionGraph) -> np.ndarray:
        """Each path's length, m (as :func:`~app.routing.sections.path_summaries`)."""
        seg, _, _ = self.seg_lengths_m(region)
        return np.add.reduceat(seg, self.ptr[:-1]) if self.n else np.zeros(0)


@dataclass(frozen=True)
class PathFigures:
    """Per path, one signal case: predictive energy with the accessory (J, the ranking
    metric), time from leaving the origin to arriving (s, dwells included), time at the
    vehicle's limit (s) and whether it holds a grade the vehicle cannot drive."""

    energy_j: np.ndarray
    duration_s: np.ndarray
    limited_s: np.ndarray
    stalled: np.ndarray
    cuts: int = 0
    """Cuts made at anchors, over all paths (instances, not distinct)."""
    dropped: int = 0
    """Of those, cuts dropped (the vehicle off its wish there, or a stall)."""


def path_figures(
    region: RegionGraph,
    paths: FlatPaths,
    driver: DriverModel,
    vehicle: Vehicle,
    *,
    red: bool,
    dt_s: float,
    traction: TractionLimits | None,
    store: PieceStore | None = None,
) -> PathFigures:
    """Every path's figures in one signal case (``red``: the signals stop), as
    :func:`~app.routing.sections.evaluate_sections` gives them summed over its sections,
    from the pieces of the module docstring. The paths are taken in chunks of about
    :data:`CHUNK_EDGES` edges (memory), which share ``store`` (one case's pieces)."""
    store = PieceStore() if store is None else store
    out = [np.zeros(paths.n) for _ in range(3)] + [np.zeros(paths.n, dtype=bool)]
    counts = np.zeros(2, dtype=np.int64)
    a = 0
    while a < paths.n:
        b = max(int(np.searchsorted(paths.ptr, paths.ptr[a] + CHUNK_EDGES, side="right")) - 1,
                a + 1)  # fmt: skip
        lo, hi = paths.ptr[a], paths.ptr[b]
        chunk = FlatPaths(paths.edges[lo:hi], paths.ptr[a : b + 1] - lo,
                          paths.start_offset_m[a:b], paths.end_offset_m[a:b])  # fmt: skip
        *figures, cuts = _chunk(region, chunk, driver, vehicle, red, dt_s, traction, store)
        for arr, val in zip(out, figures, strict=True):
            arr[a:b] = val
        counts += cuts
        a = b
    return PathFigures(*out, int(counts[0]), int(counts[1]))


def _chunk(region, paths: FlatPaths, driver, vehicle, red, dt_s, traction, store):
    """:func:`path_figures` of one chunk of paths: (energy, duration, limited, stalled,
    [cuts, dropped])."""
    e, ptr = paths.edges, paths.ptr
    first, last = ptr[:-1], ptr[1:] - 1
    seg, start, end = paths.seg_lengths_m(region)
    stop, dwell = edge_end_stops(region, e, red=red, last=last)
    is_last = np.zeros(e.size, dtype=bool)
    is_last[last] = True
    sec_break = stop | is_last  # a section ends after this edge
    speed = np.asarray(region.edge_speed_kph[e], dtype=np.float64) / KPH_PER_MPS
    run_end = np.flatnonzero(np.append(sec_break[:-1] | (speed[1:] != speed[:-1]), True))
    run_start = np.concatenate(([0], run_end[:-1] + 1))
    run_of = np.repeat(np.arange(run_end.size), run_end - run_start + 1)
    run_len = np.bincount(run_of, weights=seg, minlength=run_end.size)
    lim = speed[run_end]
    need = 2.0 * transition_distances_m(np.zeros_like(lim), lim, driver)  # rest, and back
    # Anchors strictly inside their section (a section's first or last run gains nothing).
    inner = ~sec_break[run_end] & np.append(False, ~sec_break[run_end[:-1]])
    anchor = np.flatnonzero((run_len >= need + ANCHOR_MARGIN_M) & inner)
    sec_end = np.flatnonzero(sec_break)
    sec_start = np.concatenate(([0], sec_end[:-1] + 1))
    # Pieces: each section from its start to its first anchor's end, from each anchor's
    # start to the next one's end, from the last anchor's start to the section's end.
    lo = np.concatenate((sec_start, run_start[anchor]))
    cut_in = np.concatenate((np.zeros(sec_start.size, dtype=bool), np.ones(anchor.size, bool)))
    order = np.argsort(lo, kind="stable")
    lo, cut_in = lo[order], cut_in[order]
    a_in = np.concatenate((np.full(sec_start.size, -1), anchor))[order]
    cut_out = np.append(cut_in[1:], False)
    a_out = np.append(a_in[1:], -1)
    hi = np.where(cut_out, run_end[np.maximum(a_out, 0)], 0)
    hi[~cut_out] = sec_end[np.searchsorted(sec_end, lo[~cut_out])]
    sec_of = np.searchsorted(sec_end, lo)
    ctx = _Context(e, seg, start, end, first, last, dwell, run_len, region, driver, vehicle,
                   dt_s, traction, store)  # fmt: skip
    val = ctx.figures(lo, hi, cut_in, cut_out, a_in, a_out)
    # A cut is dropped where the vehicle is off its wish on either side, and in a section
    # with a stall (the stall leaves the whole section as the wish); the pieces either
    # side of a dropped cut are one piece, synthesized again. The cuts kept still hold:
    # the cut's right piece, leaving its anchor from rest, is on its wish there, and a
    # vehicle entering that anchor faster is never slower (capping only lowers the
    # wish's speed, and from a higher speed it reaches the wish no later).
    sec_stall = np.zeros(sec_end.size, dtype=bool)
    np.logical_or.at(sec_stall, sec_of, val.stalled)
    drop = cut_out & (val.bad_out | np.append(val.bad_in[1:], False) | sec_stall[sec_of])
    g_first = np.flatnonzero(np.concatenate(([True], ~drop[:-1])))
    g_last = np.append(g_first[1:] - 1, lo.size - 1)
    energy, duration = val.energy_j[g_first], val.duration_s[g_first]
    limited, stalled = val.limited_s[g_first], val.stalled[g_first]
    joined = np.flatnonzero(g_last > g_first)
    if joined.size:
        f, k = g_first[joined], g_last[joined]
        w = ctx.figures(lo[f], hi[k], cut_in[f], cut_out[k], a_in[f], a_out[k])
        energy[joined], duration[joined] = w.energy_j, w.duration_s
        limited[joined], stalled[joined] = w.limited_s, w.stalled
    owner = np.searchsorted(last, lo[g_first])
    n = paths.n
    return (np.bincount(owner, weights=energy, minlength=n),
            np.bincount(owner, weights=duration, minlength=n),
            np.bincount(owner, weights=limited, minlength=n),
            np.bincount(owner, weights=stalled, minlength=n) > 0,
            (int(cut_out.sum()), int(drop.sum())))  # fmt: skip


@dataclass(frozen=True)
class _PieceFigures:
    """Per piece: its portion's energy (J), duration and limited time (s), whether it
    stalls, and whether the vehicle is off its wish at its in or out cut."""

    energy_j: np.ndarray
    duration_s: np.ndarray
    limited_s: np.ndarray
    stalled: np.ndarray
    bad_in: np.ndarray
    bad_out: np.ndarray

    def take(self, idx: np.ndarray) -> _PieceFigures:
        return _PieceFigures(*(getattr(self, f)[idx] for f in self.__dataclass_fields__))

    @classmethod
    def join(cls, parts: list[_PieceFigures]) -> _PieceFigures:
        return cls(*(np.concatenate([getattr(p, f) for p in parts])
                     for f in cls.__dataclass_fields__))  # fmt: skip


class _Pieces:
    """Piece instances: edges ``lo … hi`` of a chunk's flat edges ``e``, cut at the middle of
    the anchor run ``a_in`` (when ``cut_in``) and of ``a_out`` (when ``cut_out``), with what
    a piece's synthesis depends on beyond its edges (as ``sections.SectionKey``)."""

    def __init__(self, ctx: _Context, lo, hi, cut_in, cut_out, a_in, a_out):  # fmt: skip
        self.e, self.seg, self.lo, self.hi = ctx.e, ctx.seg, lo, hi
        self.cut_in, self.cut_out = cut_in, cut_out
        self.start_m = np.where(ctx.at_first[lo], ctx.start[lo], 0.0)
        self.end_m = np.where(ctx.at_last[hi], ctx.end[hi], -1.0)
        self.dwell_s = np.where(cut_out, 0.0, ctx.dwell[hi])
        # The cuts: the middle of the first anchor from the start, of the last from the end.
        self.half_in = np.where(cut_in, 0.5 * ctx.run_len[np.maximum(a_in, 0)], 0.0)
        self.half_out = np.where(cut_out, 0.5 * ctx.run_len[np.maximum(a_out, 0)], 0.0)
        self.size = hi - lo + 1
        shape = 4 * self.size + 2 * cut_in + cut_out
        bits = (self.start_m.view(np.int64), self.end_m.view(np.int64), self.dwell_s.view(np.int64))
        self.fields = np.column_stack((shape, *bits))
        ends = (self.start_m.view(np.uint64) ^ _rotate(self.end_m.view(np.uint64), 21)
                ^ _rotate(self.dwell_s.view(np.uint64), 42))  # fmt: skip
        self.key = _mix(ctx.prefix.of(lo, hi) ^ _mix(shape.astype(np.uint64)) ^ ends)

    def same_edges(self, i: np.ndarray, edges: np.ndarray, at: np.ndarray) -> np.ndarray:
        """Per instance ``i``: are its edges ``edges[at : at + size]`` (sizes already equal)."""
        sz = self.size[i]
        shift = np.cumsum(sz) - sz
        k = np.arange(int(sz.sum()))
        diff = (self.e[np.repeat(self.lo[i] - shift, sz) + k]
                != edges[np.repeat(at - shift, sz) + k])  # fmt: skip
        ok = np.ones(i.size, dtype=bool)
        if diff.any():
            ok[np.repeat(np.arange(i.size), sz)[diff]] = False
        return ok


class _Context:
    """One chunk's flat paths and the case they are figured in."""

    def __init__(self, e, seg, start, end, first, last, dwell, run_len, region, driver,
                 vehicle, dt_s, traction, store):  # fmt: skip
        self.e, self.seg, self.start, self.end, self.dwell = e, seg, start, end, dwell
        self.run_len, self.region, self.driver, self.vehicle = run_len, region, driver, vehicle
        self.dt_s, self.traction, self.store = dt_s, traction, store
        self.at_first = np.zeros(e.size, dtype=bool)
        self.at_first[first] = True
        self.at_last = np.zeros(e.size, dtype=bool)
        self.at_last[last] = True
        self.prefix = _Prefix(e)

    def figures(self, lo, hi, cut_in, cut_out, a_in, a_out) -> _PieceFigures:
        """Each piece's figures: from the store, or synthesized once per distinct piece
        (and then stored)."""
        p = _Pieces(self, lo, hi, cut_in, cut_out, a_in, a_out)
        found = self.store.find(p)
        new = np.flatnonzero(found < 0)
        if new.size:
            rep, group = _distinct(p, new)
            f = _synthesize(self.region, p, new[rep], self.driver, self.vehicle, self.dt_s,
                            self.traction)  # fmt: skip
            found[new] = self.store.add(p, new[rep], f)[group]
        return self.store.figures.take(found)


class PieceStore:
    """The distinct pieces figured so far in one case (vehicle, driver, signals, dt): their
    keys, fields and edges (to find a piece again exactly) and figures."""

    def __init__(self) -> None:
        self._keys = np.zeros(0, dtype=np.uint64)  # sorted, with the piece of each
        self._piece = np.zeros(0, dtype=np.int64)
        self._fields = np.zeros((0, 4), dtype=np.int64)
        self._ptr = np.zeros(1, dtype=np.int64)
        self._edges = np.zeros(0, dtype=np.int64)
        self.figures = _PieceFigures(*(np.zeros(0) for _ in range(3)),
                                     *(np.zeros(0, dtype=bool) for _ in range(3)))  # fmt: skip

    def __len__(self) -> int:
        return int(self._piece.size)

    def find(self, p: _Pieces) -> np.ndarray:
        """Per instance of ``p``: its stored piece, or -1."""
        found = np.full(p.lo.size, -1, dtype=np.int64)
        if not len(self):
            return found
        pos = np.minimum(np.searchsorted(self._keys, p.key), self._keys.size - 1)
        cand = self._piece[pos]
        hit = (self._keys[pos] == p.key) & (self._fields[cand] == p.fields).all(axis=1)
        i = np.flatnonzero(hit)
        ok = p.same_edges(i, self._edges, self._ptr[cand[i]])
        found[i[ok]] = cand[i[ok]]
        return found

    def add(self, p: _Pieces, rep: np.ndarray, f: _PieceFigures) -> np.ndarray:
        """Store the instances ``rep`` of ``p`` (distinct, new) with their figures; their ids."""
        ids = len(self) + np.arange(rep.size)
        sz = p.size[rep]
        idx = np.repeat(p.lo[rep] - np.cumsum(sz) + sz, sz) + np.arange(int(sz.sum()))
        self._edges = np.concatenate((self._edges, p.e[idx]))
        self._ptr = np.concatenate((self._ptr, self._ptr[-1] + np.cumsum(sz)))
        self._fields = np.concatenate((self._fields, p.fields[rep]))
        keys = np.concatenate((self._keys, p.key[rep]))
        piece = np.concatenate((self._piece, ids))
        order = np.argsort(keys, kind="stable")
        self._keys, self._piece = keys[order], piece[order]
        self.figures = _PieceFigures.join([self.figures, f])
        return ids


def _distinct(p: _Pieces, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Among instances ``idx`` of ``p``: the position (in ``idx``) of the first of each
    distinct piece, and each one's group (an index into those firsts)."""
    _, rep, group = np.unique(p.key[idx], return_index=True, return_inverse=True)
    # The hash only groups: each instance is checked against its group's first.
    group = group.ravel()
    other = idx[rep[group]]
    same = (p.fields[idx] == p.fields[other]).all(axis=1)
    check = np.flatnonzero(same & (other != idx))
    same[check] = p.same_edges(idx[check], p.e, p.lo[other[check]])
    if same.all():
        return rep, group
    # Not expected (a 64-bit collision): the odd ones out become pieces of their own.
    odd = np.flatnonzero(~same)
    group = group.copy()
    group[odd] = rep.size + np.arange(odd.size)
    return np.concatenate((rep, odd)), group


_U64 = np.uint64
_R = _U64(0x9E3779B97F4A7C15)
_R_INV = _U64(pow(0x9E3779B97F4A7C15, -1, 1 << 64))


def _mix(x: np.ndarray) -> np.ndarray:
    """splitmix64's finalizer, elementwise (uint64 arithmetic wraps, as intended)."""
    z = x + _U64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> _U64(30))) * _U64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> _U64(27))) * _U64(0x94D049BB133111EB)
    return z ^ (z >> _U64(31))


def _rotate(x: np.ndarray, k: int) -> np.ndarray:
    return (x << _U64(k)) | (x >> _U64(64 - k))


class _Prefix:
    """Hashes of ranges of ``e``: ``sum_k mix(e[lo + k]) · R^k`` (mod 2^64) of each range
    ``lo … hi``, from one prefix sum, a range's sum shifted back to its start by ``R^-lo``
    (R odd, so invertible). Hand-written: numpy hashes no subarrays of one array."""

    def __init__(self, e: np.ndarray) -> None:
        n = e.size
        pw = np.cumprod(np.full(n, _R, dtype=np.uint64)) * _R_INV  # R^0 … R^(n-1)
        self._inv = np.cumprod(np.full(n, _R_INV, dtype=np.uint64)) * _R  # R^-0 … R^-(n-1)
        self._h = np.concatenate((np.zeros(1, dtype=np.uint64),
                                  np.cumsum(_mix(e.astype(np.uint64)) * pw)))  # fmt: skip

    def of(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        return (self._h[hi + 1] - self._h[lo]) * self._inv[lo]


def _synthesize(region, p: _Pieces, rep, driver, vehicle, dt_s, traction):
    """The figures of the distinct pieces ``rep`` (instances of ``p``), in batches of about
    :data:`BATCH_S` of driving: per piece, the portion between its cuts (its start or
    end where it has none)."""
    speed = np.asarray(region.edge_speed_kph, dtype=np.float64)
    size = p.hi[rep] - p.lo[rep] + 1
    # Each piece's driving at its limits, s: enough to cut batches by.
    cum_t = np.concatenate(([0.0], np.cumsum(p.seg * KPH_PER_MPS / speed[p.e])))
    drive_s = cum_t[p.hi[rep] + 1] - cum_t[p.lo[rep]]
    bounds = np.searchsorted(np.cumsum(drive_s), np.arange(1, int(drive_s.sum() // BATCH_S) + 1)
                             * BATCH_S) + 1  # fmt: skip
    cuts = np.unique(np.concatenate(([0], np.minimum(bounds, rep.size), [rep.size])))
    out = [np.zeros(rep.size) for _ in range(3)] + [np.zeros(rep.size, bool) for _ in range(3)]
    for a, b in itertools.pairwise(cuts):
        # A request's budget stops it between batches; the message says what answers at once.
        deadline.check("re-synthesizing table cells (resynthesize=false answers at once "
                       "with the search's additive figures)")  # fmt: skip
        r = rep[a:b]
        for arr, val in zip(out, _batch(region, p, r, size[a:b], driver, vehicle, dt_s,
                                        traction), strict=True):  # fmt: skip
            arr[a:b] = val
    return _PieceFigures(*out)


def _batch(region, p: _Pieces, r, size, driver, vehicle, dt_s, traction):
    """One synthesis call over pieces ``r``, each from rest to rest (the end of a cut one
    without dwell), the cuts added as grade breaks so that each is a sample."""
    idx = np.repeat(p.lo[r] - np.cumsum(size) + size, size) + np.arange(int(size.sum()))
    e = p.e[idx]
    last = np.cumsum(size) - 1
    first = last - size + 1
    length = np.asarray(region.edge_length_m[e], dtype=np.float64)
    start = np.zeros(e.size)
    end = length.copy()
    start[first] = np.minimum(p.start_m[r], length[first])
    cut_end = p.end_m[r] >= 0.0
    end[last[cut_end]] = np.minimum(p.end_m[r][cut_end], length[last[cut_end]])
    stop = np.zeros(e.size, dtype=bool)
    stop[last] = True
    dwell = np.zeros(e.size)
    dwell[last] = p.dwell_s[r]
    runs = plan_runs(region, e, start, end, stop, dwell)
    at = np.concatenate(([0.0], np.cumsum(np.maximum(end - start, 0.0))))  # as plan_runs's
    x_in, x_out = at[first] + p.half_in[r], at[last + 1] - p.half_out[r]
    cut_x = np.concatenate((x_in[p.cut_in[r]], x_out[p.cut_out[r]]))
    breaks, grades = runs.breaks_m, runs.grade_values
    if cut_x.size:
        gi = np.clip(np.searchsorted(breaks, cut_x, side="right") - 1, 0, breaks.size - 1)
        new = np.abs(breaks[gi] - cut_x) > CUT_TOL_M  # else a break is there already
        breaks = np.concatenate((breaks, cut_x[new]))
        grades = np.concatenate((grades, grades[gi[new]]))
        order = np.argsort(breaks, kind="stable")
        breaks, grades = breaks[order], grades[order]
    prof = synthesize_runs(runs.lengths_m, runs.limits_mps, runs.stops, runs.dwells_s, driver,
                           dt_s=dt_s, grade_breaks_m=breaks, grade_values=grades,
                           sample_grade_breaks=True, restart_grid_at_stops=True,
                           thin_steady_pieces=True, traction=traction)  # fmt: skip
    starts = np.asarray(prof.meta["section_start_s"], dtype=np.float64)
    if starts.size != r.size:  # not expected: every piece's end is a restart
        msg = f"batch of {r.size} pieces reported {starts.size} starts"
        raise RuntimeError(msg)
    t, x = prof.t_s, prof.x_m
    ends_s = np.append(starts[1:], float(t[-1]))
    i0 = np.searchsorted(t, starts - 1e-9)
    i1 = np.append(i0[1:], t.size - 1)
    # The cut samples (moving: x increases strictly around them).
    j_in = np.minimum(np.searchsorted(x, x_in - CUT_TOL_M), x.size - 1)
    j_out = np.minimum(np.searchsorted(x, x_out - CUT_TOL_M), x.size - 1)
    miss_in = p.cut_in[r] & (np.abs(x[j_in] - x_in) > 1e3 * CUT_TOL_M)
    miss_out = p.cut_out[r] & (np.abs(x[j_out] - x_out) > 1e3 * CUT_TOL_M)
    k0 = np.where(p.cut_in[r], j_in, i0)
    k1 = np.where(p.cut_out[r], j_out, i1)
    t0 = np.where(p.cut_in[r], t[k0], starts)
    t1 = np.where(p.cut_out[r], t[k1], ends_s)
    cum_j = cumulative_energy_j(prof, vehicle, Steps.from_profile(prof))
    energy = cum_j[k1] - cum_j[k0] + vehicle.accessory_w * (t1 - t0)
    limited, off_wish = _limited(prof, t0, t1, p.cut_in[r], p.cut_out[r])
    stalled = np.zeros(r.size, dtype=bool)
    for sx, _ in prof.meta.get("stalls", ()):
        m = int(np.clip(np.searchsorted(x[i1], sx - 1e-9), 0, r.size - 1))
        stalled[m] = True
    return (energy, t1 - t0, limited, stalled, miss_in | off_wish[0], miss_out | off_wish[1])


def _limited(prof, t0, t1, cut_in, cut_out):
    """Per piece: the time at the vehicle's limit between ``t0`` and ``t1`` (s), and whether
    a limited stretch covers its in cut and its out cut (the vehicle off its wish there)."""
    iv = prof.meta.get("limited_intervals_s")
    n = t0.size
    if iv is None or not len(iv):
        return np.zeros(n), (np.zeros(n, dtype=bool), np.zeros(n, dtype=bool))
    a, b = iv[:, 0], iv[:, 1]

    def covered(tc):  # stretches are disjoint and in order: only the last one before tc
        k = np.searchsorted(a, tc - 1e-9, side="right") - 1
        return (k >= 0) & (b[np.maximum(k, 0)] > tc + 1e-9)

    mid = 0.5 * (a + b)
    edges = np.empty(2 * n)
    edges[0::2], edges[1::2] = t0, t1
    slot = np.searchsorted(edges, mid, side="right") - 1
    inside = (slot >= 0) & (slot % 2 == 0)
    limited = np.bincount(slot[inside] // 2, weights=(b - a)[inside], minlength=n)
    return limited, (cut_in & covered(t0), cut_out & covered(t1))
