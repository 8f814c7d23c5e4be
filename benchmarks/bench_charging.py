"""Charging plans on the big region: how long they take, what they stop for, how far the
search's model is from finer ones, and whether the plans hold when driven.

``python -m benchmarks charging [--pairs=N] [--seed=S] [--vehicle=NAME] [--soc=PCT]
[--region=NAME]`` (default the 10^6-edge big region, built by ``python -m benchmarks
big_region``; its stations file gives every real fuel station of the copied extracts a
50 kW CCS/CHAdeMO charger).

Seeded pairs 40–90 km apart as the crow flies, routed with ``charging: plan`` from
``--soc`` (default 15 %) with the 10 % reserve, signals expected: only pairs whose direct
routes all fall below the reserve are counted (trips longer than the charge). For each:

* the plan's wall time and its stops, trip and charging time;
* **holds**: each leg evaluated again on its own (``RegionRouter.evaluate_path`` from
  the SoC it departs with) stays at or above the reserve and arrives as the plan says;
* **gap**: the same search with a finer SoC step (0.1 % against 0.5 %) and with twice
  the candidate stations (48 against 24): the plan's trip time against theirs.
"""

from __future__ import annotations

import statistics
import sys
import time
from dataclasses import replace

import numpy as np

from app.energy import load_vehicle
from app.graph import load_region
from app.routing import charging as C
from app.routing.router import RegionRouter, RouteOptions
from benchmarks.bench_route import pairs_in_band


def _opt(argv: list[str], name: str, default: str) -> str:
    for a in argv:
        if a.startswith(name + "="):
            return a.split("=", 1)[1]
    return default


def _trip_s(route) -> float:
    return route.ttt_s + sum(s.charge_s for s in route.charge_stops)


def _variant(rr, so, sd, vehicle, options, **consts):
    saved = {k: getattr(C, k) for k in consts}
    try:
        for k, v in consts.items():
            setattr(C, k, v)
        route, _ = C.plan_charging(rr, so, sd, vehicle, options)
        return _trip_s(route)
    except C.NoChargingPlan:
        return float("nan")
    finally:
        for k, v in saved.items():
            setattr(C, k, v)


def _holds(rr, route, vehicle, options) -> tuple[bool, float]:
    """Every leg from its departure SoC: at or above the reserve, and its arrival SoC's
    largest difference from the plan's (percentage points)."""
    cuts = [0, *(s.at_edge for s in route.charge_stops), len(route.edges)]
    socs = [options.soc_start_pct, *(s.soc_depart_pct for s in route.charge_stops)]
    arrive = [*(s.soc_arrive_pct for s in route.charge_stops), route.battery.soc_arrival_pct]
    ok, worst = True, 0.0
    for k in range(len(cuts) - 1):
        edges = route.edges[cuts[k] : cuts[k + 1]]
        so = route.start_offset_m if k == 0 else 0.0
        eo = (route.end_offset_m if k == len(cuts) - 2
              else float(rr.region.edge_length_m[edges[-1]]))  # fmt: skip
        leg = rr.evaluate_path(edges, vehicle, replace(options, soc_start_pct=socs[k],
                                                       soc_reserve_pct=0.0, k=1),
                               start_offset_m=so, end_offset_m=eo)  # fmt: skip
        ok &= leg.battery.soc_min_pct >= options.soc_reserve_pct - 1e-6
        worst = max(worst, abs(leg.battery.soc_arrival_pct - arrive[k]))
    return ok, worst


def measure(region_name: str, n_pairs: int, seed: int, vehicle_name: str, soc: float,
            log=print) -> dict:  # fmt: skip
    region = load_region(region_name)
    rr = RegionRouter(region)
    vehicle = load_vehicle(vehicle_name)
    options = RouteOptions(signals="expected", k=3, soc_start_pct=soc, soc_reserve_pct=10.0)
    rng = np.random.default_rng(seed)
    rows, skipped = [], {"reachable": 0}
    rr.weights(vehicle, options)
    for o, d, crow in pairs_in_band(region, rng, n_pairs, band_m=(40_000.0, 90_000.0)):
        so, sd = rr.snap(*o), rr.snap(*d)
        t0 = time.perf_counter()
        routes, _ = C.route_with_charging(rr, so, sd, vehicle, options)
        wall = time.perf_counter() - t0
        if any(r.battery.reachable and not r.flags.get("charging") for r in routes):
            skipped["reachable"] += 1
            continue
        plan = routes[0]
        if not plan.flags.get("charging"):
            why = plan.message.rpartition("no charging plan: ")[2].split(" (")[0][:70]
            skipped[f"no plan: {why}"] = skipped.get(f"no plan: {why}", 0) + 1
            continue
        holds, worst = _holds(rr, plan, vehicle, options)
        trip = _trip_s(plan)
        fine = _variant(rr, so, sd, vehicle, options, SOC_STEP_PCT=0.1)
        wide = _variant(rr, so, sd, vehicle, options, MAX_CANDIDATES=48)
        rows.append({"crow_km": crow / 1000, "km": plan.distance_m / 1000, "wall_s": wall,
                     "stops": len(plan.charge_stops), "trip_min": trip / 60,
                     "charge_min": sum(s.charge_s for s in plan.charge_stops) / 60,
                     "holds": holds, "worst_pp": worst,
                     "gap_fine_pct": 100 * (trip - fine) / fine,
                     "gap_wide_pct": 100 * (trip - wide) / wide})  # fmt: skip
        log(f"  {crow / 1000:.0f} km: {len(plan.charge_stops)} stops, {wall:.1f} s, "
            f"holds {holds}, gaps {rows[-1]['gap_fine_pct']:+.2f} / "
            f"{rows[-1]['gap_wide_pct']:+.2f} %")  # fmt: skip
    return {"rows": rows, "skipped": skipped, "region": region_name, "n_edges": region.n_edges,
            "stations": len(region.stations), "vehicle": vehicle_name, "soc": soc,
            "seed": seed}  # fmt: skip


def print_results(res: dict) -> None:
    rows = res["rows"]
    print(f"\n{res['region']} ({res['n_edges']} edges, {res['stations']} stations), "
          f"{res['vehicle']} from {res['soc']:g} % with the 10 % reserve, seed {res['seed']}, "
          f"pairs 40-90 km apart: {len(rows)} planned; skipped {res['skipped']}\n")  # fmt: skip
    if not rows:
        return

    def col(key):
        return [r[key] for r in rows]

    def p(key, q):
        return float(np.percentile(col(key), q))

    print("| figure | median | p90 | max |")
    print("|---|---|---|---|")
    for key, label in (("km", "route length, km"), ("stops", "charging stops"),
                       ("charge_min", "charging, min"), ("trip_min", "trip, min"),
                       ("wall_s", "plan wall time, s"), ("worst_pp", "leg arrival SoC vs plan, pp"),
                       ("gap_fine_pct", "trip time vs 0.1 % SoC steps, %"),
                       ("gap_wide_pct", "trip time vs 48 candidates, %")):  # fmt: skip
        print(f"| {label} | {statistics.median(col(key)):.2f} | {p(key, 90):.2f} | "
              f"{max(col(key)):.2f} |")  # fmt: skip
    print(f"\nplans that hold leg by leg: {sum(col('holds'))} of {len(rows)}")


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    print_results(measure(_opt(argv, "--region", "big_region"), int(_opt(argv, "--pairs", "20")),
                          int(_opt(argv, "--seed", "2061")), _opt(argv, "--vehicle", "zoe-2022"),
                          float(_opt(argv, "--soc", "15"))))  # fmt: skip


if __name__ == "__main__":
    main()
