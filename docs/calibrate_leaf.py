"""Calibrate the 2013 Leaf's lost constants against the thesis's own results.

Run: ``.venv/bin/python docs/calibrate_leaf.py > docs/calibrate_leaf.txt``

1. Glider (docs/model.md §1, thesis §1.7): with the mass and the linear rolling term
   fixed, the net wheel energy of a stop-to-stop mode is ``A·d + B·∫v² + C·∫v³``;
   the constrained 1.5 and 3.5 m/s² modes (d = 398.66 m, T = 35.49 s) must give
   110.4 and 93.4 kJ, two linear equations for A (→ rolling c0) and C (→ Cd).
2. Powertrain (thesis §2.7, Appendix A): the motor loss coefficients kc, ki,
   kw, C, the regeneration power cap, the regeneration minimum speed, the
   motor's share of the braking above that speed (``regen.fraction``, the
   friction brakes take the rest) and the
   battery resistance constant κ (R = κ·V²/E, bounded to 0.03–0.3 Ω) are
   fitted (least squares in percentage points, all six targets weighted
   equally, within physically plausible bounds) so that, over the thesis's
   24-mode matrix (1.5/2.5/3.5 m/s² × 40–110 km/h, 5 s cruise, all modes), the
   acceleration efficiency spans 84.0–90.1 %, the deceleration efficiency
   71.4–84.3 %, and the steady cruise efficiency is 31.3 % at 10 km/h and
   85.7 % at 120 km/h, all read on the *internal* battery basis
   (``app.energy.analysis.THESIS_BASIS``: wheel vs battery internal energy, the
   I²R loss included; the module docstring gives the evidence). For
   comparison the same fit is repeated on the *terminal* basis, where κ does
   not enter. The objective is not smooth (min/max over modes, the minimum
   speed acts per time step), so a seeded differential evolution is
   followed by a Nelder-Mead polish. Held fixed: the final-drive fraction at the
   thesis's 0.012 (Eq. 2-7; its loss f·T_max·ω is, like ki·ω, proportional to
   speed and independent of torque, so the two can hardly be told apart) and
   the 300 W accessory (degenerate with C, checked below).
3. Diagnostics: why the spans do not close on the terminal basis (the
   structure's best accel span with the cruise endpoints held; what a
   power-proportional loss would need), what the fit reaches with the thesis's
   three regeneration limits alone (share held at 1), and how other readings of
   the deceleration efficiency would move it.
4. The linear η_cruise(v) (the thesis form's, the baseline) is then fitted to the
   calibrated model's cruise efficiency over 10–120 km/h, on the same (internal) basis.
5. The 505 study (docs/energy.md table) with the calibrated vehicle, predictive energy in
   the thesis's form.
"""

from __future__ import annotations

import copy
import dataclasses
import sys
from pathlib import Path

import numpy as np
import yaml
from scipy.optimize import differential_evolution, least_squares, minimize

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.energy import evaluate, load_cycle, run_powertrain, vehicle_from_dict
from app.energy.analysis import (
    KPH,
    MATRIX_ACCELS_MPS2,
    MATRIX_SPEEDS_KPH,
    THESIS_BASIS,
    accessory_battery_w,
    cruise_efficiency,
    fit_cruise_line,
    matrix_mode,
    mode_matrix,
    state_efficiencies,
)
from app.energy.predictive import STATE_ACCEL, STATE_DECEL, vehicle_state
from app.energy.study505 import synthesize_505
from app.energy.tractive import tractive_forces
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


FD_FRACTION = 0.012
"""Thesis Eq. 2-7 reads ".12" (a zero lost in the extraction): 0.012 of the peak motor torque."""
MAX_CHARGE_W = 80e3
"""Battery charge limit, set to the motor's 80 kW so that the fitted regeneration cap binds first
(the thesis's regeneration is limited by the motor's torque, power and a minimum speed, §2.4)."""

# Free powertrain constants with their plausible ranges (the fit's bounds) and fit scales.
FREE = {
    # copper loss kc·T²: 1.6–24 kW at the EM57's 280 N·m
    "kc": (0.02, 0.3, 0.1),
    # hysteresis (iron) loss ki·ω: 0.05–5 kW at 10 000 rpm
    "ki": (0.05, 5.0, 1.0),
    # windage kw·ω³: 0–1.1 kW at 10 000 rpm
    "kw": (0.0, 1e-6, 1e-7),
    # constant inverter/motor loss
    "const": (100.0, 1500.0, 1000.0),
    # no regeneration below this speed (2–16 km/h)
    "regen_min_speed_mps": (0.5, 4.5, 1.0),
    # mechanical regeneration power cap, at most the motor's 80 kW
    "regen_max_power_w": (20e3, 80e3, 1e4),
    # battery R = κ·V²/E: 0.03–0.3 Ω for the 24 kWh, 364.8 V pack (V²/E = 5.545 Ω/h)
    "kappa_h": (0.03 / 5.5449, 0.3 / 5.5449, 0.01),
    # the motor's share of the braking above the minimum speed (friction brakes the rest)
    "regen_fraction": (0.85, 1.0, 0.1),
}
TERMINAL_FREE = [k for k in FREE if k != "kappa_h"]
"""On the terminal basis κ does not enter the six numbers, so it is not fitted there."""


def with_params(data: dict, p: dict) -> dict:
    """A copy of the vehicle data with powertrain constants replaced (keys of FREE and more)."""
    d = copy.deepcopy(data)
    los = d["motor"]["losses"]
    setters = {
        "kc": lambda v: los["kc"].__setitem__("value", v),
        "ki": lambda v: los["ki"].__setitem__("value", v),
        "kw": lambda v: los["kw"].__setitem__("value", v),
        "const": lambda v: los["const"].__setitem__("value", v),
        "regen_min_speed_mps": lambda v: d["regen"]["min_speed_mps"].__setitem__("value", v),
        "regen_max_power_w": lambda v: d["regen"]["max_power_w"].__setitem__("value", v),
        "fd_fraction": lambda v: d["final_drive"]["loss"]["fraction"].__setitem__("value", v),
        "kappa_h": lambda v: d["battery"]["resistance_kappa_h"].__setitem__("value", v),
        "accessory_w": lambda v: d["accessory_w"].__setitem__("value", v),
        "regen_fraction": lambda v: (
            d["regen"]
            .setdefault("fraction", {"unit": "1", "source": "docs/calibrate_leaf.py"})
            .__setitem__("value", v)
        ),
    }
    for k, v in p.items():
        setters[k](float(v))
    return d


def metrics(data: dict, modes, basis: str = THESIS_BASIS) -> dict:
    veh = vehicle_from_dict("leaf-2013", data)
    mm = mode_matrix(veh, modes, basis=basis)
    acc = np.array([e.accel for e in mm])
    dec = np.array([e.decel for e in mm])
    cr = cruise_efficiency(veh, np.array([10.0, 120.0]) * KPH, basis=basis)
    return {
        "accel_min": acc.min(),
        "accel_max": acc.max(),
        "decel_min": dec.min(),
        "decel_max": dec.max(),
        "cruise_10kph": cr[0],
        "cruise_120kph": cr[1],
        "_matrix": mm,
    }


def points(m: dict) -> np.ndarray:
    """Model minus thesis, percentage points, in TARGETS order."""
    return np.array([(m[k] - t) * 100 for k, t in TARGETS.items()])


def fit_powertrain(data: dict, modes, basis: str, free: list[str]) -> dict:
    """Least squares (points) of the six targets on ``basis`` over the constants ``free``."""
    scale = np.array([FREE[k][2] for k in free])
    bounds = [(FREE[k][0] / FREE[k][2], FREE[k][1] / FREE[k][2]) for k in free]

    def from_z(z):
        return dict(zip(free, np.asarray(z) * scale, strict=True))

    def cost(z):
        return float(np.sum(points(metrics(with_params(data, from_z(z)), modes, basis)) ** 2))

    de = differential_evolution(
        cost, bounds, seed=2, popsize=15, maxiter=150, tol=1e-10, polish=False
    )
    nm = minimize(
        cost,
        de.x,
        method="Nelder-Mead",
        bounds=bounds,
        options={"xatol": 1e-6, "fatol": 1e-6, "maxfev": 3000, "adaptive": True},
    )
    best = nm.x if nm.fun < de.fun else de.x
    return from_z(best)


# --------------------------------------------------------------------------- diagnostics
def accel_and_cruise(veh, modes, column: str = "terminal_w") -> np.ndarray:
    """(accel min, accel max, cruise 10, cruise 120) with efficiencies against ``column``."""
    acc = []
    for prof in modes:
        r = evaluate(prof, veh)
        st = vehicle_state(r.steps.a_mps2, veh.predictive.accel_deadband_mps2) == STATE_ACCEL
        w = r.trace.wheel_w * r.steps.dt_s
        t = (getattr(r.trace, column) - veh.accessory_w) * r.steps.dt_s
        acc.append(w[st].sum() / t[st].sum())
    v = np.array([10.0, 120.0]) * KPH
    f = tractive_forces(v, np.zeros_like(v), np.zeros_like(v), veh.glider).total_n
    cr = f * v / (getattr(run_powertrain(v, f, veh), column) - veh.accessory_w)
    return np.array([min(acc), max(acc), cr[0], cr[1]])


ACC_CRUISE_TARGETS = np.array(
    [TARGETS[k] for k in ("accel_min", "accel_max", "cruise_10kph", "cruise_120kph")]
)


def fit_accel_cruise(build, z0, lo, hi, modes, column="terminal_w", weights=(1, 1, 1, 1)):
    """Least squares of the accel span and cruise endpoints over ``build(z) -> Vehicle``."""
    w = np.asarray(weights, float)

    def resid(z):
        return (accel_and_cruise(build(z), modes, column) - ACC_CRUISE_TARGETS) * 100 * w

    sol = least_squares(resid, z0, bounds=(lo, hi), diff_step=0.01, max_nfev=300)
    return sol.x, accel_and_cruise(build(sol.x), modes, column)


def fmt4(v: np.ndarray) -> str:
    return (
        f"accel {v[0] * 100:.1f}-{v[1] * 100:.1f} %, cruise {v[2] * 100:.1f} / {v[3] * 100:.1f} %"
    )


def diagnostics(data: dict, modes, base: dict) -> None:
    print("\n## 3. Diagnostics")
    # (a) the battery constant: no effect on the terminal basis, the lever on the internal one
    kappa3 = {"kappa_h": 3 * data["battery"]["resistance_kappa_h"]["value"]}
    for basis in ("terminal", "internal"):
        ref = base if basis == THESIS_BASIS else metrics(data, modes, basis)
        m3 = metrics(with_params(data, kappa3), modes, basis)
        dk = points(m3) - points(ref)
        print(
            f"  (a) battery kappa x3, {basis} basis: the six change by"
            f" {' '.join(f'{x:+.2f}' for x in dk)} points"
        )
    # (b) accessory counted in the battery energy (thesis Eq. 2-13) with C lowered by it
    acc_w = data["accessory_w"]["value"]
    veh_b = vehicle_from_dict(
        "leaf-2013", with_params(data, {"const": data["motor"]["losses"]["const"]["value"] - acc_w})
    )
    column = f"{THESIS_BASIS}_w"
    res = []
    for prof in modes:
        r = evaluate(prof, veh_b)
        st = vehicle_state(r.steps.a_mps2, veh_b.predictive.accel_deadband_mps2)
        dt = r.steps.dt_s
        w, t = r.trace.wheel_w * dt, getattr(r.trace, column) * dt
        res.append((w[st == 1].sum() / t[st == 1].sum(), t[st == -1].sum() / w[st == -1].sum()))
    res = np.array(res)
    v = np.array([10.0, 120.0]) * KPH
    f = tractive_forces(v, np.zeros_like(v), np.zeros_like(v), veh_b.glider).total_n
    cr = f * v / getattr(run_powertrain(v, f, veh_b), column)
    mb = dict(
        zip(
            TARGETS,
            [res[:, 0].min(), res[:, 0].max(), res[:, 1].min(), res[:, 1].max(), cr[0], cr[1]],
            strict=True,
        )
    )
    db = np.abs(points(mb) - points(base)).max()
    print(
        f"  (b) accessory counted in the {THESIS_BASIS} energy and C lowered by {acc_w:.0f} W:"
        f" the six change by at most {db:.2f} points (degenerate: C = motor constant +"
        " the accessory if the thesis counted it)"
    )
    # (c) what the loss structure allows: cruise endpoints held (weight 10), accel span free

    def build_c(z):
        kc, ki, kw, c = z * np.array([0.1, 1.0, 1e-7, 1000.0])
        return vehicle_from_dict(
            "leaf-2013", with_params(data, {"kc": kc, "ki": ki, "kw": kw, "const": c})
        )

    lo_c, hi_c = np.array([0.2, 0.05, 0.0, 0.1]), np.array([3.0, 5.0, 10.0, 1.5])
    z0 = np.array([1.0, 1.0, 1.0, 0.6])
    _, vc = fit_accel_cruise(build_c, z0, lo_c, hi_c, modes, weights=(1, 1, 10, 10))
    print(
        "  (c) terminal basis, thesis loss model (Eq. 2-7 torque-fraction final drive, Eq. 2-11"
        " motor), cruise"
        f" endpoints held: {fmt4(vc)}; the accel span cannot be narrower than"
        f" {(vc[1] - vc[0]) * 100:.1f} points (thesis 6.1)"
    )

    def build_d(z):
        eta, kc, ki, kw, c = z * np.array([1.0, 0.1, 1.0, 1e-7, 1000.0])
        d = with_params(data, {"kc": kc, "ki": ki, "kw": kw, "const": c})
        d["final_drive"]["loss"] = {
            "form": "efficiency",
            "efficiency": {"value": float(eta), "unit": "1", "source": "diagnostic"},
        }
        return vehicle_from_dict("leaf-2013", d)

    zd, vd = fit_accel_cruise(
        build_d,
        np.array([0.97, 1.0, 1.0, 1.0, 0.6]),
        np.array([0.85, 0.1, 0.05, 0.0, 0.1]),
        np.array([1.0, 3.0, 5.0, 10.0, 1.5]),
        modes,
    )
    print(
        "  (d) terminal basis, a power-proportional loss instead: constant-efficiency final drive"
        f" eta_fd = {zd[0]:.3f} (kc {zd[1] * 0.1:.4f}, ki {zd[2]:.3f}, kw {zd[3] * 1e-7:.3g},"
        f" C {zd[4] * 1000:.0f} W) gives {fmt4(vd)}"
    )

    def build_e(z):
        kc, ki, kw, c, kappa = z * np.array([0.1, 1.0, 1e-7, 1000.0, 0.01])
        p = {"kc": kc, "ki": ki, "kw": kw, "const": c, "kappa_h": kappa}
        return vehicle_from_dict("leaf-2013", with_params(data, p))

    ze, ve = fit_accel_cruise(
        build_e,
        np.array([1.0, 1.0, 1.0, 0.6, 1.8]),
        np.array([0.2, 0.05, 0.0, 0.1, 0.25]),
        np.array([3.0, 5.0, 10.0, 1.5, 10.0]),
        modes,
        column="internal_w",
    )
    r_e = build_e(ze).battery.resistance_ohm
    print(
        "  (e) internal basis (battery I²R loss included), these four targets only,"
        f" kappa free: R = {r_e:.3f} ohm (kappa {ze[4] * 0.01:.4f} h) gives {fmt4(ve)}"
    )
    # (f) the thesis's three regeneration limits alone: the motor takes all the braking above
    # the minimum speed (regen_fraction held at 1), the other seven refitted
    no_share = with_params(data, {"regen_fraction": 1.0})
    seven = [k for k in FREE if k != "regen_fraction"]
    fit_f = fit_powertrain(no_share, modes, THESIS_BASIS, seven)
    m_f = metrics(with_params(no_share, fit_f), modes)
    pf = points(m_f)
    hi_f = max(m_f["_matrix"], key=lambda e: e.decel)
    print(
        "  (f) internal basis, regen_fraction held at 1 (torque/power/minimum-speed limits only),"
        f" the other seven refitted: model - thesis {' '.join(f'{x:+.2f}' for x in pf)} points"
        f" (worst {np.abs(pf).max():.2f}; decel max at {hi_f.accel_mps2} m/s2 /"
        f" {hi_f.cruise_kph} km/h); " + ", ".join(f"{k} {v:.4g}" for k, v in fit_f.items())
    )
    # (g) other readings of the deceleration efficiency, at the fitted constants
    decel_readings(data, modes, base)
    # (h) the minimum speed alone, the others held: where the deceleration minimum sits
    print("  (h) regen_min_speed_mps scanned, the other constants held (decel min: where):")
    cells = []
    for vmin in (0.5, 1.0, 1.5, 2.0, 2.5, 2.75, 3.0, 3.5, 4.0):
        mv = metrics(with_params(data, {"regen_min_speed_mps": vmin}), modes)
        lo_v = min(mv["_matrix"], key=lambda e: e.decel)
        worst = np.abs(points(mv)).max()
        cells.append(
            f"{vmin:.2f} m/s: {mv['decel_min'] * 100:.1f} % ({lo_v.accel_mps2}/{lo_v.cruise_kph}),"
            f" worst {worst:.2f}"
        )
    for i in range(0, len(cells), 3):
        print("      " + "; ".join(cells[i : i + 3]))


def decel_readings(data: dict, modes, base: dict) -> None:
    """Deceleration efficiency read three other ways than battery / wheel energy over the
    decelerating steps (ours, Fig. 2.13's endpoint slope): (i) least-squares slope of the
    cumulative battery vs wheel energy over those steps (Fig. 2.13's slope read as a fit),
    (ii) braking (negative wheel power) steps only, (iii) battery energy over the kinetic energy
    released, ½·m_i·v_c²."""
    veh = vehicle_from_dict("leaf-2013", data)
    col = f"{THESIS_BASIS}_w"
    acc0 = accessory_battery_w(veh, THESIS_BASIS)
    rows = []
    for e in base["_matrix"]:
        r = e.result
        dec = vehicle_state(r.steps.a_mps2, veh.predictive.accel_deadband_mps2) == STATE_DECEL
        w = (r.trace.wheel_w * r.steps.dt_s)[dec]
        b = ((getattr(r.trace, col) - acc0) * r.steps.dt_s)[dec]
        slope = np.polyfit(np.cumsum(w), np.cumsum(b), 1)[0]
        neg = w < 0
        ke = 0.5 * veh.glider.inertial_mass_kg * (e.cruise_kph * KPH) ** 2
        rows.append((e.decel, slope, b[neg].sum() / w[neg].sum(), -b.sum() / ke))
    rows = np.array(rows) * 100
    names = ("ours (energy ratio)", "(i) fitted slope", "(ii) braking steps only", "(iii) / KE")
    print("  (g) deceleration efficiency read other ways, fitted constants (thesis 71.4-84.3 %):")
    for j, name in enumerate(names):
        lo, hi = int(rows[:, j].argmin()), int(rows[:, j].argmax())
        mm = base["_matrix"]
        print(
            f"      {name:24s} {rows[lo, j]:5.1f} ({mm[lo].accel_mps2}/{mm[lo].cruise_kph})"
            f" - {rows[hi, j]:5.1f} ({mm[hi].accel_mps2}/{mm[hi].cruise_kph})"
        )


def print_matrix(mm) -> None:
    print("\n  mode matrix (accel / decel efficiency %; * = beyond the motor envelope)")
    print("  km/h  " + "  ".join(f"{a:>11} m/s2" for a in MATRIX_ACCELS_MPS2))
    for i, s in enumerate(MATRIX_SPEEDS_KPH):
        cells = []
        for j in range(len(MATRIX_ACCELS_MPS2)):
            e = mm[j * len(MATRIX_SPEEDS_KPH) + i]
            flag = " " if e.result.feasible else "*"
            cells.append(f"{e.accel * 100:5.1f}/{e.decel * 100:5.1f}{flag}   ")
        print(f"  {s:4d}  " + "  ".join(cells))
    lo = min(mm, key=lambda e: e.decel)
    hi = max(mm, key=lambda e: e.decel)
    print(
        f"  decel min at {lo.accel_mps2} m/s2 / {lo.cruise_kph} km/h,"
        f" max at {hi.accel_mps2} m/s2 / {hi.cruise_kph} km/h;"
        f" accel min at {min(mm, key=lambda e: e.accel).cruise_kph} km/h,"
        f" max at {max(mm, key=lambda e: e.accel).cruise_kph} km/h"
    )


def study_505(veh) -> None:
    print(
        "\n## 5. The 505 (thesis Table 2.2: cycle 2562 kJ, synthesis 2489 kJ, predictive 2595 kJ)"
    )
    # The thesis's own predictive form (the file's is the loss form, docs/fit_predictive.py).
    thesis = veh.predictive.as_form("thesis")
    slope = (0.857 - 0.313) / (110 * KPH)  # the thesis's endpoint line, 31.3 % to 85.7 %
    thesis_line = dataclasses.replace(
        thesis, cruise_intercept=0.313 - slope * 10 * KPH, cruise_slope_per_mps=slope
    )
    cyc = evaluate(load_cycle("udds505"), veh)
    print(
        "  trace                 net wheel  propel  terminal  internal  predictive+acc"
        "  pred vs internal  pred vs terminal  pred+acc, thesis line (vs internal)"
    )
    for name, prof in (
        ("cycle", load_cycle("udds505")),
        ("synthesis (moving)", synthesize_505()[0]),
        ("synthesis (rest-rest)", synthesize_505(moving_time=False)[0]),
    ):
        r = evaluate(prof, veh, coeffs=thesis)
        rt = evaluate(prof, veh, coeffs=thesis_line)
        print(
            f"  {name:21s} {r.tractive.net_j / 1e3:8.0f}  {r.tractive.propel_j / 1e3:6.0f}"
            f"  {r.terminal_j / 1e3:8.0f}  {r.internal_j / 1e3:8.0f}"
            f"  {r.predicted_total_j / 1e3:14.0f}"
            f"  {100 * (r.predicted_total_j / r.internal_j - 1):+14.1f} %"
            f"  {100 * (r.predicted_total_j / r.terminal_j - 1):+14.1f} %"
            f"  {rt.predicted_total_j / 1e3:8.0f}"
            f" ({100 * (rt.predicted_total_j / r.internal_j - 1):+.1f} %)"
            f"   terminal vs cycle {100 * (r.terminal_j / cyc.terminal_j - 1):+.1f} %"
        )
    print(f"  accessory {cyc.accessory_j / 1e3:.0f} kJ in each")


def main() -> None:
    with (VEHICLES_DIR / "leaf-2013.yaml").open() as fh:
        data = yaml.safe_load(fh)
    data = calibrate_glider(data)
    veh = vehicle_from_dict("leaf-2013", data)
    for a in (1.5, 2.5, 3.5):
        r = evaluate(constrained_mode(a, 0.1), veh)
        print(f"  check {a} m/s2 constrained mode: net wheel {r.tractive.net_j / 1e3:.1f} kJ")

    modes = [matrix_mode(a, s) for a in MATRIX_ACCELS_MPS2 for s in MATRIX_SPEEDS_KPH]
    data["final_drive"]["loss"]["fraction"]["value"] = FD_FRACTION
    data["battery"]["max_charge_w"]["value"] = MAX_CHARGE_W
    # the same fit on the terminal basis, for comparison (kappa does not enter there)
    fit_t = fit_powertrain(data, modes, "terminal", TERMINAL_FREE)
    m_t = metrics(with_params(data, fit_t), modes, "terminal")
    fitted = fit_powertrain(data, modes, THESIS_BASIS, list(FREE))
    data = with_params(data, fitted)
    m = metrics(data, modes)
    r_ohm = vehicle_from_dict("leaf-2013", data).battery.resistance_ohm
    print("\n## 2. Powertrain constants (fit to the thesis's six efficiency numbers, all 24 modes)")
    print(
        f"  basis: {THESIS_BASIS} (wheel vs battery internal energy, I2R loss included);"
        f" fixed: fd_fraction = {FD_FRACTION} (thesis Eq. 2-7), battery max_charge_w ="
        f" {MAX_CHARGE_W:.0f}, accessory {data['accessory_w']['value']:.0f} W"
    )
    print("  constant               internal fit   terminal fit   bounds")
    for k, v in fitted.items():
        lo, hi, _ = FREE[k]
        vt = f"{fit_t[k]:.6g}" if k in fit_t else "(no effect)"
        print(f"  {k:20s}   {v:12.6g}   {vt:>12s}   {lo:g} .. {hi:g}")
    print(f"  battery R = kappa V^2/E = {r_ohm:.4f} ohm (internal fit)")
    print(
        "\n  target          thesis   internal fit (model - thesis)   terminal fit (model - thesis)"
    )
    for k, t in TARGETS.items():
        print(
            f"  {k:14s}  {t * 100:6.1f} %   {m[k] * 100:6.1f} % ({(m[k] - t) * 100:+5.2f})"
            f"               {m_t[k] * 100:6.1f} % ({(m_t[k] - t) * 100:+5.2f})"
        )
    for name, mm_ in (("internal", m), ("terminal", m_t)):
        pt = points(mm_)
        print(
            f"  {name} fit: sum of squares {np.sum(pt**2):.2f} point2,"
            f" worst |model - thesis| {np.abs(pt).max():.2f} points"
        )
    print_matrix(m["_matrix"])
    diagnostics(data, modes, m)

    veh = vehicle_from_dict("leaf-2013", data)
    b0, b1, res = fit_cruise_line(veh, basis=THESIS_BASIS)
    print(
        f"\n## 4. Linear cruise efficiency fitted to the model ({THESIS_BASIS} basis,"
        " 10-120 km/h, 5 km/h steps)"
    )
    print(f"  eta_cruise(v) = {b0:.5f} + {b1:.6f} * v[m/s]   ({b1 / 3.6:.6f} per km/h)")
    print(
        f"  residuals: max |r| = {np.abs(res).max() * 100:.2f} points,"
        f" rms {np.sqrt(np.mean(res**2)) * 100:.2f}"
    )
    speeds = np.arange(10, 121, 10.0)
    eff = cruise_efficiency(veh, speeds * KPH, basis=THESIS_BASIS)
    print("  km/h  model  thesis-line  fitted-line")
    for s, e in zip(speeds, eff, strict=True):
        thesis = 0.313 + (0.857 - 0.313) * (s - 10) / 110
        print(
            f"  {s:4.0f}  {e * 100:5.1f}  {thesis * 100:5.1f}"
            f"        {(b0 + b1 * s * KPH) * 100:5.1f}"
        )
    pr = data["predictive"]
    pr["eta_cruise_intercept"]["value"] = round(float(b0), 5)
    pr["eta_cruise_slope_per_mps"]["value"] = round(float(b1), 6)
    mm = mode_matrix(vehicle_from_dict("leaf-2013", data), modes)
    own = [state_efficiencies(e.result, veh, basis=THESIS_BASIS) for e in mm]
    print(
        "  full model's own accel / decel efficiency over the matrix (feasible modes, mean):"
        f" {np.mean([o[0] for o in own]):.3f} / "
        f"{np.mean([o[1] for o, e in zip(own, mm, strict=True) if e.result.feasible]):.3f}"
    )
    study_505(vehicle_from_dict("leaf-2013", data))

    los = data["motor"]["losses"]
    print("\n## YAML values")
    print(
        yaml.safe_dump(
            {
                "rolling_c0": float(data["glider"]["rolling_c0"]["value"]),
                "drag_coef": float(data["glider"]["drag_coef"]["value"]),
                "fd_fraction": FD_FRACTION,
                "kc": float(f"{los['kc']['value']:.5g}"),
                "ki": float(f"{los['ki']['value']:.5g}"),
                "kw": float(f"{los['kw']['value']:.5g}"),
                "const": round(los["const"]["value"], 2),
                "regen_max_power_w": round(data["regen"]["max_power_w"]["value"], -1),
                "regen_min_speed_mps": round(data["regen"]["min_speed_mps"]["value"], 3),
                "regen_fraction": round(data["regen"]["fraction"]["value"], 4),
                "max_charge_w": MAX_CHARGE_W,
                "kappa_h": float(f"{data['battery']['resistance_kappa_h']['value']:.4g}"),
                "eta_cruise_intercept_fit": round(float(b0), 5),
                "eta_cruise_slope_per_mps_fit": round(float(b1), 6),
            },
            sort_keys=False,
        )
    )


if __name__ == "__main__":
    main()
