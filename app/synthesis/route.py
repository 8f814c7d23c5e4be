"""Route plans: a list of segments becomes one speed profile from rest to rest.

Driver behaviour at speed-limit changes (thesis §1.8): slow down *before*
entering a slower segment, so the braking ends at the boundary; speed up
*after* entering a faster one, so the acceleration starts at the boundary.
Hence every segment is driven as one mode ``v_in → plateau → v_out`` inside
its own length, with

* ``plateau_i ≤ speed_limit_i``,
* ``v_in = min(plateau_{i-1}, plateau_i)`` (0 after a stop or at the start),
* ``v_out = min(plateau_{i+1}, plateau_i)`` (0 before a stop or at the end).

A short segment may be unable to hold its limit between the transitions it
must contain; its plateau is then lowered, which in turn can tighten its
neighbours. :func:`plan_plateaus` finds the highest consistent plateaus: it
starts from the limits and repeatedly lowers any segment to the highest
plateau that fits between its current neighbours. Plateaus only decrease and
each lowering is the largest feasible value, so this converges to the
greatest feasible plan (a monotone fixed point), never below what a segment
needs to be passable.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from app.profile import SpeedProfile
from app.synthesis.hill import DriverModel, _plateau_pieces, max_plateau_mps
from app.synthesis.trajectory import Trajectory

KPH_PER_MPS = 3.6
log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Segment:
    """A stretch of road with one speed limit.

    Parameters
    ----------
    length_m
        Length in m (≥ 0; zero-length segments are allowed and take no time).
    speed_limit_mps
        Speed limit in m/s (> 0). The driver cruises at it where there is room.
    grade
        Road grade, rise over run, used when ``grade_profile`` is not given.
    stop_at_end
        The vehicle comes to rest at the end of the segment.
    dwell_s
        Time standing at that stop in s (only with ``stop_at_end``).
    grade_profile
        Optional piecewise grade along the segment: pairs ``(offset_m, grade)``
        with increasing offsets from the segment start, the first at 0.
    """

    length_m: float
    speed_limit_mps: float
    grade: float = 0.0
    stop_at_end: bool = False
    dwell_s: float = 0.0
    grade_profile: tuple[tuple[float, float], ...] | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.length_m) and self.length_m >= 0):
            msg = f"length_m must be a non-negative number, got {self.length_m!r}"
            raise ValueError(msg)
        if not (math.isfinite(self.speed_limit_mps) and self.speed_limit_mps > 0):
            msg = f"speed_limit_mps must be a positive number, got {self.speed_limit_mps!r}"
            raise ValueError(msg)
        if not math.isfinite(self.grade):
            msg = f"grade must be a finite number, got {self.grade!r}"
            raise ValueError(msg)
        if not (math.isfinite(self.dwell_s) and self.dwell_s >= 0):
            msg = f"dwell_s must be a non-negative number, got {self.dwell_s!r}"
            raise ValueError(msg)
        if self.dwell_s > 0 and not self.stop_at_end:
            msg = "dwell_s is only meaningful with stop_at_end"
            raise ValueError(msg)

    @classmethod
    def kph(cls, length_m: float, speed_kph: float, **kwargs: object) -> Segment:
        """Convenience constructor with the speed limit in km/h."""
        return cls(length_m, speed_kph / KPH_PER_MPS, **kwargs)  # type: ignore[arg-type]


def plan_plateaus(segments: Sequence[Segment], driver: DriverModel) -> list[float]:
    """Plateau speed (m/s) of each segment in the greatest feasible plan (module docstring)."""
    n = len(segments)
    plateau = [s.speed_limit_mps for s in segments]
    lengths = [s.length_m for s in segments]
    # A stop at the end of segment i separates i from i+1: each sees speed 0 there.
    linked = [not segments[i].stop_at_end for i in range(n - 1)]

    def before(i: int) -> float:
        return plateau[i - 1] if i > 0 and linked[i - 1] else 0.0

    def after(i: int) -> float:
        return plateau[i + 1] if i < n - 1 and linked[i] else 0.0

    queue = deque(range(n))
    queued = [True] * n
    # Every update is a strict decrease to the largest feasible value; the cap
    # only guards against a pathological slow approach (never seen in tests).
    budget = 200 * n + 1000
    while queue:
        if budget == 0:
            # Not seen in tests; a plan left here may miss its length by a hair.
            log.warning("plan_plateaus: iteration budget exhausted for %d segments", n)
            break
        budget -= 1
        i = queue.popleft()
        queued[i] = False
        best = max_plateau_mps(before(i), after(i), lengths[i], plateau[i], driver)
        if best < plateau[i]:
            plateau[i] = best
            for nb in (i - 1, i + 1):
                if 0 <= nb < n and (linked[min(i, nb)]) and not queued[nb]:
                    queue.append(nb)
                    queued[nb] = True
    return plateau


def _merge_equal_limits(segments: Sequence[Segment]) -> list[tuple[float, float, bool, float]]:
    """Runs of consecutive segments with one limit and no stop: (length, limit, stop, dwell).

    Grade does not change how the profile is driven (the thesis's synthesis is
    grade-blind), so segments that differ only in grade are one stretch for
    planning; this also keeps a long road split into many short edges from
    being treated as many short, plateau-limited segments.
    """
    runs: list[tuple[float, float, bool, float]] = []
    for s in segments:
        if runs and not runs[-1][2] and runs[-1][1] == s.speed_limit_mps:
            length, limit, _, _ = runs[-1]
            runs[-1] = (length + s.length_m, limit, s.stop_at_end, s.dwell_s)
        else:
            runs.append((s.length_m, s.speed_limit_mps, s.stop_at_end, s.dwell_s))
    return runs


def _grade_breaks(segments: Sequence[Segment]) -> tuple[np.ndarray, np.ndarray]:
    breaks: list[float] = []
    values: list[float] = []
    start = 0.0
    for s in segments:
        if s.grade_profile:
            for offset_m, g in s.grade_profile:
                breaks.append(start + min(max(offset_m, 0.0), s.length_m))
                values.append(g)
        else:
            breaks.append(start)
            values.append(s.grade)
        start += s.length_m
    return np.asarray(breaks), np.asarray(values)


def synthesize_route(
    segments: Sequence[Segment],
    driver: DriverModel,
    *,
    dt_s: float = 0.1,
    grade_breaks_m: np.ndarray | None = None,
    grade_values: np.ndarray | None = None,
    sample_grade_breaks: bool = False,
) -> SpeedProfile:
    """Synthesize the speed profile of a route driven from rest to rest.

    Parameters
    ----------
    segments
        The route in driving order. The vehicle starts at rest at the start of
        the first and ends at rest at the end of the last.
    driver
        Peak acceleration and model constants.
    dt_s
        Sampling step in s (the profile's region boundaries do not depend on it).
    grade_breaks_m, grade_values
        Optional grade of the whole route, piecewise constant from each break (m from
        the route's start), replacing the segments' own grades: a caller that has the
        grade profile as arrays (the router) saves building it segment by segment.
    sample_grade_breaks
        Add a sample at every grade break (the grid is then uniform but for those
        points); see :meth:`~app.synthesis.trajectory.Trajectory.to_profile`.

    Returns
    -------
    SpeedProfile
        With ``meta`` holding ``stops`` (planned stops including the final
        one), ``dwell_s`` (total time standing) and ``plateau_mps`` per run.
    """
    if not segments:
        msg = "a route needs at least one segment"
        raise ValueError(msg)
    if not (math.isfinite(dt_s) and dt_s > 0):
        msg = f"dt_s must be a positive number, got {dt_s!r}"
        raise ValueError(msg)
    runs = _merge_equal_limits(segments)
    run_segments = [Segment(length, limit, stop_at_end=stop) for length, limit, stop, _ in runs]
    plateau = plan_plateaus(run_segments, driver)
    n = len(runs)
    traj = Trajectory()
    dwell_total = 0.0
    stops = 0
    for i, (length, _limit, stop, dwell) in enumerate(runs):
        p = plateau[i]
        linked_before = i > 0 and not runs[i - 1][2]
        linked_after = i < n - 1 and not stop
        v_in = min(plateau[i - 1], p) if linked_before else 0.0
        v_out = min(plateau[i + 1], p) if linked_after else 0.0
        traj.extend(_plateau_pieces(length, v_in, p, v_out, driver))
        if stop or i == n - 1:
            stops += 1
        if stop and dwell > 0:
            traj.hold(dwell)
            dwell_total += dwell
    if grade_breaks_m is None or grade_values is None:
        breaks, values = _grade_breaks(segments)
    else:
        breaks, values = np.asarray(grade_breaks_m), np.asarray(grade_values)
    meta = {
        "stops": stops,
        "dwell_s": dwell_total,
        "plateau_mps": plateau,
        "route_length_m": float(sum(s.length_m for s in segments)),
        "max_accel_mps2": driver.max_accel_mps2,
    }
    return traj.to_profile(
        dt_s,
        grade_breaks_m=breaks,
        grade_values=values,
        meta=meta,
        sample_grade_breaks=sample_grade_breaks,
    )


def synthesize_mode(
    distance_m: float,
    cruise_speed_mps: float,
    driver: DriverModel,
    *,
    dt_s: float = 0.1,
    grade: float = 0.0,
) -> SpeedProfile:
    """One stop-to-stop mode ``0 → cruise → 0`` over ``distance_m`` (plateau lowered if short)."""
    return synthesize_route([Segment(distance_m, cruise_speed_mps, grade=grade)], driver, dt_s=dt_s)
