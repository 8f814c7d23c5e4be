"""The constrained problem of thesis §1.7: a mode with a prescribed distance *and* duration.

Given a stop-to-stop distance, a duration and a peak acceleration, find the
cruise speed of the ``0 → vc → 0`` mode that covers the distance in exactly
that time. A brisker driver reaches the same average speed with a lower
cruise speed (thesis: 72.4 / 53.1 / 49.9 km/h at 1.5 / 2.5 / 3.5 m/s² over
398.66 m in 35.482 s).
"""

from __future__ import annotations

import math

from scipy.optimize import brentq

from app.synthesis.hill import DriverModel, critical_distance_m, transition_duration_s


class UnreachableDurationError(ValueError):
    """The requested duration is shorter than the fastest mode allowed.

    Attributes
    ----------
    min_duration_s
        The shortest achievable duration in s.
    """

    def __init__(self, duration_s: float, min_duration_s: float, reason: str) -> None:
        self.duration_s = duration_s
        self.min_duration_s = min_duration_s
        msg = (
            f"duration {duration_s:.3f} s is not reachable: the shortest achievable is "
            f"{min_duration_s:.3f} s ({reason})"
        )
        super().__init__(msg)


def mode_duration_s(distance_m: float, cruise_speed_mps: float, driver: DriverModel) -> float:
    """Duration of the ``0 → vc → 0`` mode over ``distance_m`` that reaches ``vc``.

    Valid for ``critical_distance_m(vc) ≤ distance_m``.
    """
    t_ramp = transition_duration_s(0.0, cruise_speed_mps, driver)
    cruise_m = distance_m - critical_distance_m(cruise_speed_mps, driver)
    return 2.0 * t_ramp + max(cruise_m, 0.0) / cruise_speed_mps


def critical_speed_mps(distance_m: float, driver: DriverModel) -> float:
    """Cruise speed whose ``0 → vc → 0`` critical distance equals ``distance_m``."""
    if distance_m <= 0:
        return 0.0
    hi = 1.0
    while critical_distance_m(hi, driver) < distance_m:
        hi *= 2.0
    return float(brentq(lambda v: critical_distance_m(v, driver) - distance_m, 0.0, hi, xtol=1e-12))


def solve_cruise_speed(
    distance_m: float,
    duration_s: float,
    driver: DriverModel,
    *,
    max_cruise_mps: float = math.inf,
) -> float:
    """Cruise speed (m/s) of the ``0 → vc → 0`` mode covering ``distance_m`` in ``duration_s``.

    Parameters
    ----------
    distance_m
        Stop-to-stop distance in m (> 0).
    duration_s
        Prescribed duration in s.
    driver
        Peak acceleration and model constants.
    max_cruise_mps
        Upper bound on the cruise speed (a speed limit), in m/s.

    Raises
    ------
    UnreachableDurationError
        If even the fastest allowed mode (cruise at the critical speed or the
        bound, whichever is lower) takes longer than ``duration_s``; the
        error carries that minimum.
    """
    if not (math.isfinite(distance_m) and distance_m > 0):
        msg = f"distance_m must be positive, got {distance_m!r}"
        raise ValueError(msg)
    if not (math.isfinite(duration_s) and duration_s > 0):
        msg = f"duration_s must be positive, got {duration_s!r}"
        raise ValueError(msg)
    v_crit = critical_speed_mps(distance_m, driver)
    v_top = min(v_crit, max_cruise_mps)
    t_min = mode_duration_s(distance_m, v_top, driver)
    if duration_s < t_min - 1e-9:
        reason = (
            "the speed limit caps the cruise speed"
            if max_cruise_mps < v_crit
            else f"the mode has no cruise at {v_top * 3.6:.2f} km/h, its critical speed"
        )
        raise UnreachableDurationError(duration_s, t_min, reason)
    if duration_s <= t_min:
        return v_top
    # Duration decreases strictly with the cruise speed on (0, v_top]; it grows
    # without bound as vc → 0, so a bracket [lo, v_top] always exists.
    lo = min(v_top, distance_m / duration_s)
    while mode_duration_s(distance_m, lo, driver) < duration_s:
        lo *= 0.5
    return float(
        brentq(lambda v: mode_duration_s(distance_m, v, driver) - duration_s, lo, v_top, xtol=1e-12)
    )
