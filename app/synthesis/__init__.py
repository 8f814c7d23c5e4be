"""Speed synthesis: the Calibrated Hill Model (thesis ch. 1, docs/model.md §1).

Public entry points:

* :class:`DriverModel` — the driver (peak acceleration) and the model's constants;
* :class:`Segment` and :func:`synthesize_route` — a route plan into one
  :class:`~app.profile.SpeedProfile` from rest to rest;
* :func:`synthesize_mode` — a single stop-to-stop mode;
* :func:`solve_cruise_speed` — the constrained distance-and-duration problem.
"""

from app.synthesis.constrained import (
    UnreachableDurationError,
    critical_speed_mps,
    mode_duration_s,
    solve_cruise_speed,
)
from app.synthesis.hill import (
    DriverModel,
    accel_pieces,
    critical_distance_m,
    decel_pieces,
    max_plateau_mps,
    transition_distance_m,
    transition_duration_s,
)
from app.synthesis.route_profile import (
    Segment,
    plan_plateaus,
    synthesize_mode,
    synthesize_route,
    synthesize_runs,
)
from app.synthesis.trajectory import Trajectory, refill_grid

__all__ = [
    "DriverModel",
    "Segment",
    "Trajectory",
    "UnreachableDurationError",
    "accel_pieces",
    "critical_distance_m",
    "critical_speed_mps",
    "decel_pieces",
    "max_plateau_mps",
    "mode_duration_s",
    "plan_plateaus",
    "refill_grid",
    "solve_cruise_speed",
    "synthesize_mode",
    "synthesize_route",
    "synthesize_runs",
    "transition_distance_m",
    "transition_duration_s",
]
