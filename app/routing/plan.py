"""From a path on the road graph to a synthesis route plan.

Stop rules (thesis §2.8, MODEL.md §5):

* traffic signals are *conditional*: with ``red`` every one stops for
  ``SIGNAL_DWELL_S`` (25 s, the thesis's value); with ``green`` none stops;
* stop signs and roundabout entries are *mandatory*: the vehicle always
  stops, with no dwell (stop and go);
* give-way signs are treated like signals without dwell: a stop in the red
  case, none in the green one (the driver yields when there is traffic;
  the two cases bound it, as they bound signals);
* a U-turn (the router allows them only at dead ends) is a stop without dwell;
* the route starts and ends at rest.

The ``expected`` signal case is not a plan of its own: it is the
``p_red``-weighted mean of the red and green cases (see the planner).
"""

from __future__ import annotations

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
    if code in (STOP_STOP, STOP_ROUNDABOUT):
        return 0.0
    if code == STOP_SIGNAL:
        return SIGNAL_DWELL_S if red else None
    if code == STOP_GIVE_WAY:
        return 0.0 if red else None
    return None


@dataclass(frozen=True)
class PathPlan:
    """A path's route plan and what it meets on the way.

    Attributes
    ----------
    segments
        One synthesis segment per edge (the first and last possibly partial).
    stops
        Count of each stop type met at intermediate edge ends (stopped at or not).
    length_m
        Route length, m.
    """

    segments: list[Segment]
    stops: dict[str, int]
    length_m: float


def _grade_pieces(region: RegionGraph, e: int, start_m: float, end_m: float):
    lo, hi = int(region.gp_ptr[e]), int(region.gp_ptr[e + 1])
    offsets = np.asarray(region.gp_offset_m[lo:hi], dtype=np.float64)
    grades = np.asarray(region.gp_grade[lo:hi], dtype=np.float64)
    if offsets.size == 0:
        return ((0.0, float(region.edge_grade[e])),)
    # Pieces that start before end_m, the one containing start_m moved to 0.
    first = max(int(np.searchsorted(offsets, start_m, side="right")) - 1, 0)
    last = max(int(np.searchsorted(offsets, end_m, side="left")), first + 1)
    rel = np.maximum(offsets[first:last] - start_m, 0.0)
    return tuple(zip(rel.tolist(), grades[first:last].tolist(), strict=True))


def path_plan(
    region: RegionGraph,
    edges: Sequence[int],
    *,
    start_offset_m: float = 0.0,
    end_offset_m: float | None = None,
    red: bool,
) -> PathPlan:
    """Route plan for driving ``edges`` in order.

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
    if not edges:
        msg = "a path needs at least one edge"
        raise ValueError(msg)
    n = len(edges)
    segments: list[Segment] = []
    stops = {name: 0 for name in STOP_NAMES if name != "none"}
    total = 0.0
    for i, e in enumerate(edges):
        length = float(region.edge_length_m[e])
        start = start_offset_m if i == 0 else 0.0
        end = length if (i < n - 1 or end_offset_m is None) else end_offset_m
        start, end = min(max(start, 0.0), length), min(max(end, 0.0), length)
        seg_len = max(end - start, 0.0)
        dwell = None
        if i < n - 1:
            code = int(region.edge_end_stop[e])
            if code:
                stops[STOP_NAMES[code]] += 1
            dwell = stop_dwell_s(code, red=red)
            if dwell is None and region.edge_v[edges[i + 1]] == region.edge_u[e]:
                dwell = 0.0  # a U-turn: stop and go back
        segments.append(
            Segment(
                seg_len,
                float(region.edge_speed_kph[e]) / KPH_PER_MPS,
                grade=float(region.edge_grade[e]),
                stop_at_end=dwell is not None,
                dwell_s=dwell or 0.0,
                grade_profile=_grade_pieces(region, e, start, end),
            )
        )
        total += seg_len
    return PathPlan(segments=segments, stops=stops, length_m=total)
