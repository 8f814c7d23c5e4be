"""One call from a :class:`~app.profile.SpeedProfile` to every energy figure."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from app.energy.battery import SocTrace, soc_along
from app.energy.powertrain import PowertrainTrace, run_powertrain
from app.energy.predictive import predictive_traction_w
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
    ``message`` says where it fails. ``soc`` (per sample, a fraction of the usable
    window) starts at the vehicle file's ``soc_start``
    (:func:`~app.energy.battery.soc_along`).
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
    over = (trace.over_motor, trace.over_battery)
    if not (np.any(over[0]) or np.any(over[1])):
        return True, ""
    dt = steps.dt_s
    t_start = t0_s + np.cumsum(dt) - dt
    failures = []
    for bad in over:
        i = int(np.argmax(bad))
        failures.append(_failure(float(dt[bad].sum()), float(t_start[i]), steps, trace, i)
                        if bad[i] else None)  # fmt: skip
    return False, _infeasible_message(*failures)


def _failure(seconds: float, t_s: float, steps: Steps, trace: PowertrainTrace, i: int) -> dict:
    """One limit's failure: seconds beyond it, and the time, speed and powers of the first
    step beyond it (step ``i``)."""
    return {"seconds": seconds, "t_s": t_s, "kph": float(steps.v_mps[i]) * 3.6,
            "mech_kw": float(trace.motor_mech_w[i]) / 1000,
            "terminal_kw": float(trace.terminal_w[i]) / 1000}  # fmt: skip


def _infeasible_message(motor: dict | None, battery: dict | None) -> str:
    """The message of an infeasible trace, from its motor and battery :func:`_failure`."""
    parts = []
    if motor is not None:
        parts.append(
            f"beyond the motor's torque/power envelope for {motor['seconds']:.1f} s, "
            f"first at t = {motor['t_s']:.1f} s ({motor['kph']:.1f} km/h, "
            f"{motor['mech_kw']:.1f} kW needed)"
        )
    if battery is not None:
        parts.append(
            f"beyond the battery's discharge power for {battery['seconds']:.1f} s, "
            f"first at t = {battery['t_s']:.1f} s ({battery['terminal_kw']:.1f} kW needed)"
        )
    return "the vehicle cannot follow this trace: " + "; ".join(parts)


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
    elapsed_s: FloatArray
    over_motor_s: FloatArray
    over_battery_s: FloatArray
    steps: Steps = field(repr=False)
    trace: PowertrainTrace = field(repr=False)

    @classmethod
    def of(
        cls, profile: SpeedProfile, vehicle: Vehicle, steps: Steps | None = None, *,
        used: NDArray[np.intp] | None = None,
    ) -> RunningTotals:  # fmt: skip
        """``steps``: the profile's :meth:`Steps.from_profile`, if the caller has it.
        ``used``: the only steps whose figures are wanted (indices, ascending); the
        others count as zero, so only stretches made of used steps are right."""
        steps = Steps.from_profile(profile) if steps is None else steps
        part = steps if used is None else Steps(
            *(getattr(steps, f)[used] for f in ("dt_s", "v_mps", "a_mps2", "grade")))  # fmt: skip
        wheel_w = tractive_power_w(part.v_mps, part.a_mps2, part.grade, vehicle.glider)
        trace = _powertrain(part, wheel_w, vehicle)
        if used is not None:
            trace = _scatter(trace, used, steps.dt_s.size)
            wheel_w = _scatter_one(wheel_w, used, steps.dt_s.size)
        dt = steps.dt_s
        return cls(
            terminal_j=_running(trace.terminal_w * dt),
            tractive_net_j=_running(wheel_w * dt),
            elapsed_s=_running(dt),
            over_motor_s=_running(np.where(trace.over_motor, dt, 0.0)),
            over_battery_s=_running(np.where(trace.over_battery, dt, 0.0)),
            steps=steps,
            trace=trace,
        )


def _scatter_one(values: np.ndarray, used: NDArray[np.intp], n: int) -> np.ndarray:
    """``values`` of the steps ``used``, as ``n`` steps (0 / False elsewhere)."""
    full = np.zeros(n, dtype=values.dtype)
    full[used] = values
    return full


def _scatter(trace: PowertrainTrace, used: NDArray[np.intp], n: int) -> PowertrainTrace:
    """``trace`` of the steps ``used``, as a trace of ``n`` steps (0 / False elsewhere)."""
    return PowertrainTrace(**{k: _scatter_one(v, used, n) for k, v in vars(trace).items()})


def stretch_totals(
    stretches: list[tuple[RunningTotals, int, int]],
) -> tuple[float, float, bool, str]:
    """(terminal J, net tractive J, feasible, message) of the profile made of the
    stretches ``(totals, i0, i1)`` in order: samples ``i0 … i1`` of each, each stretch
    ending where the next begins (at rest). The same figures as :func:`evaluate` of
    that joined profile (``terminal_j``, ``tractive.net_j``, ``feasible``, ``message``)."""
    terminal = sum(float(r.terminal_j[i1] - r.terminal_j[i0]) for r, i0, i1 in stretches)
    tractive = sum(float(r.tractive_net_j[i1] - r.tractive_net_j[i0]) for r, i0, i1 in stretches)
    failures = []
    for kind, over in (("over_motor_s", "over_motor"), ("over_battery_s", "over_battery")):
        secs = [float(getattr(r, kind)[i1] - getattr(r, kind)[i0]) for r, i0, i1 in stretches]
        k = next((m for m, x in enumerate(secs) if x > 0), None)  # the first that fails
        if k is None:
            failures.append(None)
            continue
        r, i0, i1 = stretches[k]
        i = i0 + int(np.argmax(getattr(r.trace, over)[i0:i1]))
        t_before = sum(float(q.elapsed_s[j1] - q.elapsed_s[j0]) for q, j0, j1 in stretches[:k])
        t_first = t_before + float(r.elapsed_s[i] - r.elapsed_s[i0])  # that step's start
        failures.append(_failure(sum(secs), t_first, r.steps, r.trace, i))
    if failures == [None, None]:
        return terminal, tractive, True, ""
    return terminal, tractive, False, _infeasible_message(*failures)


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
    pred_w = predictive_traction_w(wheel_w, steps.v_mps, steps.a_mps2, c)
    dt = steps.dt_s
    internal_steps = trace.internal_w * dt
    bat = vehicle.battery
    soc = soc_along(trace.terminal_w, dt, vehicle, 100.0 * bat.soc_start).soc_pct / 100.0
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


def profile_soc(
    profile: SpeedProfile,
    vehicle: Vehicle,
    soc_start_pct: float,
    resets: list[tuple[float, float]] = (),
    *,
    totals: RunningTotals | None = None,
) -> SocTrace:
    """The state of charge at each sample of ``profile`` from ``soc_start_pct`` (%), over
    the full model's terminal power (:func:`~app.energy.battery.soc_along`). ``resets``:
    (distance from the profile's start m, SoC %) where the SoC is set anew (a charging
    stop), in order. ``totals``: the profile's :class:`RunningTotals`, if the caller has
    them (their powertrain trace is reused)."""
    totals = RunningTotals.of(profile, vehicle) if totals is None else totals
    power_w, dt_s = totals.trace.terminal_w, totals.steps.dt_s
    x = profile.x_m - profile.x_m[0]
    cuts = [int(np.searchsorted(x, at_m - 1e-6)) for at_m, _ in resets]
    starts = [soc_start_pct, *(soc for _, soc in resets)]
    bounds = [0, *cuts, power_w.size]
    parts, lost = [], 0.0
    for k, soc0 in enumerate(starts):
        lo, hi = bounds[k], max(bounds[k], bounds[k + 1])
        piece = soc_along(power_w[lo:hi], dt_s[lo:hi], vehicle, soc0)
        parts.append(piece.soc_pct if k == 0 else piece.soc_pct[1:])
        lost += piece.regen_lost_j
    return SocTrace(np.concatenate(parts), lost)
