"""Calibrate the 2013 Leaf's lost constants against the thesis's own results.

Run: ``.venv/bin/python docs/calibrate_leaf.py > docs/calibrate_leaf.txt``

1. Glider (MODEL.md §1, thesis §1.7): with the mass and the linear rolling term
   fixed, the net wheel energy of a stop-to-stop mode is ``A·d + B·∫v² + C·∫v³``;
   the constrained 1.5 and 3.5 m/s² modes (d = 398.66 m, T = 35.49 s) must give
   110.4 and 93.4 kJ, two linear equations for A (→ rolling c0) and C (→ Cd).
2. Powertrain (thesis §2.7, Appendix A): final-drive torque-loss fraction,
   motor loss coefficients kc, ki, kw, C and the regeneration power limit are
   fitted by least squares so that, over the thesis's matrix of modes
   (1.5/2.5/3.5 m/s² × 40–110 km/h, 5 s cruise), the acceleration efficiency
   spans 84.0–90.1 %, the deceleration efficiency 71.4–84.3 %, and the steady
   cruise efficiency is 31.3 % at 10 km/h and 85.7 % at 120 km/h.
3. The linear η_cruise(v) is then fitted to the calibrated model over 10–120 km/h.
"""

from __future__ import annotations

import copy
import sys
from pathlib import Path

import numpy as np
import yaml
from scipy.optimize import least_squares

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.energy import evaluate, load_cycle, vehicle_from_dict
from app.energy.analysis import (
    KPH,
    MATRIX_ACCELS_MPS2,
    MATRIX_SPEEDS_KPH,
    cruise_efficiency,
    fit_cruise_line,
    matrix_mode,
    mode_matrix,
)
from app.energy.vehicle import G_MPS2, VEHICLES_DIR
from app.synthesis import DriverModel, solve_cruise_speed, synthesize_mode

D_M, T_S = 398.66, 35.49
TARGET_NET_J = {1.5: 110.4e3, 3.5: 93.4e3}
TARGETS = {
    "accel_min": 0.840,
    "accel_max": 0.901,
    "decel_min": 0.714,
    "decel_max": 0.843,
    "cruise_10kph": 0.313,
    "cruise_120kph": 0.857,
}


def constrained_mode(accel: float, dt_s: float = 0.01):
    drv = DriverModel(accel)
    return synthesize_mode(D_M, solve_cruise_speed(D_M, T_S, drv), drv, dt_s=dt_s)


def calibrate_glider(data: dict) -> dict:
    g = data["glider"]
    m = g["mass_kg"]["value"]
    b = g["rolling_c1_s_per_m"]["value"] * m * G_MPS2
    rows, rhs = [], []
    for a, e in TARGET_NET_J.items():
        p = constrained_mode(a)
        vb = 0.5 * (p.v_mps[1:] + p.v_mps[:-1])
        dt = np.diff(p.t_s)
        rows.append([p.distance_m, float(np.sum(vb**3 * dt))])
        rhs.append(e - b * float(np.sum(vb**2 * dt)))
    a_n, c_n = np.linalg.solve(np.array(rows), np.array(rhs))
    rho, area = g["air_density_kgpm3"]["value"], g["frontal_area_m2"]["value"]
    print("## 1. Glider from the 110.4 / 93.4 kJ pair")
    print(f"  A = {a_n:.2f} N  (rolling c0 = {a_n / (m * G_MPS2):.6f} at m = {m} kg)")
    print(f"  B = {b:.4f} N s/m (fixed, EPA target)")
    print(f"  C = {c_n:.4f} N s2/m2 (Cd = {2 * c_n / (rho * area):.4f} at A_f = {area} m2)")
    g["rolling_c0"]["value"] = round(a_n / (m * G_MPS2), 6)
    g["drag_coef"]["value"] = round(2 * c_n / (rho * area), 4)
    return data


PARAMS = ("fd_fraction", "kc", "ki", "kw", "const", "regen_max_power_w", "regen_min_speed_mps")
X0 = np.log([0.012, 0.02, 1.0, 1e-7, 300.0, 60e3, 1.4])


def with_params(data: dict, x: np.ndarray) -> dict:
    d = copy.deepcopy(data)
    fd, kc, ki, kw, c, regen, vmin = np.exp(x)
    d["final_drive"]["loss"]["fraction"]["value"] = float(fd)
    los = d["motor"]["losses"]
    los["kc"]["value"], los["ki"]["value"] = float(kc), float(ki)
    los["kw"]["value"], los["const"]["value"] = float(kw), float(c)
    d["regen"]["max_power_w"]["value"] = float(regen)
    d["regen"]["min_speed_mps"]["value"] = float(vmin)
    return d


def metrics(data: dict, modes) -> dict:
    veh = vehicle_from_dict("leaf-2013", data)
    mm = mode_matrix(veh, modes)
    acc = np.array([e.accel for e in mm])
    dec = np.array([e.decel for e in mm])
    cr = cruise_efficiency(veh, np.array([10.0, 120.0]) * KPH)
    return {
        "accel_min": acc.min(),
        "accel_max": acc.max(),
        "decel_min": dec.min(),
        "decel_max": dec.max(),
        "cruise_10kph": cr[0],
        "cruise_120kph": cr[1],
        "_matrix": mm,
    }


def main() -> None:
    with (VEHICLES_DIR / "leaf-2013.yaml").open() as fh:
        data = yaml.safe_load(fh)
    data = calibrate_glider(data)
    veh = vehicle_from_dict("leaf-2013", data)
    for a in (1.5, 2.5, 3.5):
        r = evaluate(constrained_mode(a, 0.1), veh)
        print(f"  check {a} m/s2 constrained mode: net wheel {r.tractive.net_j / 1e3:.1f} kJ")

    modes = [matrix_mode(a, s) for a in MATRIX_ACCELS_MPS2 for s in MATRIX_SPEEDS_KPH]

    def resid(x):
        m = metrics(with_params(data, x), modes)
        return np.array([(m[k] - t) / t for k, t in TARGETS.items()])

    sol = least_squares(resid, X0, method="trf", diff_step=0.05, max_nfev=400)
    data = with_params(data, sol.x)
    m = metrics(data, modes)
    print("\n## 2. Powertrain constants (least squares on the thesis's efficiency targets)")
    for k, v in zip(PARAMS, np.exp(sol.x), strict=True):
        print(f"  {k:18s} = {v:.6g}")
    print("\n  target          thesis   model")
    for k, t in TARGETS.items():
        print(f"  {k:14s}  {t * 100:6.1f} % {m[k] * 100:6.1f} %")
    print("\n  mode matrix (accel / decel efficiency %; * = beyond the motor envelope)")
    print("  km/h  " + "  ".join(f"{a:>11} m/s2" for a in MATRIX_ACCELS_MPS2))
    mm = m["_matrix"]
    for i, s in enumerate(MATRIX_SPEEDS_KPH):
        cells = []
        for j in range(len(MATRIX_ACCELS_MPS2)):
            e = mm[j * len(MATRIX_SPEEDS_KPH) + i]
            flag = " " if e.result.feasible else "*"
            cells.append(f"{e.accel * 100:5.1f}/{e.decel * 100:5.1f}{flag}   ")
        print(f"  {s:4d}  " + "  ".join(cells))

    veh = vehicle_from_dict("leaf-2013", data)
    b0, b1, res = fit_cruise_line(veh)
    print("\n## 3. Linear cruise efficiency fitted to the model (10-120 km/h, 5 km/h steps)")
    print(f"  eta_cruise(v) = {b0:.5f} + {b1:.6f} * v[m/s]   ({b1 / 3.6:.6f} per km/h)")
    print(
        f"  residuals: max |r| = {np.abs(res).max() * 100:.2f} points,"
        f" rms {np.sqrt(np.mean(res**2)) * 100:.2f}"
    )
    speeds = np.arange(10, 121, 10.0)
    eff = cruise_efficiency(veh, speeds * KPH)
    print("  km/h  model  thesis-line  fitted-line")
    for s, e in zip(speeds, eff, strict=True):
        thesis = 0.313 + (0.857 - 0.313) * (s - 10) / 110
        print(
            f"  {s:4.0f}  {e * 100:5.1f}  {thesis * 100:5.1f}"
            f"        {(b0 + b1 * s * KPH) * 100:5.1f}"
        )

    r = evaluate(load_cycle("udds505"), veh)
    print("\n## 4. Check on the UDDS 505 (thesis Table 2.2: cycle terminal 2562 kJ)")
    print(
        f"  terminal {r.terminal_j / 1e3:.0f} kJ (accessory {r.accessory_j / 1e3:.0f} kJ), "
        f"net wheel {r.tractive.net_j / 1e3:.0f} kJ,"
        f" predictive+acc {r.predicted_total_j / 1e3:.0f} kJ"
    )

    print("\n## YAML values")
    print(
        yaml.safe_dump(
            {
                "rolling_c0": float(data["glider"]["rolling_c0"]["value"]),
                "drag_coef": float(data["glider"]["drag_coef"]["value"]),
                "fd_fraction": round(data["final_drive"]["loss"]["fraction"]["value"], 6),
                "kc": float(f"{data['motor']['losses']['kc']['value']:.5g}"),
                "ki": float(f"{data['motor']['losses']['ki']['value']:.5g}"),
                "kw": float(f"{data['motor']['losses']['kw']['value']:.5g}"),
                "const": round(data["motor"]["losses"]["const"]["value"], 2),
                "regen_max_power_w": round(data["regen"]["max_power_w"]["value"], 0),
                "regen_min_speed_mps": round(data["regen"]["min_speed_mps"]["value"], 3),
                "eta_cruise_intercept_fit": round(float(b0), 5),
                "eta_cruise_slope_per_mps_fit": round(float(b1), 6),
            },
            sort_keys=False,
        )
    )


if __name__ == "__main__":
    main()
