"""Fit each vehicle's predictive coefficients to its own full model.

Run: ``.venv/bin/python docs/fit_predictive.py > docs/fit_predictive.txt``

η_accel and η_decel are energy-weighted over the thesis's mode matrix
(1.5/2.5/3.5 m/s² × 40–110 km/h, 5 s cruise; modes beyond the motor envelope
left out), η_cruise(v) is the least-squares line to the steady-speed cruise
efficiency over 10–120 km/h.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.energy import list_vehicles, load_vehicle
from app.energy.analysis import fit_cruise_line, mode_matrix
from app.energy.predictive import STATE_ACCEL, STATE_DECEL, vehicle_state


def fit(name: str) -> dict[str, float]:
    veh = load_vehicle(name)
    wa = ta = wd = td = 0.0
    for e in mode_matrix(veh):
        if not e.result.feasible:
            continue
        r = e.result
        st = vehicle_state(r.steps.a_mps2, veh.predictive.accel_deadband_mps2)
        dt = r.steps.dt_s
        wheel = r.trace.wheel_w * dt
        term = (r.trace.terminal_w - veh.accessory_w) * dt
        wa += wheel[st == STATE_ACCEL].sum()
        ta += term[st == STATE_ACCEL].sum()
        wd += wheel[st == STATE_DECEL].sum()
        td += term[st == STATE_DECEL].sum()
    b0, b1, res = fit_cruise_line(veh)
    return {
        "eta_accel": wa / ta,
        "eta_decel": td / wd,
        "intercept": b0,
        "slope_per_mps": b1,
        "max_resid": float(np.abs(res).max()),
        "rms_resid": float(np.sqrt(np.mean(res**2))),
    }


def main() -> None:
    print("vehicle     eta_accel eta_decel  cruise: intercept slope(s/m)  max|resid| rms")
    for name in list_vehicles():
        f = fit(name)
        print(
            f"{name:11s} {f['eta_accel']:.4f}    {f['eta_decel']:.4f}     {f['intercept']:.5f}"
            f"   {f['slope_per_mps']:.6f}    {f['max_resid']:.4f}  {f['rms_resid']:.4f}"
        )


if __name__ == "__main__":
    main()
