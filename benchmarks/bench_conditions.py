"""How payload and climate change the eco pick and the reachability on Andorra.

``python -m benchmarks conditions [--pairs=N] [--seed=S] [--vehicle=NAME]``

Seeded Andorra pairs (``bench_route.pairs_in_band``, ≥ 1 km apart), k = 3, signals
expected, each routed for the vehicle as its file gives it and under each condition
(a payload, cold, heat). Per condition: how much the eco route's energy grows, on how
many pairs the eco route is another path, and how that path trades time for energy
against the base pick (the base pick re-evaluated under the condition), and how many
pairs a 20 % start charge reaches with the 10 % reserve.
"""

from __future__ import annotations

import sys

import numpy as np

from app.energy import load_vehicle
from app.energy.climate import with_conditions
from app.graph import load_region
from app.routing.router import RegionRouter, RouteOptions
from benchmarks.bench_route import pairs_in_band

CONDITIONS = {
    "base": {},
    "+400 kg": {"payload_kg": 400.0},
    "-10 °C": {"ambient_c": -10.0},
    "35 °C": {"ambient_c": 35.0},
    "+400 kg, -10 °C": {"payload_kg": 400.0, "ambient_c": -10.0},
}
SOC_START_PCT = 20.0


def _opt(argv: list[str], name: str, default: str) -> str:
    for a in argv:
        if a.startswith(name + "="):
            return a.split("=", 1)[1]
    return default


def measure(n_pairs: int, seed: int, vehicle_name: str) -> dict:
    rr = RegionRouter(load_region("andorra"))
    base_vehicle = load_vehicle(vehicle_name)
    options = RouteOptions(signals="expected", k=3, soc_start_pct=SOC_START_PCT)
    pairs = pairs_in_band(rr.region, np.random.default_rng(seed), n_pairs, band_m=(1000.0, np.inf))
    snaps = [(rr.snap(*o), rr.snap(*d)) for o, d, _ in pairs]
    out: dict[str, list[dict]] = {name: [] for name in CONDITIONS}
    base_paths = []
    for o, d in snaps:
        (eco, *_), _ = rr.route(o, d, base_vehicle, options)
        base_paths.append(eco)
    for name, cond in CONDITIONS.items():
        veh = with_conditions(base_vehicle, **cond)
        for (o, d), base in zip(snaps, base_paths, strict=True):
            routes, _ = rr.route(o, d, veh, options)
            eco = next(r for r in routes if r.flags.get("eco"))
            again = rr.evaluate_path(base.edges, veh, options, start_offset_m=base.start_offset_m,
                                     end_offset_m=base.end_offset_m)  # fmt: skip
            out[name].append({
                "energy_ratio": eco.energy_j / base.energy_j if base.energy_j > 1e4 else np.nan,
                "changed": eco.edges != base.edges,
                "saving_pct": 100 * (again.energy_j - eco.energy_j)
                / max(abs(again.energy_j), 3.6e5),
                "time_pct": 100 * (eco.ttt_s - again.ttt_s) / again.ttt_s,
                "reachable": bool(eco.battery.reachable),
                "km": base.distance_m / 1000,
            })  # fmt: skip
    return {"rows": out, "seed": seed, "vehicle": vehicle_name, "n": len(snaps)}


def print_results(res: dict) -> None:
    print(f"\n{res['vehicle']}, {res['n']} Andorra pairs (seed {res['seed']}, >= 1 km "
          f"apart), k = 3, signals expected; reachable: from {SOC_START_PCT:g} % with the 10 % "
          "reserve\n")  # fmt: skip
    print("| condition | eco energy / base, median | eco route changed | of those: energy "
          "saved against the base pick, median / max | time against it, median | "
          "reachable |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    for name, rows in res["rows"].items():
        ratio = np.nanmedian([r["energy_ratio"] for r in rows])
        ch = [r for r in rows if r["changed"]]
        saved = [r["saving_pct"] for r in ch]
        times = [r["time_pct"] for r in ch]
        reach = sum(r["reachable"] for r in rows)
        sv = f"{np.median(saved):.2f} % / {np.max(saved):.2f} %" if ch else "–"
        tm = f"{np.median(times):+.2f} %" if ch else "–"
        share = 100 * len(ch) / len(rows)
        print(f"| {name} | {ratio:.3f} | {len(ch)} of {len(rows)} ({share:.0f} %) | {sv} | "
              f"{tm} | {reach} of {len(rows)} |")  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    print_results(measure(int(_opt(argv, "--pairs", "100")), int(_opt(argv, "--seed", "2051")),
                          _opt(argv, "--vehicle", "leaf-2013")))  # fmt: skip


if __name__ == "__main__":
    main()
