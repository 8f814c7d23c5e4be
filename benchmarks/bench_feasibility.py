"""Vehicle-feasible routes: how often the returned routes can be driven, and how often the
vehicle's limits shape them.

``python -m benchmarks feasibility [--quick] [--seed=N] [--pairs=N]`` routes seeded
origin/destination pairs (graph nodes moved 5–20 m off the network, at least 300 m
apart: :func:`benchmarks.bench_route.pairs_in_band`) on Andorra, Monaco and Helsinki, for
every catalogue vehicle at a peak acceleration of 1.5, 2.5 and 3.5 m/s² (signals
expected, k = 3), and prints per case:

* the share of returned routes that are feasible (the target is ≥ 99 %), and why the
  others are not (a stall: a grade beyond hill-holding; or the full model's envelope);
* how often the vehicle's limits bind: the share of routes driven at the limit at all,
  and the share of their travel time spent there;
* at 2.5 m/s², the same routes' feasibility when synthesized as the driver's wish alone
  (``vehicle_limits=False``: the thesis's synthesis, what the router did before).

The tables are written to ``docs/vehicle_limits.md`` (not with ``--quick``).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from app.energy import list_vehicles, load_vehicle
from app.graph import load_region
from app.routing.router import RegionRouter, RouteNotFoundError, RouteOptions
from app.routing.snap import SnapError
from benchmarks.bench_route import pairs_in_band

DOCS = Path(__file__).resolve().parents[1] / "docs"
REGIONS = ("andorra", "monaco", "helsinki")
ACCELS = (1.5, 2.5, 3.5)


def _routes(rr: RegionRouter, pairs, vehicle, options: RouteOptions) -> list:
    out = []
    for o, d in pairs:
        try:
            a, b = rr.snap(*o), rr.snap(*d)
            routes, _ = rr.route(a, b, vehicle, options)
        except (RouteNotFoundError, SnapError):
            continue
        out.append(routes)
    return out


def _row(region: str, vehicle: str, accel: float, mode: str, answers: list) -> dict:
    routes = [ev for rs in answers for ev in rs]
    stalls = sum(1 for ev in routes if not ev.feasible and "cannot climb" in ev.message)
    feasible = sum(ev.feasible for ev in routes)
    limited = [ev for ev in routes if ev.limited_s > 0]
    share_t = [ev.limited_s / ev.ttt_s for ev in limited]
    return {
        "region": region, "vehicle": vehicle, "accel": accel, "mode": mode,
        "pairs": len(answers), "routes": len(routes),
        "feasible_pct": 100.0 * feasible / max(len(routes), 1),
        "stall": stalls, "envelope": len(routes) - feasible - stalls,
        "eco_feasible": sum(rs[0].feasible for rs in answers),
        "limited_pct": 100.0 * len(limited) / max(len(routes), 1),
        "limited_time_pct": 100.0 * float(np.mean(share_t)) if share_t else 0.0,
        "limited_s_p50": float(np.median([ev.limited_s for ev in limited])) if limited else 0.0,
    }  # fmt: skip


def _table(rows: list[dict]) -> str:
    head = ("| region | vehicle | a (m/s²) | synthesis | pairs | routes | feasible | stall "
            "| envelope | eco feasible | limited at all | time at limit (of those) "
            "| s at limit, p50 |\n" + "|---" * 13 + "|")  # fmt: skip
    lines = [head]
    for r in rows:
        lines.append(
            f"| {r['region']} | {r['vehicle']} | {r['accel']} | {r['mode']} | {r['pairs']} "
            f"| {r['routes']} | {r['feasible_pct']:.1f} % | {r['stall']} | {r['envelope']} "
            f"| {r['eco_feasible']}/{r['pairs']} | {r['limited_pct']:.0f} % "
            f"| {r['limited_time_pct']:.1f} % | {r['limited_s_p50']:.1f} |"
        )
    return "\n".join(lines)


def run(*, n_pairs: int, seed: int, regions=REGIONS, vehicles=None, accels=ACCELS) -> list[dict]:
    vehicles = vehicles or list_vehicles()
    rows = []
    for name in regions:
        region = load_region(name)
        rr = RegionRouter(region)
        pairs = [(o, d) for o, d, _ in pairs_in_band(region, np.random.default_rng(seed), n_pairs)]
        for vname in vehicles:
            veh = load_vehicle(vname)
            for accel in accels:
                modes = [("capped", True)] + ([("wish", False)] if accel == 2.5 else [])
                for mode, limits in modes:
                    opts = RouteOptions(max_accel_mps2=accel, signals="expected", k=3,
                                        vehicle_limits=limits)  # fmt: skip
                    t0 = time.perf_counter()
                    answers = _routes(rr, pairs, veh, opts)
                    row = _row(name, vname, accel, mode, answers)
                    row["seconds"] = time.perf_counter() - t0
                    rows.append(row)
                    print(_table([row]).splitlines()[-1], f" ({row['seconds']:.0f} s)", flush=True)
    return rows


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    quick = "--quick" in argv
    seed = next((int(a.split("=")[1]) for a in argv if a.startswith("--seed=")), 21)
    n = next((int(a.split("=")[1]) for a in argv if a.startswith("--pairs=")), 6 if quick else 25)
    rows = run(n_pairs=n, seed=seed, regions=("andorra",) if quick else REGIONS)
    table = _table(rows)
    capped = [r for r in rows if r["mode"] == "capped"]
    worst = min(capped, key=lambda r: r["feasible_pct"])
    summary = (
        f"Capped synthesis: {sum(r['routes'] for r in capped)} routes, the lowest feasible share "
        f"{worst['feasible_pct']:.1f} % ({worst['region']}, {worst['vehicle']}, "
        f"{worst['accel']} m/s²); target ≥ 99 % in every case."
    )
    print("\n" + table + "\n\n" + summary)
    if not quick:
        (DOCS / "vehicle_limits.md").write_text(
            "# Vehicle-feasible routes: measured\n\n"
            f"`python -m benchmarks feasibility --seed={seed} --pairs={n}` (signals expected, "
            "k = 3; pairs at mid-edge points at least 300 m apart). *Feasible*: the full "
            "powertrain model can follow the route's profile and no part of it stalls. "
            "*Stall*: a grade beyond what the vehicle can start on (the part is left as "
            "the driver's wish). *Envelope*: the full model finds the profile beyond the "
            "motor's or the battery's limits. *Limited at all*: routes with any time at the "
            "vehicle's limit; *time at limit*: the mean share of their travel time spent "
            "there. *wish* rows synthesize the same queries without the vehicle's limits "
            "(the thesis's synthesis).\n\n" + table + "\n\n" + summary + "\n"
        )


if __name__ == "__main__":
    main()
