"""One call from a :class:`~app.profile.SpeedProfile` to every energy figure."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from app.energy.powertrain import PowertrainTrace, run_powertrain
from app.energy.predictive import powertrain_coefficient
from app.energy.tractive import Steps, TractiveEnergy, tractive_energy
from app.energy.vehicle import Predictive, Vehicle
from app.profile import SpeedProfile

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class EnergyResult:
    """Energies in J over a profile.

    ``terminal_j`` is the full model at the battery terminals *including* the
    accessory load; ``predictive_j`` is traction only, so ``predictive_j +
    accessory_j`` is its counterpart (``predicted_total_j``). ``feasible`` is
    False when the vehicle cannot follow the trace (beyond its motor envelope or
    battery power); the energies are then those the trace would need and
    ``message`` says where it fails.
    """

    distance_m: float
    time_s: float
    tractive: TractiveEnergy
    terminal_j: float
    internal_j: float
    predictive_j: float
    accessory_j: float
    friction_brake_j: float
    soc_start: float
    soc_end: float
    feasible: bool
    message: str
    steps: Steps = field(repr=False, compare=False)
    trace: PowertrainTrace = field(repr=False, compare=False)
    predictive_w: FloatArray = field(repr=False, compare=False)
    soc: FloatArray = field(repr=False, compare=False)

    @property
    def predicted_total_j(self) -> float:
        """Predictive traction energy plus the accessory energy, J (what routes are ranked by)."""
        return self.predictive_j + self.accessory_j

    @property
    def traction_terminal_j(self) -> float:
        """Full-model terminal energy without the accessory load, J."""
        return self.terminal_j - self.accessory_j


def _feasibility(steps: Steps, trace: PowertrainTrace, t0_s: float) -> tuple[bool, str]:
    bad = trace.over_motor | trace.over_battery
    if not np.any(bad):
        return True, ""
    t_end = t0_s + np.cumsum(steps.dt_s)
    parts = []
    if np.any(trace.over_motor):
        i = int(np.argmax(trace.over_motor))
        parts.append(
            f"beyond the motor's torque/power envelope in {int(trace.over_motor.sum())} step(s), "
            f"first at t = {t_end[i]:.1f} s ({steps.v_mps[i] * 3.6:.1f} km/h, "
            f"{trace.motor_mech_w[i] / 1000:.1f} kW needed)"
        )
    if np.any(trace.over_battery):
        i = int(np.argmax(trace.over_battery))
        parts.append(
            f"beyond the battery's discharge power in {int(trace.over_battery.sum())} step(s), "
            f"first at t = {t_end[i]:.1f} s ({trace.terminal_w[i] / 1000:.1f} kW needed)"
        )
    return False, "the vehicle cannot follow this trace: " + "; ".join(parts)


def evaluate(
    profile: SpeedProfile, vehicle: Vehicle, *, coeffs: Predictive | None = None
) -> EnergyResult:
    """Tractive, full-powertrain and predictive energy of ``profile`` for ``vehicle``.

    Parameters
    ----------
    profile
        Any speed profile (synthesized or measured), SI units.
    vehicle
        A catalogue vehicle (:func:`app.energy.load_vehicle`).
    coeffs
        Optional predictive coefficients replacing the vehicle's own.
    """
    steps = Steps.from_profile(profile)
    tract, wheel_w = tractive_energy(steps, vehicle.glider)
    force = np.divide(wheel_w, steps.v_mps, out=np.zeros_like(wheel_w), where=steps.v_mps > 0)
    trace = run_powertrain(steps.v_mps, force, vehicle)
    c = vehicle.predictive if coeffs is None else coeffs
    pred_w = wheel_w * powertrain_coefficient(wheel_w, steps.v_mps, steps.a_mps2, c)
    dt = steps.dt_s
    internal_steps = trace.internal_w * dt
    bat = vehicle.battery
    soc = bat.soc_start - np.concatenate(([0.0], np.cumsum(internal_steps))) / bat.capacity_j
    feasible, message = _feasibility(steps, trace, float(profile.t_s[0]))
    return EnergyResult(
        distance_m=profile.distance_m,
        time_s=profile.duration_s,
        tractive=tract,
        terminal_j=float(np.einsum("i,i->", trace.terminal_w, dt)),
        internal_j=float(internal_steps.sum()),
        predictive_j=float(np.einsum("i,i->", pred_w, dt)),
        accessory_j=vehicle.accessory_w * profile.duration_s,
        friction_brake_j=float(np.einsum("i,i->", trace.friction_brake_w, dt)),
        soc_start=bat.soc_start,
        soc_end=float(soc[-1]),
        feasible=feasible,
        message=message,
        steps=steps,
        trace=trace,
        predictive_w=pred_w,
        soc=soc,
    )
