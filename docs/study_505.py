"""Why is the Leaf's 505 terminal energy 12 % above the thesis's 2562 kJ? (issue 11, item 4)

Run: ``.venv/bin/python docs/study_505.py > docs/study_505.txt`` (a few minutes)

1. Where the 505 cycle's energy goes in the calibrated Leaf (losses by term).
2. What the thesis's own *predictive* figure pins. The thesis's predictive energy of
   the 505 synthesis (2595 kJ) uses published coefficients (0.86, 0.74 and the cruise
   line through 31.3 % at 10 km/h and 85.7 % at 120 km/h), so it depends on the glider,
   the accessory and the profile only, not on the powertrain: a probe of the glider.
3. Each lost parameter moved, the rest refitted: the glider to the 110.4 / 93.4 kJ pair
   (thesis §1.7) and the powertrain constants to the six efficiency numbers (thesis §2.7;
   a local least squares from the file's constants, the calibration's bounds), then the
   505 cycle's terminal energy, the synthesis's (thesis −2.8 %) and the thesis-form
   predictive's (thesis +4.4 % over the synthesis's full model). Parameters: the
   accessory, the mass, the road load's linear term B (the pair fixes A and C given B),
   the battery (capacity and voltage), and the final-drive loss fraction (Eq. 2-7, held
   at 0.012 by the calibration), with the windage bound the calibration used and wider.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import io
import sys
from pathlib import Path

import numpy as np
import yaml
from scipy.optimize import least_squares

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import calibrate_leaf as cal  # docs/calibrate_leaf.py: the calibration's own functions

from app.energy import evaluate, load_cycle, vehicle_from_dict
from app.energy.analysis import (
    KPH,
    MATRIX_ACCELS_MPS2,
    MATRIX_SPEEDS_KPH,
    THESIS_BASIS,
    fit_cruise_line,
    matrix_mode,
)
from app.energy.predictive import vehicle_state
from app.energy.study505 import synthesize_505
from app.energy.vehicle import G_MPS2, VEHICLES_DIR

THESIS = {"cycle_kj": 2562.0, "synthesis_kj": 2489.0, "predictive_kj": 2595.0}
MODES = [matrix_mode(a, s) for a in MATRIX_ACCELS_MPS2 for s in MATRIX_SPEEDS_KPH]
CYCLE = load_cycle("udds505")
SYNTH = synthesize_505()[0]


def leaf_data() -> dict:
    with (VEHICLES_DIR / "leaf-2013.yaml").open(encoding="utf-8") as fh:
        return yaml.safe_load(fh)


def thesis_line(veh):
    """The thesis's published predictive coefficients: 0.86, 0.74, the endpoint line."""
    slope = (0.857 - 0.313) / (110 * KPH)
    return dataclasses.replace(veh.predictive.as_form("thesis"), eta_accel=0.86, eta_decel=0.74,
                               cruise_intercept=0.313 - slope * 10 * KPH,
                               cruise_slope_per_mps=slope)  # fmt: skip


def figures(data: dict) -> dict:
    """The 505 figures of a vehicle dict: cycle and synthesis terminal, thesis-form predictive."""
    veh = vehicle_from_dict("leaf-2013", data)
    cyc = evaluate(CYCLE, veh)
    syn = evaluate(SYNTH, veh, coeffs=veh.predictive.as_form("thesis"))
    syn_line = evaluate(SYNTH, veh, coeffs=thesis_line(veh))
    return {
        "cycle_kj": cyc.terminal_j / 1e3,
        "synthesis_kj": syn.terminal_j / 1e3,
        "synth_vs_cycle_pct": 100 * (syn.terminal_j / cyc.terminal_j - 1),
        "pred_line_kj": syn_line.predicted_total_j / 1e3,
        "pred_fit_vs_full_pct": 100 * (syn.predicted_total_j / syn.internal_j - 1),
        "net_wheel_kj": cyc.tractive.net_j / 1e3,
    }


def refit(data: dict, free: list[str], bounds: dict | None = None) -> tuple[dict, float]:
    """The powertrain constants ``free`` refitted to the six (local least squares from the
    current values), after the glider is refitted to the pair; returns (data, worst points)."""
    with contextlib.redirect_stdout(io.StringIO()):
        data = cal.calibrate_glider(copy.deepcopy(data))
    rng = {k: (cal.FREE[k][0], cal.FREE[k][1], cal.FREE[k][2]) for k in cal.FREE}
    rng["fd_fraction"] = (0.0, 0.03, 0.01)
    rng.update(bounds or {})
    get = {
        "kc": lambda d: d["motor"]["losses"]["kc"]["value"],
        "ki": lambda d: d["motor"]["losses"]["ki"]["value"],
        "kw": lambda d: d["motor"]["losses"]["kw"]["value"],
        "const": lambda d: d["motor"]["losses"]["const"]["value"],
        "regen_min_speed_mps": lambda d: d["regen"]["min_speed_mps"]["value"],
        "regen_max_power_w": lambda d: d["regen"]["max_power_w"]["value"],
        "kappa_h": lambda d: d["battery"]["resistance_kappa_h"]["value"],
        "regen_fraction": lambda d: d["regen"]["fraction"]["value"],
        "fd_fraction": lambda d: d["final_drive"]["loss"]["fraction"]["value"],
    }
    scale = np.array([rng[k][2] for k in free])
    lo = np.array([rng[k][0] for k in free]) / scale
    hi = np.array([rng[k][1] for k in free]) / scale
    z0 = np.clip(np.array([get[k](data) for k in free]) / scale, lo, hi)

    def resid(z):
        p = dict(zip(free, z * scale, strict=True))
        return cal.points(cal.metrics(cal.with_params(data, p), MODES))

    sol = least_squares(resid, z0, bounds=(lo, hi), diff_step=1e-3, max_nfev=400)
    out = cal.with_params(data, dict(zip(free, sol.x * scale, strict=True)))
    return out, float(np.abs(resid(sol.x)).max())


def losses(data: dict) -> None:
    veh = vehicle_from_dict("leaf-2013", data)
    r = evaluate(CYCLE, veh)
    st, tr, dt = r.steps, r.trace, r.steps.dt_s
    w_m = veh.final_drive_ratio * st.v_mps / veh.glider.wheel_radius_m
    turning = w_m > 0
    torque = np.divide(tr.motor_mech_w, w_m, out=np.zeros_like(w_m), where=turning)
    mot = veh.motor
    terms = {
        "constant C (654 W while moving)": np.where(turning, mot.const_w, 0.0) @ dt,
        "final drive f·T_max·ω": (veh.final_drive_loss_torque_nm * w_m) @ dt,
        "copper kc·T²": np.where(turning, mot.kc_w_per_nm2 * torque**2, 0.0) @ dt,
        "iron ki·ω + windage kw·ω³": np.where(turning, mot.ki_w_s * w_m + mot.kw_w_s3 * w_m**3, 0)
        @ dt,
        "friction brakes": -(tr.friction_brake_w @ dt),
    }
    print("## 1. The 505 cycle in the calibrated Leaf")
    print(f"  {CYCLE.distance_m / 1e3:.2f} km, {CYCLE.duration_s:.0f} s"
          f" ({dt[st.v_mps > 0].sum():.0f} s moving)")  # fmt: skip
    print(f"  wheels: net {r.tractive.net_j / 1e3:.0f} kJ, propel {r.tractive.propel_j / 1e3:.0f},"
          f" brake {r.tractive.brake_j / 1e3:.0f}")  # fmt: skip
    acc_kj, int_kj = r.accessory_j / 1e3, r.internal_j / 1e3
    print(f"  terminal {r.terminal_j / 1e3:.0f} kJ = traction {r.traction_terminal_j / 1e3:.0f}"
          f" + accessory {acc_kj:.0f}; internal {int_kj:.0f} kJ")  # fmt: skip
    loss_kj = (r.traction_terminal_j - r.tractive.net_j) / 1e3
    print(f"  powertrain losses (traction - net wheel) {loss_kj:.0f} kJ:")
    for k, j in terms.items():
        print(f"    {k:34s} {j / 1e3:6.0f} kJ")
    gap = r.terminal_j / 1e3 - THESIS["cycle_kj"]
    print(f"  gap to the thesis's 2562 kJ: {gap:.0f} kJ ({100 * gap / THESIS['cycle_kj']:+.1f} %)")


def predictive_probe(data: dict) -> None:
    veh = vehicle_from_dict("leaf-2013", data)
    c = thesis_line(veh)
    r = evaluate(SYNTH, veh, coeffs=c)
    st = vehicle_state(r.steps.a_mps2, c.accel_deadband_mps2)
    dt = r.steps.dt_s
    part = {k: (float(r.trace.wheel_w[st == s] @ dt[st == s]) / 1e3,
                float(r.predictive_w[st == s] @ dt[st == s]) / 1e3)
            for k, s in (("accelerating", 1), ("cruising", 0), ("decelerating", -1))}  # fmt: skip
    print("\n## 2. The thesis's predictive figure as a probe of the glider")
    print("  505 synthesis, thesis coefficients (0.86, 0.74, endpoint cruise line):")
    print("  wheel kJ -> predictive kJ")
    for k, (w, p) in part.items():
        print(f"    {k:13s} {w:7.0f} -> {p:7.0f}")
    acc = r.accessory_j / 1e3
    total = r.predicted_total_j / 1e3
    print(f"  predictive {r.predictive_j / 1e3:.0f} kJ + accessory {acc:.0f} = {total:.0f} kJ"
          f" against the thesis's {THESIS['predictive_kj']:.0f} kJ"
          f" ({100 * (total / THESIS['predictive_kj'] - 1):+.1f} %)")  # fmt: skip
    fixed = part["accelerating"][1] + part["decelerating"][1]
    for label, a in (("with the 300 W accessory", acc), ("without accessory", 0.0)):
        need = THESIS["predictive_kj"] - a - fixed
        print(f"  {label}: 2595 kJ needs the cruising part at {need:.0f} kJ, a mean cruise"
              f" efficiency of {part['cruising'][0] / need * 100:.1f} % (the endpoint line gives"
              f" {part['cruising'][0] / part['cruising'][1] * 100:.1f} %)")  # fmt: skip
    # what the road load alone would have to be: scale the cruise and accel wheel energy
    print(
        "  the pair (110.4 / 93.4 kJ) fixes the road-load work of a stop-to-stop mode; a mass"
        " change moves only the accelerating/decelerating parts:"
    )
    for mass in (1300.0, 1493.0, 1588.0):
        d = copy.deepcopy(data)
        d["glider"]["mass_kg"]["value"] = mass
        d["glider"]["rolling_c1_s_per_m"]["value"] = 0.709 / (mass * G_MPS2)
        with contextlib.redirect_stdout(io.StringIO()):
            d = cal.calibrate_glider(d)
        v = vehicle_from_dict("leaf-2013", d)
        rr = evaluate(SYNTH, v, coeffs=thesis_line(v))
        print(f"    m = {mass:.0f} kg: predictive + accessory {rr.predicted_total_j / 1e3:.0f} kJ")


def scans(base: dict) -> None:
    print("\n## 3. Lost parameters moved, glider and powertrain refitted")
    print(
        "  case                                   worst pt  cycle kJ   synth kJ (vs cycle)"
        "  pred line kJ  pred/full synth  net wheel"
    )
    free = list(cal.FREE)

    def show(label, d, worst):
        f = figures(d)
        print(f"  {label:38s} {worst:7.2f}  {f['cycle_kj']:8.0f}   {f['synthesis_kj']:6.0f}"
              f" ({f['synth_vs_cycle_pct']:+.1f} %)   {f['pred_line_kj']:8.0f}"
              f"      {f['pred_fit_vs_full_pct']:+5.1f} %"
              f"     {f['net_wheel_kj']:6.0f}")  # fmt: skip

    print(
        "  thesis                                     --      2562     2489 (-2.8 %)       2595"
        "        +4.4 %        --"
    )
    worst0 = float(np.abs(cal.points(cal.metrics(base, MODES))).max())
    show("file (as calibrated)", base, worst0)
    for acc in (0.0, 150.0):
        d = cal.with_params(base, {"accessory_w": acc})
        show(f"accessory {acc:.0f} W (no refit needed)", d, worst0)
    for mass in (1493.0, 1400.0, 1700.0):
        d = copy.deepcopy(base)
        d["glider"]["mass_kg"]["value"] = mass
        d["glider"]["rolling_c1_s_per_m"]["value"] = 0.709 / (mass * G_MPS2)
        d, worst = refit(d, free)
        show(f"mass {mass:.0f} kg", d, worst)
    for b in (0.0, 2.0):
        d = copy.deepcopy(base)
        d["glider"]["rolling_c1_s_per_m"]["value"] = b / (1588.0 * G_MPS2)
        d, worst = refit(d, free)
        show(f"road load B = {b:.1f} N s/m (EPA ~0.709)", d, worst)
    for cap_wh in (20000.0, 30000.0):
        d = copy.deepcopy(base)
        d["battery"]["capacity_wh"]["value"] = cap_wh
        d, worst = refit(d, free)
        show(f"battery {cap_wh / 1000:.0f} kWh (kappa refitted)", d, worst)
    d = copy.deepcopy(base)
    d["battery"]["voltage_v"]["value"] = 400.0
    d, worst = refit(d, free)
    show("battery 400 V (kappa refitted)", d, worst)
    for fd in (0.006, 0.003, 0.0):
        d = cal.with_params(base, {"fd_fraction": fd})
        d, worst = refit(d, free)
        show(f"final drive {fd:.3f} (calibration's bounds)", d, worst)
    for fd in (0.006, 0.0):
        d = cal.with_params(base, {"fd_fraction": fd})
        d, worst = refit(d, free, {"kw": (0.0, 1e-5, 1e-6)})
        show(f"final drive {fd:.3f}, windage to 1e-5", d, worst)
    d, worst = refit(base, [*free, "fd_fraction"], {"kw": (0.0, 1e-5, 1e-6)})
    fd = d["final_drive"]["loss"]["fraction"]["value"]
    show(f"final drive free ({fd:.4f}), windage to 1e-5", d, worst)
    d2 = cal.with_params(d, {"accessory_w": 0.0})
    show("  ... and accessory 0 W", d2, worst)


def linear_vs_cubic(base: dict) -> None:
    """The six do not tell a speed-proportional loss (final drive f·T_max·ω, iron ki·ω) from a
    cubic one (kw·ω³): along that family the 505 moves. Each row: the final-drive fraction
    held, the rest refitted with the windage bound widened; the thesis-form predictive with
    the line refitted to that model (as the thesis fitted its own)."""
    print("\n## 4. The speed-proportional / cubic split (windage bound 0-1e-5)")
    print(
        "  fd     kw        ki     worst pt | acc 300 W: cycle  synth (vs)"
        "  pred own line (vs synth) | acc 0 W: cycle  synth  pred own line"
    )
    print(
        "  thesis                              |                                                "
        " |          2562   2489 (-2.8 %)  2595 (+4.4 %)"
    )
    free = list(cal.FREE)
    for fd in (0.012, 0.008, 0.004, 0.0012, 0.0):
        d = cal.with_params(base, {"fd_fraction": fd})
        d, worst = refit(d, free, {"kw": (0.0, 1e-5, 1e-6)})
        cells = []
        for acc in (300.0, 0.0):
            da = cal.with_params(d, {"accessory_w": acc})
            veh = vehicle_from_dict("leaf-2013", da)
            b0, b1, _ = fit_cruise_line(veh, basis=THESIS_BASIS)
            own = dataclasses.replace(veh.predictive.as_form("thesis"), eta_accel=0.86,
                                      eta_decel=0.74, cruise_intercept=b0,
                                      cruise_slope_per_mps=b1)  # fmt: skip
            cyc = evaluate(CYCLE, veh).terminal_j / 1e3
            syn = evaluate(SYNTH, veh, coeffs=own)
            cells.append((cyc, syn.terminal_j / 1e3, syn.predicted_total_j / 1e3,
                          syn.internal_j / 1e3))  # fmt: skip
        los = d["motor"]["losses"]
        (c3, s3, p3, i3), (c0, s0, p0, i0) = cells
        print(f"  {fd:.4f} {los['kw']['value']:.2e}  {los['ki']['value']:.3f}  {worst:5.2f}   |"
              f"        {c3:5.0f}  {s3:5.0f} ({100 * (s3 / c3 - 1):+.1f} %)  {p3:5.0f}"
              f" ({100 * (p3 / i3 - 1):+.1f} %)    |      {c0:5.0f}  {s0:5.0f}"
              f" ({100 * (s0 / c0 - 1):+.1f} %)  {p0:5.0f}"
              f" ({100 * (p0 / i0 - 1):+.1f} %)")  # fmt: skip


FASTSIM_LEAF = "2016 Nissan Leaf 30 kWh thrml.yaml"


def fastsim_leaf() -> None:
    """An independent public model of a Leaf: FASTSim 3.1's bundled 2016 Leaf (30 kWh; the
    2013's body and motor rating), its battery electrical energy on the same cycles."""
    import fastsim

    print(f"\n## 5. FASTSim 3.1's {FASTSIM_LEAF.removesuffix('.yaml')}: battery electrical energy")
    for name in ("udds505", "udds", "hwfet"):
        prof = load_cycle(name)
        cells = []
        for aux_w in (None, 0.0):
            d = fastsim.Vehicle.from_resource(FASTSIM_LEAF).to_dict()
            if aux_w is not None:
                d["pwr_aux_base_watts"] = aux_w
            veh = fastsim.Vehicle.from_dict(d)
            veh.set_save_interval(1)
            trace = {
                "time_seconds": prof.t_s.tolist(),
                "speed_meters_per_second": prof.v_mps.tolist(),
            }
            cyc = fastsim.Cycle.from_dict(trace)
            sd = fastsim.SimDrive(veh, cyc)
            sd.walk()
            hist = sd.to_dict()["veh"]["pt_type"]["BEV"]["res"]["history"]
            cells.append(float(hist["energy_out_electrical_joules"][-1]) / 1e3)
        print(
            f"  {name:8s} {cells[0]:6.0f} kJ with its 250 W accessory"
            f" ({cells[0] / 3.6 / (prof.distance_m / 1e3):.0f} Wh/km), {cells[1]:6.0f} kJ without"
        )


def main() -> None:
    base = leaf_data()
    losses(base)
    predictive_probe(base)
    scans(base)
    linear_vs_cubic(base)
    fastsim_leaf()


if __name__ == "__main__":
    main()
