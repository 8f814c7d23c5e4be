"""``/table/v1``'s many-to-many tables: how long they take, and how close their cells are to
``/route/v1``'s eco routes.

``python -m benchmarks table [--part=latency,agreement,big] [--seed=S] [--points=N]``
``[--repeats=R] [--agree-points=N] [--big-points=N] [--big-cells=N] [--big-region=NAME]``
``[--big-http=true|false]``

Points are graph nodes moved 5–20 m off the network (``bench_route.pairs_in_band``, any
distance apart), every table square (all points as sources and as destinations), the
default vehicle (leaf-2013), signals ``expected``, as ``/table/v1`` with no options.

1. **latency** (Andorra, 25 points by default, target ≤ 1 s): in-process, the weight set
   already computed: the additive table (:func:`app.routing.table.snapped_table`), its
   re-synthesis (:func:`app.routing.table.resynthesize`, the eco paths and the ranked
   candidates); then over HTTP to a real ``ecoroute serve`` (uvicorn), each
   ``resynthesize`` mode. Best and median of ``--repeats``; the searches' spaces.
2. **agreement** (Andorra, ``--agree-points`` squared cells minus the diagonal): each cell
   against ``RegionRouter.route`` with k = 1 (what ``/route/v1`` returns first): energy gap
   relative to max(|E_route|, 0.1 kWh) (the saving floor of docs/routing.md), duration and
   distance gaps relative to the route's; median, p95, max of the absolute gaps, the share
   within 0.5 %, and how many cells the route drives another path on. Additive,
   re-synthesized and candidate-ranked cells.
3. **big** (the big region of ``python -m benchmarks big_region``, 100 points, target
   ≤ 10 s): the weight set's computation, the first table (with the per-arc sums) and a
   warm one, the re-synthesis of every cell (what ``resynthesize=auto`` does at this
   size) and the candidates ranked; over HTTP (``--big-http``) the default request to a
   real server; the agreement of ``--big-cells`` sampled cells with ``/route``.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from app.energy import load_vehicle
from app.graph import load_region
from app.routing import table as T
from app.routing.router import J_PER_KWH, RegionRouter, RouteNotFoundError, RouteOptions
from benchmarks.bench_route import pairs_in_band, served_region

VEHICLE = "leaf-2013"
OPTIONS = RouteOptions(signals="expected", k=1)  # /route/v1's and /table/v1's defaults
FLOOR_J = 0.1 * J_PER_KWH


def _opt(argv: list[str], name: str, default: str) -> str:
    for a in argv:
        if a.startswith(name + "="):
            return a.split("=", 1)[1]
    return default


def _points(region, seed: int, n: int) -> list[tuple[float, float]]:
    rng = np.random.default_rng(seed)
    pairs = pairs_in_band(region, rng, (n + 1) // 2, band_m=(0.0, np.inf))
    return [p for o, d, _ in pairs for p in (o, d)][:n]


def _setting(name: str):
    rr = RegionRouter(load_region(name))
    vehicle = load_vehicle(VEHICLE)
    t = time.perf_counter()
    bundle = rr.weights(vehicle, OPTIONS)
    return rr, vehicle, bundle, time.perf_counter() - t


def _best_median(samples: list[float]) -> str:
    return f"{min(samples):.3f} / {float(np.median(samples)):.3f}"


def latency(name: str, n: int, seed: int, repeats: int) -> None:
    rr, vehicle, bundle, _ = _setting(name)
    snaps = [rr.snap(*p) for p in _points(rr.region, seed, n)]
    T.resynthesize(rr, T.snapped_table(rr, bundle, snaps, snaps), vehicle, OPTIONS, bundle=bundle)
    add, syn, both, cand = [], [], [], []
    drive_s = float(np.nansum(T.snapped_table(rr, bundle, snaps, snaps).time_s))
    for _ in range(repeats):
        t0 = time.perf_counter()
        st = T.snapped_table(rr, bundle, snaps, snaps)
        t1 = time.perf_counter()
        T.resynthesize(rr, st, vehicle, OPTIONS)
        t2 = time.perf_counter()
        T.resynthesize(rr, st, vehicle, OPTIONS, bundle=bundle)
        t3 = time.perf_counter()
        add.append(t1 - t0)
        syn.append(t2 - t1)
        both.append(t2 - t0)
        cand.append(t3 - t2 + t1 - t0)
    tab = st.table
    print(f"\n{name}: {n}x{n} table, seed {seed}, {repeats} repeats (best / median, s)")
    print(f"| in-process additive table | {_best_median(add)} |")
    print(f"| in-process re-synthesis of its {n * (n - 1)} cells | {_best_median(syn)} |")
    print(f"re-synthesis: {drive_s / min(syn):.0f} s of driving per s")
    print(f"| in-process both (target <= 1 s) | {_best_median(both)} |")
    print(
        f"| in-process, the route's candidates ranked (resynthesize=candidates) | "
        f"{_best_median(cand)} |"
    )
    print(
        f"search spaces: sources mean {tab.source_space.mean():.0f} max {tab.source_space.max()}"
        f", targets mean {tab.target_space.mean():.0f} max {tab.target_space.max()} of "
        f"{rr.graph.n_vertices} vertices; the cells drive {drive_s:.0f} s in all"
    )
    for mode, samples in _http(
        name, [f"{lon},{lat}" for lon, lat in _points(rr.region, seed, n)], repeats
    ).items():
        print(f"| HTTP, resynthesize={mode} (target <= 1 s) | {_best_median(samples)} |")


def _http(name: str, coords: list[str], repeats: int) -> dict[str, list[float]]:
    """Seconds per ``GET /table/v1`` to a real server (``ecoroute serve``, uvicorn), after
    a warm-up request (the weight set)."""
    url = f"/table/v1/driving/{';'.join(coords)}"
    out: dict[str, list[float]] = {"auto": [], "false": [], "candidates": []}
    with served_region(name, timeout_s=120.0, ready_s=120.0) as client:
        params = {"annotations": "duration,distance,energy"}
        client.get(url, params=params).raise_for_status()
        for _ in range(repeats):
            for mode in out:
                t = time.perf_counter()
                r = client.get(url, params={**params, "resynthesize": mode})
                out[mode].append(time.perf_counter() - t)
                r.raise_for_status()
    return out


def _gaps(st, routes: dict) -> dict[str, np.ndarray]:
    cells = sorted(routes)
    ev = [routes[c] for c in cells]
    i, j = np.array([c[0] for c in cells]), np.array([c[1] for c in cells])
    e_route = np.array([r.energy_j for r in ev])
    return {
        "energy": 100 * (st.energy_j[i, j] - e_route) / np.maximum(np.abs(e_route), FLOOR_J),
        "duration": 100
        * (st.time_s[i, j] - np.array([r.ttt_s for r in ev]))
        / np.array([r.ttt_s for r in ev]),
        "distance": 100
        * (st.length_m[i, j] - np.array([r.distance_m for r in ev]))
        / np.array([r.distance_m for r in ev]),
    }


def _print_gaps(label: str, gaps: dict[str, np.ndarray]) -> None:
    for what, g in gaps.items():
        a = np.abs(g)
        print(
            f"| {label} | {what} | {np.median(a):.3f} | {np.percentile(a, 95):.3f} | "
            f"{a.max():.3f} | {np.median(g):+.3f} | {100 * np.mean(a <= 0.5):.1f} % |"
        )


def _route_cells(rr, vehicle, snaps, cells) -> dict:
    routes = {}
    for i, j in cells:
        try:
            (ev, *_), _ = rr.route(snaps[i], snaps[j], vehicle, OPTIONS)
        except RouteNotFoundError:
            continue
        routes[(i, j)] = ev
    return routes


def _cell_edges(st) -> dict[tuple[int, int], list[int]]:
    """Each re-synthesized cell's path (edges)."""
    p = st.paths
    return {(int(i), int(j)): p.edges[p.ptr[k] : p.ptr[k + 1]].tolist()
            for k, (i, j) in enumerate(st.path_cells)}  # fmt: skip


def _routed_cells(st) -> list[tuple[int, int]]:
    """The cells a route joins, the diagonal apart."""
    i, j = np.nonzero(np.isfinite(st.energy_j) & (st.length_m > 0))
    return [(a, b) for a, b in zip(i.tolist(), j.tolist(), strict=True) if a != b]


def _print_table(routes: dict, st, syn, ranked) -> None:
    """The gaps to /route/v1 of the additive, re-synthesized and candidate-ranked cells."""
    print(
        "| cells | gap to /route/v1 | median % | p95 % | max % | signed median % | within 0.5 % |"
    )
    print("|---|---|---|---|---|---|---|")
    _print_gaps("additive", _gaps(st, routes))
    _print_gaps("re-synthesized (eco path)", _gaps(syn, routes))
    _print_gaps("candidates ranked", _gaps(ranked, routes))


def _other_paths(st, routes: dict) -> int:
    edges = _cell_edges(st)
    return sum(edges[c] != list(routes[c].edges) for c in routes)


def agreement(name: str, n: int, seed: int) -> None:
    rr, vehicle, bundle, _ = _setting(name)
    snaps = [rr.snap(*p) for p in _points(rr.region, seed, n)]
    st = T.snapped_table(rr, bundle, snaps, snaps)
    routes = _route_cells(rr, vehicle, snaps, _routed_cells(st))
    syn = T.resynthesize(rr, st, vehicle, OPTIONS)
    ranked = T.resynthesize(rr, st, vehicle, OPTIONS, bundle=bundle)
    other = _other_paths(syn, routes)
    print(
        f"\n{name}: {len(routes)} cells of a {n}x{n} table, seed {seed}; the route drives "
        f"another path than the table's eco path on {other} ({100 * other / len(routes):.1f} %)"
        f", than the ranked candidates' on {_other_paths(ranked, routes)}"
    )
    _print_table(routes, st, syn, ranked)


def big(name: str, n: int, seed: int, n_cells: int, repeats: int, http: bool) -> None:
    from app.api.osrm_table import chosen_mode

    rr, vehicle, bundle, weights_s = _setting(name)
    points = _points(rr.region, seed, n)
    snaps = [rr.snap(*p) for p in points]
    t0 = time.perf_counter()
    st = T.snapped_table(rr, bundle, snaps, snaps)
    t1 = time.perf_counter()
    T.snapped_table(rr, bundle, snaps, snaps)
    t2 = time.perf_counter()
    drive_s = float(np.nansum(st.time_s))
    mode = chosen_mode("auto", drive_s)
    print(f"\n{name}: {rr.graph.n_vertices} vertices, {n}x{n} table, seed {seed}")
    print(f"| weight set (once per setting) | {weights_s:.1f} s |")
    print(f"| first table, per-arc sums included | {t1 - t0:.2f} s |")
    print(f"| warm table | {t2 - t1:.2f} s |")
    tab = st.table
    print(
        f"search spaces: sources mean {tab.source_space.mean():.0f} max {tab.source_space.max()}"
        f", targets mean {tab.target_space.mean():.0f}; unreachable cells "
        f"{int(np.isnan(st.energy_j).sum())}; the cells drive {drive_s:.0f} s in all: "
        f"resynthesize=auto is {mode!r} at this size"
    )
    own, cand = [], []
    for _ in range(repeats):
        t = time.perf_counter()
        syn = T.resynthesize(rr, st, vehicle, OPTIONS)
        own.append(time.perf_counter() - t)
    for _ in range(max(1, repeats // 2)):
        t = time.perf_counter()
        ranked = T.resynthesize(rr, st, vehicle, OPTIONS, bundle=bundle)
        cand.append(time.perf_counter() - t)
    warm = t2 - t1
    print(f"| re-synthesis of all {syn.paths.n} cells' eco paths (best / median) | "
          f"{_best_median(own)} s |")  # fmt: skip
    print(f"| warm table + that (target <= 10 s) | {warm + min(own):.2f} / "
          f"{warm + float(np.median(own)):.2f} s |")  # fmt: skip
    print(f"| candidates ranked per cell (resynthesize=candidates) | {_best_median(cand)} s |")
    if http:
        coords = [f"{lon},{lat}" for lon, lat in points]
        url = f"/table/v1/driving/{';'.join(coords)}"
        params = {"annotations": "duration,distance,energy"}
        with served_region(name, timeout_s=120.0, ready_s=600.0) as client:
            first = []
            for _ in range(repeats + 1):
                t = time.perf_counter()
                r = client.get(url, params=params)
                first.append(time.perf_counter() - t)
                r.raise_for_status()
            body = r.json()
        print(f"| HTTP, resynthesize=auto: first (weights, sums) | {first[0]:.2f} s |")
        print(f"| HTTP, resynthesize=auto: then (target <= 10 s) | {_best_median(first[1:])} s |")
        print(f"HTTP answer: resynthesized {body['resynthesized']}, candidates_ranked "
              f"{body['candidates_ranked']}")  # fmt: skip
    rng = np.random.default_rng(seed + 1)
    finite = _routed_cells(st)
    cells = [
        finite[k] for k in rng.choice(len(finite), size=min(n_cells, len(finite)), replace=False)
    ]
    t = time.perf_counter()
    routes = _route_cells(rr, vehicle, snaps, cells)
    route_s = time.perf_counter() - t
    drive = np.array([routes[c].ttt_s for c in routes])
    km = np.array([routes[c].distance_m for c in routes]) / 1000
    print(
        f"table cells: duration median {np.nanmedian(st.time_s) / 60:.0f} min, distance median "
        f"{np.nanmedian(st.length_m) / 1000:.1f} km"
    )
    print(
        f"{len(routes)} sampled cells (median {np.median(drive) / 60:.0f} min, "
        f"{np.median(km):.1f} km): /route k = 1 {route_s / len(routes):.2f} s per cell; the "
        f"route drives another path than the table's eco path on {_other_paths(syn, routes)}, "
        f"than the ranked candidates' on {_other_paths(ranked, routes)}"
    )
    _print_table(routes, st, syn, ranked)


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    parts = _opt(argv, "--part", "latency,agreement,big").split(",")
    seed = int(_opt(argv, "--seed", "2027"))
    if "latency" in parts:
        latency(
            "andorra", int(_opt(argv, "--points", "25")), seed, int(_opt(argv, "--repeats", "5"))
        )
    if "agreement" in parts:
        agreement("andorra", int(_opt(argv, "--agree-points", "16")), seed)
    if "big" in parts:
        big(
            _opt(argv, "--big-region", "big_region"),
            int(_opt(argv, "--big-points", "100")),
            seed,
            int(_opt(argv, "--big-cells", "60")),
            int(_opt(argv, "--repeats", "5")),
            _opt(argv, "--big-http", "true") == "true",
        )
