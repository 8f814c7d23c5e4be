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
from app.synthesis.capping import TractionLimits, cap_trajectory
from app.synthesis.hill import (
    DriverModel,
    _distances,
    _Kinematics,
    _kinematics,
    _max_plateau,
    _transition_arrays,
)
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
    return _plan(
        [s.length_m for s in segments],
        [s.speed_limit_mps for s in segments],
        [s.stop_at_end for s in segments],
        _kinematics(driver),
    )


def _plan(
    lengths: list[float], limits: list[float], stops: list[bool], k: _Kinematics
) -> list[float]:
    """:func:`plan_plateaus` on plain lists: the work-queue fixed point."""
    n = len(lengths)
    plateau = list(limits)
    # A stop at the end of segment i separates i from i+1: each sees speed 0 there.
    linked = [not stops[i] for i in range(n - 1)]
    # The first look at every segment, vectorized: one whose limit fits between its
    # neighbours' limits (_max_plateau's own first test, by the same floats, with a
    # margin) is left alone until a neighbour is lowered; only the others are queued.
    # The work queue then finds the same greatest fixed point (most of a routed
    # batch's ~50 segments fit; the scalar first look was half of planning).
    lim = np.asarray(limits, dtype=np.float64)
    link = ~np.asarray(stops[:-1], dtype=bool)
    before = np.concatenate(([0.0], np.where(link, lim[:-1], 0.0)))
    after = np.concatenate((np.where(link, lim[1:], 0.0), [0.0]))
    length = np.asarray(lengths, dtype=np.float64)
    need = _distances(k, before, lim) + _distances(k, after, lim)
    queued = (need > length - 1e-9 * (1.0 + length)).tolist()
    queue = deque(i for i in range(n) if queued[i])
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
        before = plateau[i - 1] if i > 0 and linked[i - 1] else 0.0
        after = plateau[i + 1] if i < n - 1 and linked[i] else 0.0
        best = _max_plateau(k, before, after, lengths[i], plateau[i])
        if best < plateau[i]:
            plateau[i] = best
            if i > 0 and linked[i - 1] and not queued[i - 1]:
                queue.append(i - 1)
                queued[i - 1] = True
            if i < n - 1 and linked[i] and not queued[i + 1]:
                queue.append(i + 1)
                queued[i + 1] = True
    return plateau


def _merge_equal_limits(
    segments: Sequence[Segment],
) -> tuple[list[float], list[float], list[bool], list[float]]:
    """Runs of consecutive segments with one limit and no stop: lengths, limits, stops, dwells.

    Grade does not change how the profile is driven (the thesis's synthesis is
    grade-blind), so segments that differ only in grade are one stretch for
    planning; this also keeps a long road split into many short edges from
    being treated as many short, plateau-limited segments.
    """
    lengths: list[float] = []
    limits: list[float] = []
    stops: list[bool] = []
    dwells: list[float] = []
    for s in segments:
        if stops and not stops[-1] and limits[-1] == s.speed_limit_mps:
            lengths[-1] += s.length_m
            stops[-1] = s.stop_at_end
            dwells[-1] = s.dwell_s
        else:
            lengths.append(s.length_m)
            limits.append(s.speed_limit_mps)
            stops.append(s.stop_at_end)
            dwells.append(s.dwell_s)
    return lengths, limits, stops, dwells


def _run_pieces(
    length: np.ndarray,
    v_in: np.ndarray,
    plateau: np.ndarray,
    v_out: np.ndarray,
    dwell: np.ndarray,
    driver: DriverModel,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every run's mode ``v_in → plateau → v_out`` and dwell as pieces, all runs at once.

    Run ``i`` is pieces ``8i … 8i+7``: R1–R3 (:func:`~app.synthesis.hill.accel_pieces`
    of ``plateau − v_in``), the cruise, R5–R7 (:func:`~app.synthesis.hill.decel_pieces`
    of ``plateau − v_out``) and the dwell, by the same arithmetic as those functions;
    the cruise covers what :func:`~app.synthesis.hill.transition_distance_m` leaves of
    the length. Pieces of no duration are for :meth:`Trajectory.extend_arrays` to drop.
    Returns (duration, start acceleration, jerk).
    """
    n, jerk = driver.taper_ratio, driver.peak_jerk_mps3
    r = length.size
    # Both halves at once: the speed-up from v_in, then the slow-down to v_out.
    peak, t1, t2, t3, dist = _transition_arrays(
        _kinematics(driver), np.concatenate((v_in, v_out)), np.concatenate((plateau, plateau))
    )
    with np.errstate(invalid="ignore"):  # the trapezoid's J = ∞ times pieces of no duration
        cruise_m = length - dist[:r] - dist[r:]
        cruise = (cruise_m > 0.0) & (plateau > 0.0)
        pu, pd = peak[:r], peak[r:]
        zero = np.zeros(r)
        t_cruise = np.where(cruise, cruise_m / np.where(cruise, plateau, 1.0), 0.0)
        dur = np.array((t1[:r], t2[:r], t3[:r], t_cruise, t3[r:], t2[r:], t1[r:], dwell))
        # The slow-down is the time mirror of a speed-up: (τ, a0, j) → (τ, −(a0 + j·τ), j).
        acc = np.array(
            (zero, pu, pu, zero, -(pd + (-n * jerk) * t3[r:]), -(pd + 0.0 * t2[r:]),
             -(0.0 + jerk * t1[r:]), zero)
        )  # fmt: skip
    jrk = np.array([jerk, 0.0, -n * jerk, 0.0, -n * jerk, 0.0, jerk, 0.0])
    return dur.T.ravel(), acc.T.ravel(), np.tile(jrk, r)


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
    restart_grid_at_stops: bool = False,
    thin_steady_pieces: bool = False,
    traction: TractionLimits | None = None,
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
    restart_grid_at_stops
        Restart the sample grid when the vehicle leaves each stop (after its dwell), so
        that every stop-to-stop section is sampled exactly as if synthesized on its own
        (the plan of one section never depends on another: each starts and ends at
        rest). ``meta["section_start_s"]`` then holds the sections' start times.
    thin_steady_pieces
        Sample cruises and dwells only at their ends (and grade breaks): the same
        step-wise energies from a third of the samples, for the router
        (:meth:`~app.synthesis.trajectory.Trajectory.sample`).
    traction
        The vehicle's :class:`~app.synthesis.capping.TractionLimits`: the driver's wish is
        capped by what the vehicle can deliver (:func:`~app.synthesis.capping.cap_trajectory`).
        Without, the profile is the Calibrated Hill Model's wish alone (the thesis's).

    Returns
    -------
    SpeedProfile
        With ``meta`` holding ``stops`` (planned stops including the final
        one), ``dwell_s`` (total time standing) and ``plateau_mps`` per run; with
        ``traction`` also ``limited_s`` (time driven at the vehicle's limit), ``delay_s``
        (time lost to it) and ``stalls`` (``(x_m, grade)`` of each stop-to-stop part the
        vehicle cannot drive, a grade beyond what it can hold: such a part is the wish).
    """
    if not segments:
        msg = "a route needs at least one segment"
        raise ValueError(msg)
    lengths, limits, stops, dwells = _merge_equal_limits(segments)
    if grade_breaks_m is None or grade_values is None:
        grade_breaks_m, grade_values = _grade_breaks(segments)
    return synthesize_runs(
        lengths, limits, stops, dwells, driver, dt_s=dt_s, grade_breaks_m=grade_breaks_m,
        grade_values=grade_values, sample_grade_breaks=sample_grade_breaks,
        restart_grid_at_stops=restart_grid_at_stops, thin_steady_pieces=thin_steady_pieces,
        traction=traction,
    )  # fmt: skip


def synthesize_runs(
    lengths: list[float],
    limits: list[float],
    stops: list[bool],
    dwells: list[float],
    driver: DriverModel,
    *,
    dt_s: float,
    grade_breaks_m: np.ndarray,
    grade_values: np.ndarray,
    sample_grade_breaks: bool = False,
    restart_grid_at_stops: bool = False,
    thin_steady_pieces: bool = False,
    traction: TractionLimits | None = None,
) -> SpeedProfile:
    """:func:`synthesize_route` of segments already merged into runs (one limit and no
    stop inside each, as :func:`_merge_equal_limits` gives them), as plain lists: the
    router plans its batches as such runs (``app.routing.path_plan.plan_runs``) and needs no
    :class:`Segment` objects. The grade is the arrays', the options
    :func:`synthesize_route`'s.
    """
    if not (math.isfinite(dt_s) and dt_s > 0):
        msg = f"dt_s must be a positive number, got {dt_s!r}"
        raise ValueError(msg)
    plateau = _plan(lengths, limits, stops, _kinematics(driver))
    p = np.array(plateau)
    stop = np.array(stops)
    # Speeds at the run boundaries: the lower plateau of the two, 0 at a stop and the ends.
    v_link = np.where(stop[:-1], 0.0, np.minimum(p[:-1], p[1:]))
    v_in = np.concatenate(([0.0], v_link))
    v_out = np.concatenate((v_link, [0.0]))
    dwell = np.where(stop, np.array(dwells), 0.0)
    traj = Trajectory()
    pieces = _run_pieces(np.array(lengths), v_in, p, v_out, dwell, driver)
    traj.extend_arrays(*pieces)
    cap_meta: dict = {}
    # Run i is pieces 8i … 8i+7 (dwell last): the time at which each run ends.
    run_end_s = np.cumsum(pieces[0].reshape(-1, 8).sum(axis=1))
    if traction is not None:
        traj, report, kept_end_s = cap_trajectory(
            traj, grade_breaks_m, grade_values, traction, driver.max_accel_mps2
        )
        # The runs' ends in the capped trajectory: each at the end of its last kept piece.
        kept = np.cumsum(pieces[0] > 0.0).reshape(-1, 8)[:, -1]
        run_end_s = np.concatenate(([0.0], kept_end_s))[kept]
        cap_meta = {
            "limited_s": report.limited_s,
            "delay_s": report.delay_s,
            "stalls": list(zip(report.stall_x_m.tolist(), report.stall_grade.tolist(),
                               strict=True)),
            "limited_intervals_s": np.column_stack((report.limited_t0_s, report.limited_t1_s)),
        }  # fmt: skip
    restart = restart_x = None
    if restart_grid_at_stops:
        # A section starts where a stopping run ends.
        restart = run_end_s[:-1][stop[:-1]]
        restart_x = np.cumsum(lengths)[:-1][stop[:-1]]
    dwell_total = float(sum(d for d, s in zip(dwells, stops, strict=True) if s and d > 0))
    stops_n = sum(stops) + (0 if stops[-1] else 1)
    meta = {
        "stops": stops_n,
        "dwell_s": dwell_total,
        "plateau_mps": plateau,
        "route_length_m": float(sum(lengths)),
        "max_accel_mps2": driver.max_accel_mps2,
        **cap_meta,
    }
    if restart is not None:
        meta["section_start_s"] = np.concatenate(([0.0], restart))
    return traj.to_profile(
        dt_s,
        grade_breaks_m=np.asarray(grade_breaks_m),
        grade_values=np.asarray(grade_values),
        meta=meta,
        sample_grade_breaks=sample_grade_breaks,
        restart_t_s=restart,
        restart_x_m=restart_x,
        thin_steady_pieces=thin_steady_pieces,
    )


def synthesize_mode(
    distance_m: float,
    cruise_speed_mps: float,
    driver: DriverModel,
    *,
    dt_s: float = 0.1,
    grade: float = 0.0,
    traction: TractionLimits | None = None,
) -> SpeedProfile:
    """One stop-to-stop mode ``0 → cruise → 0`` over ``distance_m`` (plateau lowered if short)."""
    return synthesize_route(
        [Segment(distance_m, cruise_speed_mps, grade=grade)], driver, dt_s=dt_s, traction=traction
    )
