"""From a path on the road graph to a synthesis route plan.

Stop rules (thesis §2.8, docs/model.md §5):

* traffic signals are *conditional*: with ``red`` every one stops for
  ``SIGNAL_DWELL_S`` (25 s, the thesis's value); with ``green`` none stops;
* stop signs are *mandatory*: the vehicle always stops, with no dwell (stop and go);
* give-way signs and roundabout entries are treated like signals without dwell: a
  stop in the red case, none in the green one (the driver yields when there is
  traffic; the two cases bound it, as they bound signals, and ``expected`` weighs them
  by the driver's ``p_red``). Without a stop the vehicle still slows into a roundabout:
  its ring's speed is at most the design guide's entry speed
  (:data:`app.graph.build.ROUNDABOUT_KPH`, 35 km/h);
* a U-turn (the router allows them only at dead ends) is a stop without dwell;
* the route starts and ends at rest.

The ``expected`` signal case is not a plan of its own: it is the
``p_red``-weighted mean of the red and green cases (see the planner).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from app.graph.build import STOP_GIVE_WAY, STOP_NAMES, STOP_ROUNDABOUT, STOP_SIGNAL, STOP_STOP
from app.graph.region import RegionGraph
from app.synthesis import Segment

SIGNAL_DWELL_S = 25.0
"""Dwell at a red signal, s (thesis §2.8)."""

KPH_PER_MPS = 3.6


def stop_dwell_s(code: int, *, red: bool) -> float | None:
    """Dwell at an edge-end stop of type ``code``, or None when the vehicle does not stop."""
    if code == STOP_STOP:
        return 0.0
    if code == STOP_SIGNAL:
        return SIGNAL_DWELL_S if red else None
    if code in (STOP_GIVE_WAY, STOP_ROUNDABOUT):
        return 0.0 if red else None
    return None


@dataclass(frozen=True)
class PathPlan:
    """A path's route plan and what it meets on the way.

    Attributes
    ----------
    segments
        One synthesis segment per run of consecutive edges with the same speed limit
        and no stop between them (the first and last edges possibly partial); the
        grade is the run's mean, the route's own grade is in the two arrays below.
    grade_breaks_m, grade_values
        The route's grade, piecewise constant from each break (m from the start).
    stops
        Count of each stop type met at intermediate edge ends (stopped at or not).
    length_m
        Route length, m.
    """

    segments: list[Segment]
    grade_breaks_m: np.ndarray
    grade_values: np.ndarray
    stops: dict[str, int]
    length_m: float


@functools.cache
def dwell_table(red: bool) -> tuple[np.ndarray, np.ndarray]:
    """Per stop code: does the vehicle stop (bool array) and for how long (s array).

    Cached (the router asks for it per candidate path); the arrays are read-only."""
    dwell = [stop_dwell_s(c, red=red) for c in range(len(STOP_NAMES))]
    stops, dwell_s = np.array([d is not None for d in dwell]), np.array([d or 0.0 for d in dwell])
    stops.flags.writeable = dwell_s.flags.writeable = False
    return stops, dwell_s


def path_plan(
    region: RegionGraph,
    edges: Sequence[int],
    *,
    start_offset_m: float = 0.0,
    end_offset_m: float | None = None,
    red: bool,
) -> PathPlan:
    """Route plan for driving ``edges`` in order (vectorized over the path's edges).

    Parameters
    ----------
    region
        The road graph.
    edges
        Edge indices, each ending where the next starts.
    start_offset_m
        Where on the first edge the route starts (m from its start).
    end_offset_m
        Where on the last edge it ends (m from its start); None for its end.
    red
        Signals (and give-ways) stop when True (see the module docstring).
    """
    e = np.asarray(edges, dtype=np.int64)
    if e.size == 0:
        msg = "a path needs at least one edge"
        raise ValueError(msg)
    n = e.size
    length = np.asarray(region.edge_length_m[e], dtype=np.float64)
    start = np.zeros(n)
    end = length.copy()
    start[0] = min(max(start_offset_m, 0.0), length[0])
    if end_offset_m is not None:
        end[-1] = min(max(end_offset_m, 0.0), length[-1])
    stop, dwell = edge_end_stops(region, e, red=red)
    runs = plan_runs(region, e, start, end, stop, dwell)
    return PathPlan(runs.segments(), runs.breaks_m, runs.grade_values, stop_counts(region, e),
                    runs.length_m)  # fmt: skip


def edge_end_stops(
    region: RegionGraph, e: np.ndarray, *, red: bool, last: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Does the vehicle stop at the end of each edge of path ``e``, and for how long (s).

    The stop rules of the module docstring, a U-turn included; the last edge's end is
    the destination (no stop there). ``e`` may hold several paths one after another:
    ``last`` then gives the index of each one's last edge (default: one path).
    """
    stops_tab, dwell_tab = dwell_table(red)
    codes = np.asarray(region.edge_end_stop[e], dtype=np.int64)
    stop = np.zeros(e.size, dtype=bool)
    uturn = region.edge_v[e[1:]] == region.edge_u[e[:-1]]  # a U-turn: stop and go back
    stop[:-1] = stops_tab[codes[:-1]] | uturn
    stop[e.size - 1 if last is None else last] = False
    dwell = np.where(stop, dwell_tab[codes], 0.0)
    return stop, dwell


def stop_counts(region: RegionGraph, e: np.ndarray) -> dict[str, int]:
    """Count of each stop type met at the intermediate edge ends of path ``e``."""
    counts = np.bincount(region.edge_end_stop[e[:-1]], minlength=len(STOP_NAMES)).tolist()
    return {name: counts[i] for i, name in enumerate(STOP_NAMES) if name != "none"}


def stop_counts_of_paths(region: RegionGraph, e: np.ndarray, last: np.ndarray) -> list[dict]:
    """:func:`stop_counts` of several paths laid one after another in ``e`` (``last``: the
    index of each one's last edge), in one pass."""
    inner = np.ones(e.size, dtype=bool)
    inner[last] = False
    path_of = np.repeat(np.arange(last.size), np.diff(np.concatenate(([-1], last))))
    k = len(STOP_NAMES)
    flat = path_of[inner] * k + np.asarray(region.edge_end_stop[e[inner]], dtype=np.int64)
    counts = np.bincount(flat, minlength=last.size * k).reshape(last.size, k).tolist()
    names = [(i, name) for i, name in enumerate(STOP_NAMES) if name != "none"]
    return [{name: row[i] for i, name in names} for row in counts]


@dataclass(frozen=True)
class Runs:
    """A plan's segments as plain lists (each a run of edges with one limit and no stop
    inside), for :func:`~app.synthesis.route_profile.synthesize_runs`; with the grade breaks and
    values (m from the first edge's start) and the total length (m)."""

    lengths_m: list[float]
    limits_mps: list[float]
    grades: list[float]
    stops: list[bool]
    dwells_s: list[float]
    breaks_m: np.ndarray
    grade_values: np.ndarray
    length_m: float

    def segments(self) -> list[Segment]:
        """The runs as :class:`Segment` objects (for :class:`PathPlan`)."""
        return [
            Segment(length_m, limit_mps, grade=grade, stop_at_end=stop_at, dwell_s=dwell_s)
            for length_m, limit_mps, grade, stop_at, dwell_s in zip(
                self.lengths_m, self.limits_mps, self.grades, self.stops, self.dwells_s,
                strict=True,
            )
        ]  # fmt: skip


def plan_runs(
    region: RegionGraph,
    e: np.ndarray,
    start: np.ndarray,
    end: np.ndarray,
    stop: np.ndarray,
    dwell: np.ndarray,
) -> Runs:
    """The runs and grade of driving edges ``e``, each from ``start`` to ``end`` (m).

    ``stop``/``dwell``: does the vehicle stop at each edge's end, and for how long; the
    edges need not form one path (the router plans many stop-to-stop sections in one
    call, each ending in a stop).
    """
    n = e.size
    seg_len = np.maximum(end - start, 0.0)
    route_start = np.concatenate(([0.0], np.cumsum(seg_len)[:-1]))

    # Grade pieces of every edge, trimmed to [start, end] and placed along the route.
    ptr = region.gp_ptr
    lo, hi = ptr[e], ptr[e + 1]
    n_pieces = hi - lo
    idx = np.repeat(lo - np.concatenate(([0], np.cumsum(n_pieces)[:-1])), n_pieces) + np.arange(
        n_pieces.sum()
    )
    seg_of = np.repeat(np.arange(n), n_pieces)
    offset = np.asarray(region.gp_offset_m[idx], dtype=np.float64)
    grade = np.asarray(region.gp_grade[idx], dtype=np.float64)
    # A piece is kept if it reaches past the segment's start and begins before its end.
    nxt = np.append(offset[1:], np.inf)
    nxt[np.append(seg_of[1:] != seg_of[:-1], True)] = np.inf
    keep = (nxt > start[seg_of]) & (offset < end[seg_of])
    first_of_seg = np.r_[True, seg_of[1:] != seg_of[:-1]]
    # (Membership by boolean masks over the edges: np.isin / setdiff1d sort per call.)
    has_kept = np.zeros(n, dtype=bool)
    has_kept[seg_of[keep]] = True
    keep |= first_of_seg & (n_pieces[seg_of] > 0) & ~has_kept[seg_of]
    breaks = route_start[seg_of] + np.maximum(offset - start[seg_of], 0.0)
    breaks, grade, seg_kept = breaks[keep], grade[keep], seg_of[keep]
    has_kept[seg_kept] = True
    bare = np.flatnonzero(~has_kept)  # edges without a grade profile
    if bare.size:
        breaks = np.concatenate((breaks, route_start[bare]))
        grade = np.concatenate((grade, np.asarray(region.edge_grade[e[bare]], dtype=np.float64)))
        order = np.argsort(breaks, kind="stable")
        breaks, grade = breaks[order], grade[order]

    speed = np.asarray(region.edge_speed_kph[e], dtype=np.float64) / KPH_PER_MPS
    net_grade = np.asarray(region.edge_grade[e], dtype=np.float64)
    # One segment per run of edges with one limit and no stop between them: the
    # synthesis drives such a run as one stretch anyway (it merges them the same way),
    # and a route of 100 edges then builds ~20 segments instead of 100.
    ends = np.flatnonzero(np.append(stop[:-1] | (speed[1:] != speed[:-1]), True))
    run = np.repeat(np.arange(ends.size), np.diff(np.concatenate(([-1], ends))))
    run_len = np.bincount(run, weights=seg_len, minlength=ends.size)
    rise = np.bincount(run, weights=seg_len * net_grade, minlength=ends.size)
    run_grade = np.divide(rise, run_len, out=net_grade[ends].copy(), where=run_len > 0)
    return Runs(run_len.tolist(), speed[ends].tolist(), run_grade.tolist(),
                stop[ends].tolist(), dwell[ends].tolist(), breaks, grade,
                float(seg_len.sum()))  # fmt: skip
