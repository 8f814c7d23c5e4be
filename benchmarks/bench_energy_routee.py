"""Per-segment energy rates of our Bolt against NREL's RouteE Powertrain Bolt model.

RouteE's bundled ``chevrolet/bolt_bev/2017`` model (trained on real-world
driving, features speed mph and grade %) predicts kWh per link. We compare its
rate in Wh/km over a grid of speeds and grades with our steady-speed full model
(terminal, accessory included) and predictive + accessory, both for a 1 km link
driven at constant speed.
"""

from __future__ import annotations

import os

import numpy as np

from app.energy import load_vehicle, predictive_power_w, run_powertrain, tractive_power_w

MPH = 0.44704
SPEEDS_KPH = np.array([20, 30, 40, 50, 60, 70, 80, 90, 100, 110, 120], dtype=float)
GRADES_PCT = np.array([-6, -3, 0, 3, 6], dtype=float)
KM_PER_MILE = 1.609344


def routee_wh_per_km(speed_kph: np.ndarray, grade_pct: np.ndarray) -> np.ndarray:
    os.environ.setdefault("ROUTEE_REGISTRY_BACKEND", "local")
    import pandas as pd
    import routee.powertrain as pt

    mid = next(m for m in pt.list_available_models() if m.vehicle_slug == "bolt_bev")
    model = pt.load_model(mid)
    df = pd.DataFrame(
        {
            "speed_mph": speed_kph / 3.6 / MPH,
            "grade_percent": grade_pct,
            "distance": np.full(speed_kph.size, 1.0),
        }
    )
    kwh_per_mile = model.predict(df)["kwh"].to_numpy()
    return kwh_per_mile * 1000.0 / KM_PER_MILE


def ours_wh_per_km(speed_kph: np.ndarray, grade_pct: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    veh = load_vehicle("bolt-2017")
    v = speed_kph / 3.6
    g = grade_pct / 100.0
    a = np.zeros_like(v)
    p_wheel = tractive_power_w(v, a, g, veh.glider)
    force = p_wheel / v
    full_w = run_powertrain(v, force, veh).terminal_w
    pred_w = predictive_power_w(v, a, g, veh) + veh.accessory_w
    s_per_km = 1000.0 / v
    return full_w * s_per_km / 3600.0, pred_w * s_per_km / 3600.0


def main() -> None:
    sp, gr = np.meshgrid(SPEEDS_KPH, GRADES_PCT, indexing="ij")
    sp, gr = sp.ravel(), gr.ravel()
    rte = routee_wh_per_km(sp, gr)
    full, pred = ours_wh_per_km(sp, gr)
    print(
        f"{'km/h':>5} {'grade%':>6} {'RouteE Wh/km':>12} {'full':>7} {'Δ%':>6}"
        f" {'pred+acc':>8} {'Δ%':>6}"
    )
    for i in range(sp.size):
        print(
            f"{sp[i]:5.0f} {gr[i]:6.0f} {rte[i]:12.1f} {full[i]:7.1f}"
            f" {100 * (full[i] / rte[i] - 1):6.1f}"
            f" {pred[i]:8.1f} {100 * (pred[i] / rte[i] - 1):6.1f}"
        )
    flat = gr == 0
    flat_full = 100 * np.mean(np.abs(full[flat] / rte[flat] - 1))
    flat_pred = 100 * np.mean(np.abs(pred[flat] / rte[flat] - 1))
    print(f"flat-road mean |Δ| full: {flat_full:.1f} %, pred: {flat_pred:.1f} %")
    print(f"all-grid mean |Δ| full: {100 * np.mean(np.abs(full / rte - 1)):.1f} %")
