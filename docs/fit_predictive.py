"""Fit each vehicle's predictive coefficients, in both forms, and a new vehicle from public data.

Run: ``.venv/bin/python docs/fit_predictive.py > docs/fit_predictive.txt``

1. The loss form (the catalogue's, :mod:`app.energy.predictive`): bounded linear least
   squares to each vehicle's own full model, terminal basis, traction only, over the
   thesis's mode matrix driven on grades of −9…+9 % (:func:`app.energy.fit.training_steps`;
   steps beyond the motor envelope left out), the regeneration capped at the lower of the
   vehicle's regeneration and charge limits. Checked against the full model on the EPA
   cycles and at steady speed on grades.
2. The thesis form (the baseline): η_accel and η_decel energy-weighted over the thesis's
   level mode matrix (1.5/2.5/3.5 m/s² × 40–110 km/h, 5 s cruise; modes beyond the motor
   envelope left out), η_cruise(v) the least-squares line to the steady-speed cruise
   efficiency over 10–120 km/h (terminal basis). The Leaf's file keeps the thesis's own
   0.86 / 0.74 and its internal-basis line (docs/calibrate_leaf.py).
3. A new vehicle from public data: bolt-2017 as if it were new, fitted from the figures
   a user can look up (:func:`benchmarks.bench_predictive.public_figures`, here read off
   its full model), against its full-model fit.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.energy import evaluate, list_vehicles, load_cycle, load_vehicle, run_powertrain
from app.energy.analysis import KPH, fit_cruise_line, mode_matrix
from app.energy.fit import fit_loss_form, training_steps
from app.energy.predictive import (
    STATE_ACCEL,
    STATE_DECEL,
    predictive_power_w,
    predictive_traction_w,
    vehicle_state,
)
from app.energy.tractive import tractive_forces, tractive_power_w
from benchmarks.bench_predictive import PUBLIC_VEHICLE, RECIPES, public_figures, public_recipe

GRADES = (-0.08, -0.04, 0.0, 0.04, 0.08)
SPEEDS_KPH = (20.0, 50.0, 90.0)


def thesis_form(name: str) -> dict[str, float]:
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


def training_residual(veh, coeffs) -> tuple[float, float]:
    """(rms W, energy error %) of the loss form against the full model on the training steps."""
    st = training_steps()
    p = tractive_power_w(st.v_mps, st.a_mps2, st.grade, veh.glider)
    f = np.divide(p, st.v_mps, out=np.zeros_like(p), where=st.v_mps > 0)
    tr = run_powertrain(st.v_mps, f, veh)
    keep = ~(tr.over_motor | tr.over_battery)
    full = (tr.terminal_w - veh.accessory_w)[keep]
    pred = predictive_traction_w(p, st.v_mps, st.a_mps2, coeffs)[keep]
    dt = st.dt_s[keep]
    rms = float(np.sqrt(np.sum((pred - full) ** 2 * dt) / dt.sum()))
    return rms, 100.0 * float((pred - full) @ dt / (full @ dt))


def print_loss_form(veh, c) -> None:
    print("  form: loss")
    print(f"  eta_propel: {c.eta_propel:.5g}")
    print(f"  eta_regen: {c.eta_regen:.5g}")
    print(f"  loss_const_w: {c.loss_const_w:.5g}")
    print(f"  loss_speed_w_s_per_m: {c.loss_speed_w_s_per_m:.5g}")
    print(f"  loss_force_w_per_n2: {c.loss_force_w_per_n2:.5g}")
    print(f"  regen_max_power_w: {c.regen_max_power_w:.0f}")


def checks(veh, coeffs) -> None:
    """Predictive (both forms) vs full model, traction only, on cycles and steady grades."""
    thesis = coeffs.as_form("thesis")
    print("  cycle      full kJ   loss form   thesis form   (traction only, terminal basis)")
    for name in ("udds", "hwfet", "udds505"):
        r = evaluate(load_cycle(name), veh, coeffs=coeffs)
        rt = evaluate(load_cycle(name), veh, coeffs=thesis)
        full = r.traction_terminal_j
        print(f"  {name:8s} {full / 1e3:9.1f}   {100 * (r.predictive_j / full - 1):+7.1f} %"
              f"   {100 * (rt.predictive_j / full - 1):+9.1f} %")  # fmt: skip
    print("  steady Wh/km full / loss form / thesis form:")
    for kph in SPEEDS_KPH:
        v = np.full(len(GRADES), kph * KPH)
        g = np.array(GRADES)
        f = tractive_forces(v, np.zeros_like(v), g, veh.glider).total_n
        full = run_powertrain(v, f, veh).terminal_w - veh.accessory_w
        loss = predictive_power_w(v, 0.0, g, veh, coeffs=coeffs)
        th = predictive_power_w(v, 0.0, g, veh, coeffs=thesis)
        cells = "  ".join(
            f"{gr * 100:+.0f} %: {a / v[0] / 3.6:.0f}/{b / v[0] / 3.6:.0f}/{c / v[0] / 3.6:.0f}"
            for gr, a, b, c in zip(GRADES, full, loss, th, strict=True)
        )
        print(f"    {kph:3.0f} km/h  {cells}")


def main() -> None:
    print("## 1. Loss form fitted to each vehicle's full model (YAML values)")
    print(f"training steps: {training_steps().dt_s.size} (mode matrix on grades, 0.2 s)")
    for name in list_vehicles():
        veh = load_vehicle(name)
        c = fit_loss_form(veh)
        rms, bias = training_residual(veh, c)
        print(f"\n{name}: rms residual {rms:.0f} W over the training steps, energy {bias:+.2f} %")
        print_loss_form(veh, c)
        checks(veh, c)

    print("\n## 2. Thesis form (the baseline), fitted on level road")
    print("vehicle     eta_accel eta_decel  cruise: intercept slope(s/m)  max|resid| rms")
    for name in list_vehicles():
        f = thesis_form(name)
        print(
            f"{name:11s} {f['eta_accel']:.4f}    {f['eta_decel']:.4f}     {f['intercept']:.5f}"
            f"   {f['slope_per_mps']:.6f}    {f['max_resid']:.4f}  {f['rms_resid']:.4f}"
        )
    print("(leaf-2013's file keeps the thesis's 0.86 / 0.74 and the internal-basis line of")
    print(" docs/calibrate_leaf.txt section 4; the others use the values above)")

    print(f"\n## 3. {PUBLIC_VEHICLE} as if it were new: fitted from public figures alone")
    veh = load_vehicle(PUBLIC_VEHICLE)
    fig = public_figures(veh)
    print("figures (read off its full model, standing in for published data):")
    for name, j in fig["cycles"]:
        km = load_cycle(name).distance_m / 1e3
        print(f"  {name}: DC traction energy {j / 1e3:.1f} kJ ({j / 3.6e3 / km:.1f} Wh/km)")
    for kph, grade, w in fig["steady"]:
        print(f"  steady {kph:.0f} km/h, {grade * 100:.0f} % grade: DC traction power {w:.0f} W")
    print(f"  peak drivetrain efficiency: {fig['peak_efficiency']:.4f}")
    own = fit_loss_form(veh)
    for recipe in RECIPES:
        c = public_recipe(veh, recipe).predictive
        print(f"\nrecipe {recipe!r}:")
        print_loss_form(veh, c)
        checks(veh, c)
    print("\nfull-model fit (section 1), for comparison:")
    print_loss_form(veh, own)


if __name__ == "__main__":
    main()
