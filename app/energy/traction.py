"""A vehicle's traction limits for the synthesis, from its full powertrain model.

:func:`traction_limits` tabulates the largest tractive force at the wheels the
powertrain can deliver at each speed: within the motor's torque and power envelope
(with the final drive's loss) and within the battery's discharge power (with the
motor's losses, the accessory load and, for a resistance battery, the most power its
terminals can give, ``V²/4R``). The oracle is :func:`~app.energy.powertrain.run_powertrain`
itself, bisected on the force at every speed, so a profile capped by this table is
one the full model finds feasible.
"""

from __future__ import annotations

import functools

import numpy as np

from app.energy.powertrain import run_powertrain
from app.energy.vehicle import Vehicle
from app.synthesis.capping import FORCE_MARGIN, TractionLimits

SPEED_STEP_MPS = 0.05
TOP_SPEED_MPS = 70.0
_STANDSTILL_MPS = 1e-3
"""The force "at 0 m/s" is the limit just above it (the powertrain checks nothing at rest)."""


@functools.lru_cache(maxsize=32)
def traction_limits(vehicle: Vehicle) -> TractionLimits:
    """The :class:`~app.synthesis.capping.TractionLimits` of ``vehicle`` (module docstring),
    computed once per vehicle and process (vehicles are frozen, hashable data)."""
    v = np.arange(0.0, TOP_SPEED_MPS + SPEED_STEP_MPS / 2, SPEED_STEP_MPS)
    v_eval = np.maximum(v, _STANDSTILL_MPS)
    gl = vehicle.glider
    torque_force_n = vehicle.motor.max_torque_nm * vehicle.final_drive_ratio / gl.wheel_radius_m
    lo = np.zeros(v.size)
    hi = np.full(v.size, 2.0 * torque_force_n)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        trace = run_powertrain(v_eval, mid, vehicle)
        ok = ~(trace.over_motor | trace.over_battery)
        lo = np.where(ok, mid, lo)
        hi = np.where(ok, hi, mid)
    return TractionLimits(
        speed_step_mps=SPEED_STEP_MPS,
        max_force_n=lo * FORCE_MARGIN,
        mass_kg=gl.mass_kg,
        inertial_mass_kg=gl.inertial_mass_kg,
        c0_n=gl.c0_n,
        c1_n_per_mps=gl.c1_n_per_mps,
        c2_n_per_mps2=gl.c2_n_per_mps2,
        name=vehicle.name,
    )
