"""Heights along mountain roads: does SRTM need smoothing along the road? (docs/graph.md)

``python -m benchmarks elevation`` builds Andorra and Monaco once and derives their
grade profiles with moving-average windows of 0 (raw DEM), 75, 150 and 300 m along
each edge (``app.graph.build.SMOOTH_WINDOW_M``), then prints per window:

1. **Grades**: pieces clipped at ±25 %, share of road length steeper than 12 % and
   18 %, and the oscillation ratio ``Σ(rise + fall) / Σ|rise − fall|`` over edges
   (1 = every edge climbs or descends monotonically).
2. **Envalira** (CG-2, Andorra la Vella → Port d'Envalira, the length-shortest path):
   total ascent and descent, steepest piece, share of length above 10 %, against the
   published climb (≈ 27.5 km, +1 380 m, max ≈ 9 %, rarely above 8 %: 1001puertos.com
   "Port d'Envalira"; high-cycling.com), and the leaf-2013's predictive energy up
   and down (``RegionRouter.evaluate_path``).
3. **Routes**: for 40 seeded origin/destination pairs, how often the eco route differs
   from the raw-DEM one and the mean |change| of the eco route's energy.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

import app.graph.build as B
from app.energy import load_vehicle
from app.graph.region import RegionGraph
from app.graph.regions import builtin_regions
from app.routing import router as P
from benchmarks.bench_route import pairs_in_band

WINDOWS_M = (0.0, 75.0, 150.0, 300.0, 500.0)
ENVALIRA = ((1.5218, 42.5063), (1.7197, 42.5404))


def _region(edges, spec, window_m: float) -> RegionGraph:
    old = B.SMOOTH_WINDOW_M
    B.SMOOTH_WINDOW_M = window_m
    try:
        built = B.edges_to_arrays(edges, spec)
    finally:
        B.SMOOTH_WINDOW_M = old
    return RegionGraph(name=spec.name, arrays=built["arrays"], meta=built["meta"])


def _piece_len(r: RegionGraph) -> np.ndarray:
    n = np.diff(r.gp_ptr)
    return np.repeat(r.edge_length_m / n, n)


def grade_stats(r: RegionGraph) -> dict[str, float]:
    plen, g = _piece_len(r), np.abs(r.gp_grade)
    net = np.abs(r.edge_rise_m - r.edge_fall_m).sum()
    return {
        "clipped": int(r.meta["clipped_pieces"]),
        "len>12%": float(plen[g > 0.12].sum() / plen.sum()),
        "len>18%": float(plen[g > 0.18].sum() / plen.sum()),
        "osc": float((r.edge_rise_m + r.edge_fall_m).sum() / max(net, 1e-9)),
    }


def _shortest_edges(r: RegionGraph, s: int, t: int) -> list[int]:
    order = np.lexsort((r.edge_length_m, r.edge_v, r.edge_u))
    _, first = np.unique(np.column_stack([r.edge_u[order], r.edge_v[order]]), axis=0,
                         return_index=True)  # fmt: skip
    keep = order[first]
    N = r.n_nodes
    graph = coo_matrix((r.edge_length_m[keep], (r.edge_u[keep], r.edge_v[keep])), shape=(N, N))
    _, pred = dijkstra(graph.tocsr(), indices=s, return_predecessors=True)
    edge_of = {(int(r.edge_u[e]), int(r.edge_v[e])): int(e) for e in keep}
    nodes = [t]
    while nodes[-1] != s:
        nodes.append(int(pred[nodes[-1]]))
    nodes.reverse()
    return [edge_of[(a, b)] for a, b in itertools.pairwise(nodes)]


def envalira(r: RegionGraph, rr: P.RegionRouter, veh) -> dict[str, float]:
    def nearest(lon, lat):
        return int(np.argmin((r.node_lon - lon) ** 2 + (r.node_lat - lat) ** 2))

    s, t = nearest(*ENVALIRA[0]), nearest(*ENVALIRA[1])
    up = _shortest_edges(r, s, t)
    down = _shortest_edges(r, t, s)
    pieces = np.concatenate([np.arange(r.gp_ptr[e], r.gp_ptr[e + 1]) for e in up])
    plen = _piece_len(r)[pieces]
    g = r.gp_grade[pieces]
    opt = P.RouteOptions(signals="expected", k=1)
    e_up = rr.evaluate_path(up, veh, opt, full=False).energy_j / P.J_PER_KWH
    e_down = rr.evaluate_path(down, veh, opt, full=False).energy_j / P.J_PER_KWH
    return {
        "km": float(r.edge_length_m[up].sum() / 1000),
        "ascent": float(r.edge_rise_m[up].sum()),
        "descent": float(r.edge_fall_m[up].sum()),
        "max%": float(100 * g.max()),
        "len>10%": float(plen[g > 0.10].sum() / plen.sum()),
        "up_kwh": float(e_up),
        "down_kwh": float(e_down),
    }


def route_changes(base_rr, rr, veh, pairs) -> tuple[float, float]:
    opt = P.RouteOptions(signals="expected", k=1)
    changed, rel = 0, []
    for o, d in pairs:
        try:
            (a, *_), _ = base_rr.route(base_rr.snap(*o), base_rr.snap(*d), veh, opt)
            (b, *_), _ = rr.route(rr.snap(*o), rr.snap(*d), veh, opt)
        except P.RouteNotFoundError:
            continue
        changed += a.edges != b.edges
        rel.append(abs(b.energy_j - a.energy_j) / max(abs(a.energy_j), 0.1 * P.J_PER_KWH))
    return changed / max(len(rel), 1), float(np.mean(rel)) if rel else 0.0


def main() -> None:
    veh = load_vehicle("leaf-2013")
    specs = builtin_regions()
    for name in ("andorra", "monaco"):
        spec = specs[name]
        edges = B.build_edges(spec)
        base = None
        pairs = None
        head = f"\n{name}: {'window m':>8} {'clipped':>7} {'len>12%':>8} {'len>18%':>8} {'osc':>5}"
        if name == "andorra":
            head += "   envalira km ascent descent max% len>10% up_kWh down_kWh"
        print(head + "  eco changed  |dE| eco")
        for w in WINDOWS_M:
            r = _region(edges, spec, w)
            rr = P.RegionRouter(r)
            if base is None:
                base = rr
                pairs = [(o, d) for o, d, _ in pairs_in_band(r, np.random.default_rng(12), 40)]
            st = grade_stats(r)
            line = (f"{'':{len(name) + 1}} {w:8.0f} {st['clipped']:7d} {st['len>12%']:8.3f} "
                    f"{st['len>18%']:8.3f} {st['osc']:5.2f}")  # fmt: skip
            if name == "andorra":
                ev = envalira(r, rr, veh)
                line += (f"   {ev['km']:11.1f} {ev['ascent']:6.0f} {ev['descent']:7.0f} "
                         f"{ev['max%']:4.1f} {ev['len>10%']:7.3f} {ev['up_kwh']:6.2f} "
                         f"{ev['down_kwh']:8.2f}")  # fmt: skip
            ch, de = route_changes(base, rr, veh, pairs) if rr is not base else (0.0, 0.0)
            line += f"  {ch:11.2f} {de:9.3f}"
            print(line, flush=True)


if __name__ == "__main__":
    main()
