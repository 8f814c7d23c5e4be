"""Our Zoe models against FASTSim 3's own simulation of the same Zoe.

For UDDS, HWFET and steady speeds 10–120 km/h (600 s each, level): FASTSim's
battery terminal (electrical) energy beside our full-model terminal energy and
our predictive + accessory energy, with differences in %. Also the Leaf's
predictive coefficients applied to the Zoe against the Zoe's own coefficients.
"""

from __future__ import annotations

import numpy as np

from app.energy import evaluate, load_cycle, load_vehicle
from app.profile import SpeedProfile

ZOE_RESOURCE = "2022_Renault_Zoe_ZE50_R135.yaml"


def fastsim_terminal_j(t_s: np.ndarray, v_mps: np.ndarray) -> tuple[float, float]:
    """FASTSim's battery terminal energy (J) and distance (m) for a level trace."""
    import fastsim

    veh = fastsim.Vehicle.from_resource(ZOE_RESOURCE)
    veh.set_save_interval(1)
    cyc = fastsim.Cycle.from_dict(
        {"time_seconds": t_s.tolist(), "speed_meters_per_second": v_mps.tolist()}
    )
    sd = fastsim.SimDrive(veh, cyc)
    sd.walk()
    d = sd.to_dict()
    res = d["veh"]["pt_type"]["BEV"]["res"]["history"]
    return float(res["energy_out_electrical_joules"][-1]), float(
        d["veh"]["history"]["dist_meters"][-1]
    )


def traces() -> list[tuple[str, SpeedProfile]]:
    out = [(name, load_cycle(name)) for name in ("udds", "hwfet")]
    for kph in range(10, 121, 10):
        # FASTSim starts from rest: ramp up at 1 m/s², then hold the speed for 600 s
        t = np.arange(0.0, 641.0)
        v = np.minimum(t * 1.0, kph / 3.6)
        out.append((f"steady {kph} km/h", SpeedProfile.from_speed_trace(t, v)))
    return out


def compare() -> list[dict]:
    zoe = load_vehicle("zoe-2022")
    leaf_coeffs = load_vehicle("leaf-2013").predictive
    rows = []
    for name, prof in traces():
        fs_j, fs_m = fastsim_terminal_j(prof.t_s, prof.v_mps)
        ours = evaluate(prof, zoe)
        leafc = evaluate(prof, zoe, coeffs=leaf_coeffs)
        rows.append(
            {
                "trace": name,
                "fastsim_kj": fs_j / 1e3,
                "dist_ratio": prof.distance_m / fs_m,
                "full_kj": ours.terminal_j / 1e3,
                "pred_kj": ours.predicted_total_j / 1e3,
                "leafc_kj": leafc.predicted_total_j / 1e3,
            }
        )
    return rows


def main() -> None:
    rows = compare()
    print(
        f"{'trace':16s} {'FASTSim kJ':>10} {'full kJ':>9} {'Δ%':>6} {'pred+acc':>9} {'Δ%':>6}"
        f" {'Leaf-coef':>9} {'Δ%':>6}"
    )
    for r in rows:
        f = r["fastsim_kj"]
        print(
            f"{r['trace']:16s} {f:10.1f} {r['full_kj']:9.1f} {100 * (r['full_kj'] / f - 1):6.1f}"
            f" {r['pred_kj']:9.1f} {100 * (r['pred_kj'] / f - 1):6.1f}"
            f" {r['leafc_kj']:9.1f} {100 * (r['leafc_kj'] / f - 1):6.1f}"
        )
