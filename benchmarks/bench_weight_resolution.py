"""What the weight sets' resolution costs in energy (max_accel 0.1 m/s², p_red 0.05).

A request's routes are searched with the weight set at the nearest grid point and then
re-synthesized with the request's own values. For settings half a step off the grid
(the worst case) this compares, per random node pair, the routes found with the exact
weight set and with the quantized one: how often the eco route differs, and by how
much its re-synthesized energy (the ranking metric) and the additive estimate move.
"""

from __future__ import annotations

import tempfile

import numpy as np

from app.energy import load_vehicle
from app.graph import load_region
from app.routing.router import RegionRouter, RouteOptions

# (max_accel, p_red) just inside half a step from the grid: 0.049 m/s², 0.024.
SETTINGS = [(0.749, 0.276), (1.349, 0.524), (1.951, 0.126), (2.449, 0.774), (3.051, 0.476),
            (4.149, 0.926)]  # fmt: skip
PAIRS = 10


def _pairs(rr: RegionRouter, n: int, seed: int):
    r = rr.region
    rng = np.random.default_rng(seed)
    while n:
        a, b = rng.integers(r.n_nodes, size=2)
        if a == b:
            continue
        yield (rr.snap(float(r.node_lon[a]), float(r.node_lat[a])),
               rr.snap(float(r.node_lon[b]), float(r.node_lat[b])))  # fmt: skip
        n -= 1


def main() -> None:
    vehicle = load_vehicle("leaf-2013")
    print(f"{'region':8} {'max_accel':>9} {'p_red':>6} {'pairs':>5} {'eco differs':>11} "
          f"{'|dE| median %':>13} {'|dE| max %':>10} {'eco worse max %':>15} "
          f"{'additive |d| median %':>21}")  # fmt: skip
    with tempfile.TemporaryDirectory(prefix="ecoroute-bench-") as cache:
        for name in ("andorra", "monaco"):
            region = load_region(name, cache_dir=cache)
            exact, quant = RegionRouter(region), RegionRouter(region)
            exact.max_accel_step_mps2 = exact.p_red_step = 0.0
            all_de, all_worse = [], []
            for k, (accel, p_red) in enumerate(SETTINGS):
                opts = RouteOptions(max_accel_mps2=accel, signals="expected", p_red=p_red)
                differs, de, worse, dadd = 0, [], [], []
                n = 0
                for o, d in _pairs(exact, PAIRS, seed=100 + k):
                    try:
                        (e0, *_), _ = exact.route(o, d, vehicle, opts)
                        (e1, *_), _ = quant.route(o, d, vehicle, opts)
                    except LookupError:
                        continue
                    n += 1
                    differs += e0.edges != e1.edges
                    rel = (e1.energy_j - e0.energy_j) / max(abs(e0.energy_j), 0.1 * 3.6e6)
                    de.append(abs(rel) * 100)
                    worse.append(rel * 100)
                    if e0.additive_energy_j and e1.additive_energy_j and e0.edges == e1.edges:
                        dadd.append(abs(e1.additive_energy_j / e0.additive_energy_j - 1) * 100)
                all_de += de
                all_worse += worse
                print(f"{name:8} {accel:9.3f} {p_red:6.3f} {n:5d} {differs:11d} "
                      f"{np.median(de):13.4f} {max(de):10.4f} {max(worse):15.4f} "
                      f"{np.median(dadd) if dadd else float('nan'):21.4f}")  # fmt: skip
            print(f"{name:8} {'all':>9} {'':6} {len(all_de):5d} {'':11} "
                  f"{np.median(all_de):13.4f} {max(all_de):10.4f} "
                  f"{max(all_worse):15.4f}")  # fmt: skip


if __name__ == "__main__":
    main()
