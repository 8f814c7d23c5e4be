"""Predictive vs full-model energy per km on grades, steady speed, 2013 Leaf.

Run: ``.venv/bin/python docs/predictive_grade.py > docs/predictive_grade.txt``

The predictive model (thesis §2.7) charges the tractive power ``P`` at
``1/η_cruise(v)`` while cruising, with ``η_cruise(v)`` fitted on *level* road.
On a climb ``P`` is several times the level-road power and the real powertrain
works at a much better efficiency, so the predictive model over-charges; on a
descent it credits ``η_cruise(v)·P`` where the full model recovers more (or, on
a gentle descent, still draws power). Both columns are traction only (the
accessory load excluded, as ``predictive_power_w`` is); the full model is the
calibrated backward powertrain of ``app/energy/powertrain.py`` at constant speed
and grade, read on the basis the Leaf's efficiencies and η_cruise are fitted on
(``THESIS_BASIS``: the battery's internal power, I²R loss included). ``full η``
is the full model's efficiency on that basis (wheel / battery while propelling,
battery / wheel while regenerating).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.energy import load_vehicle, predictive_power_w, run_powertrain, with_predictive_form
from app.energy.analysis import KPH, THESIS_BASIS, traction_battery_w
from app.energy.predictive import eta_cruise
from app.energy.tractive import tractive_forces

SPEEDS_KPH = (20.0, 50.0, 90.0)
GRADES = np.arange(-0.08, 0.0801, 0.02)
WH_PER_KM = 1000.0 / 3600.0  # J/m -> Wh/km


def rows(vehicle, speed_kph: float):
    v = np.full(GRADES.shape, speed_kph * KPH)
    f = tractive_forces(v, np.zeros_like(v), GRADES, vehicle.glider).total_n
    wheel_w = f * v
    trace = run_powertrain(v, f, vehicle)
    full_w = traction_battery_w(trace, vehicle, THESIS_BASIS)
    full_t_w = traction_battery_w(trace, vehicle, "terminal")
    thesis_w = predictive_power_w(v, 0.0, GRADES, with_predictive_form(vehicle, "thesis"))
    loss_w = predictive_power_w(v, 0.0, GRADES, with_predictive_form(vehicle, "loss"))
    with np.errstate(divide="ignore", invalid="ignore"):
        eta_full = np.where(wheel_w > 0, wheel_w / full_w, full_w / wheel_w)
    # a gentle descent where the powertrain still draws power has no efficiency
    eta_full = np.where(wheel_w * full_w > 0, eta_full, np.nan)
    cols = (GRADES, wheel_w, full_w, thesis_w, full_t_w, loss_w, eta_full)
    return [(c[0], *(x / v[0] * WH_PER_KM for x in c[1:6]), c[6]) for c in zip(*cols, strict=True)]


def _ratio(pred: float, full: float) -> str:
    return f"{pred / full:5.2f}" if pred * full > 0 and abs(full) > 5.0 else "   --"


def main() -> None:
    veh = load_vehicle("leaf-2013")
    c = veh.predictive
    print("Predictive vs full model, 2013 Leaf, steady speed on a constant grade (traction only)")
    print(
        f"thesis form: eta_cruise(v) = {c.cruise_intercept:.5f} + {c.cruise_slope_per_mps:.6f}·v"
        f" (fitted on level road, vs the full model on the {THESIS_BASIS} basis)"
    )
    print(
        f"loss form: P/{c.eta_propel:.5g} (regen x{c.eta_regen:.5g}) + {c.loss_const_w:.5g} W"
        f" + {c.loss_speed_w_s_per_m:.5g}·v + {c.loss_force_w_per_n2:.5g}·F²"
        " (vs the full model on the terminal basis)"
    )
    print(f"accessory {veh.accessory_w:.0f} W excluded from every column")
    for s in SPEEDS_KPH:
        eta_c = float(eta_cruise(s * KPH, c))
        acc = veh.accessory_w / (s * KPH) * WH_PER_KM
        print(
            f"\n## {s:.0f} km/h  (eta_cruise = {eta_c * 100:.1f} %;"
            f" accessory would add {acc:.1f} Wh/km to each)"
        )
        print(
            "grade %   wheel Wh/km   full (int.)   thesis form   ratio"
            "   full (term.)   loss form   ratio  full η"
        )
        for g, wheel, full, thesis, full_t, loss, eta in rows(veh, s):
            eta_s = f"{eta * 100:5.1f} %" if np.isfinite(eta) else "   --"
            print(
                f"{g * 100:+6.0f}   {wheel:11.1f}   {full:11.1f}   {thesis:11.1f}"
                f"   {_ratio(thesis, full)}   {full_t:12.1f}   {loss:9.1f}"
                f"   {_ratio(loss, full_t)}  {eta_s}"
            )


if __name__ == "__main__":
    main()
