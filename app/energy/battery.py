"""State of charge along a drive: the battery the driver has.

The full powertrain (:mod:`app.energy.powertrain`) has no state: its terminal power at
each step depends on that step alone. The battery adds one: the state of charge, over
the pack's usable window (0–100 %, what the dash shows). It does two things the
stateless model cannot:

* near full, the pack accepts less (its charge-power limit against SoC,
  ``Battery.charge_limit_share`` × ``max_charge_w``), and at 100 % nothing: regeneration
  beyond that goes to the friction brakes;
* the SoC is clipped at 100 %, so a route that starts full and descends arrives at
  ≤ 100 % and reports what it could not store (``regen_lost_j``, at the terminals).

Each step's terminal power is the trace's, clipped further by the limit at the step's
SoC; the internal (chemical) power follows from it as in the powertrain (resistance:
``V·I``, ``I = (V − √(V² − 4RP))/2R``; or a constant efficiency), and the SoC falls by
the internal energy over the usable capacity. The loop is sequential (each step's limit
depends on the SoC the steps before left), so it is compiled; steps longer than
:data:`MAX_SUBSTEP_S` (a router's thinned cruises) are split so the limit follows the SoC.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from app.energy.vehicle import Battery, Vehicle
from app.synthesis._jit import numba

FloatArray = NDArray[np.float64]

MAX_SUBSTEP_S = 1.0
"""Longest step the SoC integration takes at once, s."""


@dataclass(frozen=True)
class SocTrace:
    """The state of charge over a drive.

    ``soc_pct`` has one value per sample (the steps' ends, after the start): it may go
    below 0 (the charge the drive is short of); it never exceeds 100.
    ``regen_lost_j`` is the regeneration the battery could not take (full, or near full
    beyond its charge-power limit), J at the terminals.
    """

    soc_pct: FloatArray
    regen_lost_j: float

    @property
    def arrival_pct(self) -> float:
        return float(self.soc_pct[-1])

    @property
    def min_pct(self) -> float:
        return float(self.soc_pct.min())

    def first_below(self, reserve_pct: float) -> int | None:
        """The first sample below ``reserve_pct`` (None: the drive stays at or above it)."""
        below = self.soc_pct < reserve_pct - 1e-9
        return int(np.argmax(below)) if below.any() else None


@numba.njit(cache=True, nogil=True)
def _integrate(terminal_w, dt_s, accessory_w, soc0, usable_j, max_charge_w, lim_soc, lim_share,
               resistance, volt, r_ohm, eff, max_sub_s):  # fmt: skip
    n = terminal_w.size
    soc = np.empty(n + 1)
    soc[0] = soc0
    s = soc0
    lost = 0.0
    for i in range(n):
        p0 = terminal_w[i]
        dt = dt_s[i]
        m = max(1, int(np.ceil(dt / max_sub_s))) if p0 < 0.0 else 1
        h = dt / m
        for _ in range(m):
            p = p0
            if p < 0.0:
                share = np.interp(min(max(s, 0.0), 100.0), lim_soc, lim_share)
                floor = min(-max_charge_w * share, accessory_w)
                if p < floor:
                    lost += (floor - p) * h
                    p = floor
            if resistance:
                disc = max(volt * volt - 4.0 * r_ohm * p, 0.0)
                internal = volt * (volt - np.sqrt(disc)) / (2.0 * r_ohm)
            else:
                internal = p / eff if p > 0.0 else p * eff
            s -= 100.0 * internal * h / usable_j
            if s > 100.0:  # full: what the step still brought in is braked away
                stored_j = (s - 100.0) * usable_j / 100.0
                lost += stored_j * p / internal  # as terminal energy (p, internal < 0)
                s = 100.0
        soc[i + 1] = s
    return soc, lost


def soc_along(
    terminal_w: FloatArray, dt_s: FloatArray, vehicle: Vehicle, soc_start_pct: float
) -> SocTrace:
    """The SoC after each step of a drive whose stateless terminal power (W, accessory
    included; the powertrain's ``terminal_w``) and step lengths (s) are given, from
    ``soc_start_pct`` (0–100)."""
    bat: Battery = vehicle.battery
    if not 0.0 <= soc_start_pct <= 100.0:
        msg = f"soc_start_pct must be within 0..100, got {soc_start_pct}"
        raise ValueError(msg)
    lim_soc = np.asarray(bat.charge_limit_soc_pct, dtype=np.float64)
    lim_share = np.asarray(bat.charge_limit_share, dtype=np.float64)
    soc, lost = _integrate(
        np.ascontiguousarray(terminal_w, dtype=np.float64),
        np.ascontiguousarray(dt_s, dtype=np.float64),
        float(vehicle.accessory_w),
        float(soc_start_pct),
        float(bat.usable_j),
        float(min(bat.max_charge_w, 1e12)),
        lim_soc,
        lim_share,
        bat.form == "resistance",
        float(bat.voltage_v),
        float(bat.resistance_ohm),
        float(bat.efficiency),
        MAX_SUBSTEP_S,
    )
    return SocTrace(soc_pct=soc, regen_lost_j=float(lost))
