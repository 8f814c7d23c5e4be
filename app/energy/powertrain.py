"""Backward-facing BEV powertrain: wheels → final drive → motor → accessory → battery.

docs/model.md §3, thesis §2.4 (Figure 2.2). Every step is a power balance evaluated
on whole arrays at once:

1. axle: ``ω_w = v/r``, ``T_w = F·r``;
2. final drive (fixed ratio G): ``ω_m = G·ω_w`` and either a torque loss
   ``T_loss = f·T_max`` on the motor side (thesis Eq. 2-7) or a constant
   efficiency (FASTSim's transmission);
3. motor: ``P_el = P_mech + P_loss`` with ``P_loss = kc·T² + ki·ω + kw·ω³ + C``
   (thesis Eq. 2-11) or ``P_mech/η`` (``P_mech·η`` when generating) with η from
   a table over the fraction of peak output power;
4. accessory: a constant load added at the terminals;
5. battery: ``I = (V − sqrt(V² − 4·R·P))/(2R)``, internal power ``V·I`` (thesis
   Eq. 2-14…2-19), or a constant efficiency.

Regeneration runs the same chain backwards, limited by the motor's torque and
power envelope, the regeneration power limit, the battery's charge limit and a
minimum speed; the friction brakes take the rest, and also a fixed share
``1 − regen_fraction`` of the braking (brake blending; 1 for most vehicles).
Propulsion beyond the motor envelope or the battery's discharge limit is not
clipped: the steps are counted and reported so the caller can say the vehicle
cannot follow the trace.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from app.energy.vehicle import Motor, Vehicle

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

_TOL = 1e-6


@dataclass(frozen=True)
class PowertrainTrace:
    """Per-step powers in W (positive out of the battery / into the wheels)."""

    wheel_w: FloatArray
    motor_mech_w: FloatArray
    motor_elec_w: FloatArray
    terminal_w: FloatArray
    internal_w: FloatArray
    friction_brake_w: FloatArray
    over_motor: BoolArray
    over_battery: BoolArray


def motor_loss_w(motor: Motor, torque_nm: FloatArray, speed_radps: FloatArray) -> FloatArray:
    """Loss-coefficient motor loss in W (thesis Eq. 2-11); zero when the shaft is still."""
    t = torque_nm
    w = speed_radps
    loss = motor.kc_w_per_nm2 * t * t + motor.ki_w_s * w + motor.kw_w_s3 * w**3 + motor.const_w
    return np.where(w > 0, loss, 0.0)


def motor_electric_w(motor: Motor, mech_w: FloatArray, speed_radps: FloatArray) -> FloatArray:
    """Electric power at the motor terminals (inverter input) for a mechanical output, W."""
    if motor.loss_form == "coefficients":
        with np.errstate(divide="ignore", invalid="ignore"):
            torque = np.where(speed_radps > 0, mech_w / speed_radps, 0.0)
        return mech_w + motor_loss_w(motor, torque, speed_radps)
    frac = np.clip(np.abs(mech_w) / motor.max_power_w, 0.0, motor.eff_power_frac[-1])
    eff = np.interp(frac, motor.eff_power_frac, motor.eff_values)
    return np.where(mech_w > 0, mech_w / eff, mech_w * eff)


def motor_envelope_w(motor: Motor, speed_radps: FloatArray) -> FloatArray:
    """Peak mechanical power the motor can deliver or absorb at a shaft speed, W."""
    return np.minimum(motor.max_torque_nm * speed_radps, motor.max_power_w)


def run_powertrain(
    v_mps: FloatArray, wheel_force_n: FloatArray, vehicle: Vehicle
) -> PowertrainTrace:
    """Backward-facing powertrain over arrays of speed (m/s) and tractive force (N)."""
    v = np.asarray(v_mps, dtype=np.float64)
    f = np.asarray(wheel_force_n, dtype=np.float64)
    gl, mot, bat = vehicle.glider, vehicle.motor, vehicle.battery
    wheel_w = f * v
    w_m = vehicle.final_drive_ratio * v / gl.wheel_radius_m

    # Final drive: the motor side needs the wheel power plus the drive's loss.
    if vehicle.final_drive_form == "torque_fraction":
        req_mech = wheel_w + vehicle.final_drive_loss_torque_nm * w_m
    else:
        eta = vehicle.final_drive_value
        req_mech = np.where(wheel_w > 0, wheel_w / eta, wheel_w * eta)

    envelope = motor_envelope_w(mot, w_m)
    over_motor = req_mech > envelope * (1 + _TOL) + _TOL

    # Regeneration: the motor takes its share of the braking (regen_fraction of the motor-side
    # demand) up to what it may absorb; friction brakes take the rest.
    regen_cap = np.minimum(envelope, vehicle.regen_max_power_w)
    regen_cap = np.where(v >= vehicle.regen_min_speed_mps, regen_cap, 0.0)
    regen_req = vehicle.regen_fraction * req_mech
    mech = np.where(req_mech < 0, np.maximum(regen_req, -regen_cap), req_mech)
    elec = motor_electric_w(mot, mech, w_m)
    raw_terminal = elec + vehicle.accessory_w
    # Battery charge limit: clip regeneration (never the accessory) at the terminals;
    # the clipped power goes to the friction brakes too (counted at the motor side).
    terminal = np.maximum(raw_terminal, np.minimum(-bat.max_charge_w, vehicle.accessory_w))
    friction = np.minimum(req_mech - mech, 0.0) - (terminal - raw_terminal)

    over_battery = terminal > bat.max_discharge_w * (1 + _TOL)
    if bat.form == "resistance":
        r, volt = bat.resistance_ohm, bat.voltage_v
        disc = volt * volt - 4.0 * r * terminal
        over_battery |= disc < 0
        current = (volt - np.sqrt(np.maximum(disc, 0.0))) / (2.0 * r)
        internal = volt * current
    else:
        internal = np.where(terminal > 0, terminal / bat.efficiency, terminal * bat.efficiency)
    return PowertrainTrace(
        wheel_w=wheel_w,
        motor_mech_w=mech,
        motor_elec_w=elec,
        terminal_w=terminal,
        internal_w=internal,
        friction_brake_w=friction,
        over_motor=over_motor,
        over_battery=over_battery,
    )
