"""One call from a :class:`~app.profile.SpeedProfile` to every energy figure."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from app.energy.powertrain import PowertrainTrace, run_powertrain
from app.energy.predictive import powertrain_coefficient
from app.energy.tractive import Steps, TractiveEnergy, tractive_energy, tractive_power_w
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
    """Whether the trace is within the motor's envelope and the battery's power, and if
    not, where it first fails and for how long (in seconds, not steps: a router's
    profile samples its cruises at their ends only)."""
    bad = trace.over_motor | trace.over_battery
    if not np.any(bad):
        return True, ""
    dt = steps.dt_s
    t_start = t0_s + np.cumsum(dt) - dt
    parts = []
    if np.any(trace.over_motor):
        i = int(np.argmax(trace.over_motor))
        parts.append(
            f"beyond the motor's torque/power envelope for {dt[trace.over_motor].sum():.1f} s, "
            f"first at t = {t_start[i]:.1f} s ({steps.v_mps[i] * 3.6:.1f} km/h, "
            f"{trace.motor_mech_w[i] / 1000:.1f} kW needed)"
        )
    if np.any(trace.over_battery):
        i = int(np.argmax(trace.over_battery))
        parts.append(
            f"beyond the battery's discharge power for {dt[trace.over_battery].sum():.1f} s, "
            f"first at t = {t_start[i]:.1f} s ({trace.terminal_w[i] / 1000:.1f} kW needed)"
        )
    return False, "the vehicle cannot follow this trace: " + "; ".join(parts)


def _powertrain(steps: Steps, wheel_w: FloatArray, vehicle: Vehicle) -> PowertrainTrace:
    """The backward-facing powertrain over a profile's steps, given their wheel power."""
    force = np.divide(wheel_w, steps.v_mps, out=np.zeros_like(wheel_w), where=steps.v_mps > 0)
    return run_powertrain(steps.v_mps, force, vehicle)


def _running(x: FloatArray) -> FloatArray:
    return np.concatenate(([0.0], np.cumsum(x)))


@dataclass(frozen=True)
class RunningTotals:
    """Running sums over a profile's steps of the figures :func:`evaluate` adds up.

    Entry ``i`` of each array is the sum over the steps before sample ``i``, so the
    figures of any stretch between two samples (a stop-to-stop section of a batch of
    sections synthesized together) are two look-ups, and those of a route made of
    such stretches are sums over them: the router prices its returned routes this
    way rather than joining and evaluating each route's profile (every figure is a
    sum of per-step terms: the powertrain has no state but the state of charge, which
    only :func:`evaluate` reports).
    """

    terminal_j: FloatArray
    tractive_net_j: FloatArray
    infeasible_steps: NDArray[np.int64]
    steps: Steps = field(repr=False)
    trace: PowertrainTrace = field(repr=False)

    @classmethod
    def of(cls, profile: SpeedProfile, vehicle: Vehicle) -> RunningTotals:
        steps = Steps.from_profile(profile)
        wheel_w = tractive_power_w(steps.v_mps, steps.a_mps2, steps.grade, vehicle.glider)
        trace = _powertrain(steps, wheel_w, vehicle)
        bad = trace.over_motor | trace.over_battery
        return cls(
            terminal_j=_running(trace.terminal_w * steps.dt_s),
            tractive_net_j=_running(wheel_w * steps.dt_s),
            infeasible_steps=np.concatenate(([0], np.cumsum(bad, dtype=np.int64))),
            steps=steps,
            trace=trace,
        )


def stretch_totals(
    stretches: list[tuple[RunningTotals, int, int]],
) -> tuple[float, float, bool, str]:
    """(terminal J, net tractive J, feasible, message) of the profile made of the
    stretches ``(totals, i0, i1)`` in order: samples ``i0 … i1`` of each, each stretch
    ending where the next begins (at rest). The same figures as :func:`evaluate` of
    that joined profile (``terminal_j``, ``tractive.net_j``, ``feasible``, ``message``)."""
    terminal = sum(float(r.terminal_j[i1] - r.terminal_j[i0]) for r, i0, i1 in stretches)
    tractive = sum(float(r.tractive_net_j[i1] - r.tractive_net_j[i0]) for r, i0, i1 in stretches)
    if all(r.infeasible_steps[i1] == r.infeasible_steps[i0] for r, i0, i1 in stretches):
        return terminal, tractive, True, ""

    # Rare: the steps of the joined profile, for the message of the first failure.
    def cat(of, cls):
        return cls(**{
            f: np.concatenate([getattr(of(r), f)[i0:i1] for r, i0, i1 in stretches])
            for f in cls.__dataclass_fields__
        })  # fmt: skip

    steps = cat(lambda r: r.steps, Steps)
    trace = cat(lambda r: r.trace, PowertrainTrace)
    feasible, message = _feasibility(steps, trace, 0.0)
    return terminal, tractive, feasible, message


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
    trace = _powertrain(steps, wheel_w, vehicle)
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
