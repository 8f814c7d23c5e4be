"""Predictive terminal energy (thesis §2.7, Eq. 2-21/2-22; MODEL.md §4).

Only the glider is needed: the traction energy at the battery terminals is
predicted from the tractive power ``P`` with a conditional powertrain
coefficient chosen by the vehicle's state:

``c = 1/η_state`` while propelling (P > 0), ``c = η_state`` while regenerating (P < 0),

with ``η_accel`` when ``a > +deadband``, ``η_decel`` when ``a < −deadband`` and
``η_cruise(v)`` (linear in speed) in between. The dead band (``accel_deadband_mps2``
in the vehicle file, 0.05 m/s² by default) keeps the quantization noise of 1 Hz
measured cycles (±0.04–0.1 m/s² steps while "cruising") from being charged at
the acceleration efficiency; synthesized profiles have exactly zero acceleration
while cruising, so for them it only matters in the first and last ~0.1 s of a
jerk-limited transition. The accessory load is *not* included: it is reported
separately and added to route totals.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.energy.tractive import tractive_power_w
from app.energy.vehicle import Predictive, Vehicle

FloatArray = NDArray[np.float64]

STATE_DECEL, STATE_CRUISE, STATE_ACCEL = -1, 0, 1


def vehicle_state(a_mps2: ArrayLike, deadband_mps2: float) -> NDArray[np.int8]:
    """−1 decelerating, 0 cruising, +1 accelerating (sign beyond the dead band)."""
    a = np.asarray(a_mps2, dtype=np.float64)
    return (np.where(a > deadband_mps2, 1, 0) - np.where(a < -deadband_mps2, 1, 0)).astype(np.int8)


def eta_cruise(v_mps: ArrayLike, coeffs: Predictive) -> FloatArray:
    """Cruise powertrain efficiency ``η_cruise(v)`` (linear in m/s, clipped to its bounds)."""
    v = np.asarray(v_mps, dtype=np.float64)
    eta = coeffs.cruise_intercept + coeffs.cruise_slope_per_mps * v
    return np.clip(eta, coeffs.cruise_min, coeffs.cruise_max)


def powertrain_coefficient(
    tractive_w: ArrayLike, v_mps: ArrayLike, a_mps2: ArrayLike, coeffs: Predictive
) -> FloatArray:
    """The conditional powertrain coefficient ``c`` (thesis Eq. 2-22), dimensionless."""
    p = np.asarray(tractive_w, dtype=np.float64)
    state = vehicle_state(a_mps2, coeffs.accel_deadband_mps2)
    eta = np.where(
        state > 0,
        coeffs.eta_accel,
        np.where(state < 0, coeffs.eta_decel, eta_cruise(v_mps, coeffs)),
    )
    return np.where(p > 0, 1.0 / eta, eta)


def predictive_power_w(
    v_mps: ArrayLike,
    a_mps2: ArrayLike,
    grade: ArrayLike,
    vehicle: Vehicle,
    *,
    coeffs: Predictive | None = None,
) -> FloatArray:
    """Predicted traction power at the battery terminals, W, for arrays of any shape.

    Vectorized over its (broadcastable) inputs, so the cruise power of thousands
    of edges is one call: ``predictive_power_w(v_limit_mps, 0.0, grade, vehicle)``;
    multiply by ``length_m / v_mps`` for the edge energy in J. Accessory load
    excluded. ``coeffs`` overrides the vehicle's own coefficients (to test one
    vehicle's coefficients on another).
    """
    c = vehicle.predictive if coeffs is None else coeffs
    v, a, g = np.broadcast_arrays(
        np.asarray(v_mps, dtype=np.float64),
        np.asarray(a_mps2, dtype=np.float64),
        np.asarray(grade, dtype=np.float64),
    )
    p = tractive_power_w(v, a, g, vehicle.glider)
    return p * powertrain_coefficient(p, v, a, c)
