"""Powertrain efficiencies by driving state, as the thesis reports them (§2.7, Appendix A).

Efficiencies are traction-only (accessory load removed from the terminal energy),
so that ``predictive + accessory`` stays the counterpart of the full model's
terminal energy:

* acceleration: wheel energy / terminal energy over the accelerating steps;
* deceleration (regeneration): terminal energy / wheel energy over the
  decelerating steps (both negative: recovered over available);
* cruise: steady-speed wheel power / terminal power.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.energy.evaluate import EnergyResult, evaluate
from app.energy.powertrain import run_powertrain
from app.energy.predictive import STATE_ACCEL, STATE_DECEL, vehicle_state
from app.energy.tractive import tractive_forces
from app.energy.vehicle import Vehicle
from app.profile import SpeedProfile
from app.synthesis import DriverModel, critical_distance_m, synthesize_mode

KPH = 1 / 3.6

MATRIX_ACCELS_MPS2 = (1.5, 2.5, 3.5)
MATRIX_SPEEDS_KPH = (40, 50, 60, 70, 80, 90, 100, 110)
MATRIX_CRUISE_S = 5.0
"""The thesis's matrix of test modes (§2.7): 3 accelerations × 8 speeds, 5 s of cruise."""


@dataclass(frozen=True)
class ModeEfficiency:
    accel_mps2: float
    cruise_kph: float
    accel: float
    decel: float
    result: EnergyResult


def state_efficiencies(result: EnergyResult, vehicle: Vehicle) -> tuple[float, float]:
    """(acceleration, deceleration) traction efficiencies of an evaluated profile."""
    st = vehicle_state(result.steps.a_mps2, vehicle.predictive.accel_deadband_mps2)
    dt = result.steps.dt_s
    wheel = result.trace.wheel_w * dt
    term = (result.trace.terminal_w - vehicle.accessory_w) * dt
    acc, dec = st == STATE_ACCEL, st == STATE_DECEL
    eta_acc = wheel[acc].sum() / term[acc].sum() if np.any(acc) else np.nan
    eta_dec = term[dec].sum() / wheel[dec].sum() if np.any(dec) else np.nan
    return float(eta_acc), float(eta_dec)


def matrix_mode(accel_mps2: float, cruise_kph: float, dt_s: float = 0.1) -> SpeedProfile:
    """A thesis test mode: 0 → cruise → 0 with 5 s at the cruise speed."""
    drv = DriverModel(accel_mps2)
    vc = cruise_kph * KPH
    d = critical_distance_m(vc, drv) + MATRIX_CRUISE_S * vc
    return synthesize_mode(d, vc, drv, dt_s=dt_s)


def mode_matrix(vehicle: Vehicle, modes: list[SpeedProfile] | None = None) -> list[ModeEfficiency]:
    """Acceleration and deceleration efficiencies over the thesis's mode matrix."""
    keys = [(a, s) for a in MATRIX_ACCELS_MPS2 for s in MATRIX_SPEEDS_KPH]
    modes = modes or [matrix_mode(a, s) for a, s in keys]
    out = []
    for (a, s), prof in zip(keys, modes, strict=True):
        res = evaluate(prof, vehicle)
        ea, ed = state_efficiencies(res, vehicle)
        out.append(ModeEfficiency(a, s, ea, ed, res))
    return out


def cruise_efficiency(vehicle: Vehicle, v_mps: np.ndarray, grade: float = 0.0) -> np.ndarray:
    """Steady-speed traction efficiency (wheel power / terminal power without accessory)."""
    v = np.asarray(v_mps, dtype=np.float64)
    f = tractive_forces(v, np.zeros_like(v), np.full_like(v, grade), vehicle.glider).total_n
    tr = run_powertrain(v, f, vehicle)
    return (f * v) / (tr.terminal_w - vehicle.accessory_w)


def fit_cruise_line(
    vehicle: Vehicle, speeds_kph: np.ndarray | None = None
) -> tuple[float, float, np.ndarray]:
    """Least-squares line ``η = b0 + b1·v`` (v in m/s) to the full model's cruise efficiency.

    Returns (intercept, slope per m/s, residuals at the fitted speeds).
    """
    s = np.arange(10, 121, 5.0) if speeds_kph is None else np.asarray(speeds_kph, float)
    v = s * KPH
    eta = cruise_efficiency(vehicle, v)
    slope, intercept = np.polyfit(v, eta, 1)
    return float(intercept), float(slope), eta - (intercept + slope * v)
