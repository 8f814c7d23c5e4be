"""The contraction hierarchy against plain Dijkstra, and RoutingKit's own CCH query.

``python -m benchmarks hierarchy [--quick] [--no-grid] [--no-regions] [--pbf=PATH]``
``[--mosaic=K] [--turn-grid=SIDE]`` (the last three: 40 queries, full trees are slow there)

``python -m benchmarks hierarchy --exact-region=NAME [--pairs=500]``: exactness alone on
a built region (the big region: ``big_region``), the planner's default weight set, eco and
fastest through the hierarchy against plain Dijkstra (:func:`bench_exact`).

Per region: preprocessing (order, contraction) time and RSS growth,
customization time and size, then per seeded query (snapped random node
pairs, the planner's start/end edges and energy costs, at least one turn) the
latency of

* ``dijkstra``: :func:`app.routing.search.shortest_path` (scipy, the reference);
* ``cch``: :func:`app.routing.hierarchy.shortest_path` (float64, exact);
* ``rk``: RoutingKit's own query (``routingkit_cch.CCHQuery.run_multi``) on
  the same order with the reduced weights floored to integers (why it is not
  the one used: ``docs/hierarchy.md``), with its worst relative error;
* ``via`` / ``cch via``: :func:`app.routing.alternatives.via_alternatives` (two
  full trees) against :func:`app.routing.hierarchy.via_alternatives`, 5 routes:
  latency, routes found, and the median extra cost of the second route over the
  first (weight units: kWh for energy, s for time) on the queries where both
  methods found a second route.

Regions: Andorra, Monaco, Krems, the 155×155 grid of ``bench_route_scale``,
``--pbf=PATH [--country=CC]`` (a big region on the N42E001 tile, country ES by
default as ``benchmarks/big_region.py`` writes it; time weights only unless
``--model-weights``: the cost model's weights need more memory there than this
machine's budget), ``--mosaic=K`` (Andorra's turn graph tiled K × K with
connector turns: real topology at K² times the size; 19 gives 10^6 vertices) and
``--turn-grid=SIDE`` (``bench_search``'s perfect grid with regenerative energy,
~4·SIDE² vertices: a hierarchy's worst case, fill-in ~ n log n).
"""

from __future__ import annotations

import gc
import sys
import time
from pathlib import Path

import numpy as np

from app.energy.vehicle import load_vehicle
from app.graph import default_data_dir, load_region, region_from_files
from app.routing import hierarchy as hier
from app.routing import search
from app.routing.alternatives import via_alternatives
from app.routing.alternatives import warm_up as warm_alternatives
from app.routing.router import J_PER_KWH, RegionRouter, RouteOptions


def _rss_mib() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def _pct(samples) -> tuple[float, float]:
    s = np.asarray(samples) * 1e3
    return float(np.percentile(s, 50)), float(np.percentile(s, 95))


def _timed(fn, *args, **kw):
    t = time.perf_counter()
    out = fn(*args, **kw)
    return out, time.perf_counter() - t


def _rk_setup(h: hier.Hierarchy, weighting: search.Weighting, queries):
    """RoutingKit's CCH on the same order; reduced weights floored at a scale that keeps
    paths below its 2^31 infinity: 2^29 units for the farthest vertex from a query's
    sources (an estimate of the diameter, with 4x headroom)."""
    import routingkit_cch as rk
    from scipy.sparse.csgraph import dijkstra

    g = h.graph
    t = time.perf_counter()
    cch = rk.CCH(h.order.tolist(), g._src.tolist(), g._dst.tolist(), False)
    build_s = time.perf_counter() - t
    w = weighting._reduced_csr
    src = queries[0][0]
    d = dijkstra(search.virtual_source_csr(g, w, src, np.zeros(src.size)), indices=g.n_vertices)
    scale = 2**29 / max(float(d[np.isfinite(d)].max()), 1e-12)
    wi = np.where(np.isfinite(w), np.floor(w * scale), 2**31 - 1).astype(np.int64)
    t = time.perf_counter()
    metric = rk.CCHMetric(cch, wi.tolist())
    cust_s = time.perf_counter() - t
    return cch, metric, scale, build_s, cust_s


def _rk_query(q, srcs, s_init, ends, e_init, scale):
    s_int = np.floor(s_init * scale).astype(int).tolist()
    e_int = np.floor(e_init * scale).astype(int).tolist()
    res = q.run_multi(list(zip(srcs.tolist(), s_int, strict=True)),
                      list(zip(ends.tolist(), e_int, strict=True)))  # fmt: skip
    return res.arc_path


def _labels(weighting, src, sc, dst, tc):
    """search.py's initial labels for a route of at least one turn: sources at
    ``cost - p``, and the tails of the arcs into the targets at ``reduced arc + p + cost``
    (the cheapest per tail, with its arc)."""
    g = weighting.graph
    p = weighting.potential
    s_init = sc - p[src]
    s_init -= s_init.min()
    lo, hi = g._in_indptr[dst], g._in_indptr[dst + 1]
    owner = np.repeat(np.arange(dst.size), hi - lo)
    pos = g._in_pos[np.concatenate([np.arange(a, b) for a, b in zip(lo, hi, strict=True)])]
    e = weighting._reduced_csr[pos] + p[dst[owner]] + tc[owner]
    e -= e.min()
    ends = g._src[pos]
    keep = np.lexsort((e, ends))  # RoutingKit's targets: one label per vertex, the cheapest
    keep = keep[np.concatenate(([True], ends[keep][1:] != ends[keep][:-1]))]
    return s_init, ends[keep], e[keep], pos[keep]


def bench_router(name: str, rr: RegionRouter, n_q: int, *, model_weights: bool = True) -> dict:
    """One region's row."""
    r = rr.region
    g = rr.graph
    row = {"region": name, "vertices": g.n_vertices, "arcs": g.n_arcs}
    if model_weights:
        bundle, row["weights_s"] = _timed(rr.weights, load_vehicle("leaf-2013"), RouteOptions())
        weighting = bundle.energy
    else:
        arc_t = (r.edge_length_m / (r.edge_speed_kph / 3.6))[g.arc_to]
        weighting, row["weights_s"] = _timed(search.reweight, g, arc_t)
        bundle = None
    lat = 0.5 * (r.node_lat[r.edge_u] + r.node_lat[r.edge_v])
    lon = 0.5 * (r.node_lon[r.edge_u] + r.node_lon[r.edge_v])
    queries = []
    rng = np.random.default_rng(18)
    while len(queries) < n_q:
        a, b = rng.integers(r.n_nodes, size=2)
        o = rr.snap(float(r.node_lon[a]), float(r.node_lat[a]))
        d = rr.snap(float(r.node_lon[b]), float(r.node_lat[b]))
        if not (o.start_edges and d.end_edges) or a == b:
            continue
        src, dst = np.array(o.start_edges), np.array(d.end_edges)
        if bundle is not None:
            s_e, _ = rr.endpoint_costs(bundle.weights, src, o.start_offsets_m, start=True)
            t_e, _ = rr.endpoint_costs(bundle.weights, dst, d.end_offsets_m, start=False)
            queries.append((src, dst, s_e / J_PER_KWH, t_e / J_PER_KWH))
        else:
            queries.append((src, dst, np.zeros(src.size), np.zeros(dst.size)))
    return _bench(row, g, weighting, lat, lon, queries, r.edge_length_m)


def _bench(row, g, weighting, lat, lon, queries, length_m) -> dict:
    gc.collect()
    rss0 = _rss_mib()
    t = time.perf_counter()
    import routingkit_cch as rk

    tail, head = g.arc_from.tolist(), g.arc_to.tolist()
    order = np.asarray(rk.compute_order_inertial(g.n_vertices, tail, head, lat.tolist(),
                                                 lon.tolist()))  # fmt: skip
    row["order_s"] = time.perf_counter() - t
    h, row["contract_s"] = _timed(hier.build_hierarchy, g, lat, lon, order=order)
    row["pre_rss_mib"] = _rss_mib() - rss0
    row["pre_mib"] = h.nbytes / 2**20
    row["cch_arcs"] = h.n_cch_arcs
    m, _ = _timed(h.customize, weighting)  # the first allocates; time the next ones
    times = [_timed(h.customize, weighting)[1] for _ in range(3)]
    row["cust_s"] = float(np.median(times))
    row["cust_mib"] = m.nbytes / 2**20

    t_dij, t_cch, t_rk, t_via, t_cvia, space, n_via, n_cvia = [], [], [], [], [], [], [], []
    extra_via, extra_cvia = [], []  # the second route's extra cost over the first
    worst_rk = 0.0
    mismatch = 0
    _cch, metric, scale, row["rk_build_s"], row["rk_cust_s"] = _rk_setup(h, weighting, queries)
    import routingkit_cch as rk

    q = rk.CCHQuery(metric)
    for src, dst, sc, tc in queries:
        kw = dict(source_costs=sc, target_costs=tc, allow_single_vertex=False)
        try:
            ref, dt = _timed(search.shortest_path, weighting, src, dst, **kw)
        except search.NoRouteError:
            continue
        t_dij.append(dt)
        got, dt = _timed(hier.shortest_path, m, src, dst, **kw)
        t_cch.append(dt)
        mismatch += not np.isclose(got.cost, ref.cost, rtol=1e-9, atol=1e-9)
        space.append(m.last_search_space)
        # RoutingKit, the same initial labels (search.py's), integer weights.
        t0 = time.perf_counter()
        s_init, ends, e_init, end_pos = _labels(weighting, src, sc, dst, tc)
        arcs = _rk_query(q, src, s_init, ends, e_init, scale)
        t_rk.append(time.perf_counter() - t0)
        if arcs:
            pos = np.append(arcs, end_pos[np.flatnonzero(ends == g._dst[arcs[-1]])[0]])
            verts = np.concatenate(([g._src[pos[0]]], g._dst[pos]))
            cost = (sc[src == verts[0]].min() + weighting.weights[g._order[pos]].sum()
                    + tc[dst == verts[-1]].min())  # fmt: skip
            worst_rk = max(worst_rk, (cost - ref.cost) / max(abs(ref.cost), 1e-9))
        v, dt = _timed(via_alternatives, weighting, src, dst, source_costs=sc,
                       target_costs=tc, vertex_length_m=length_m, n_routes=5)  # fmt: skip
        t_via.append(dt)
        n_via.append(len(v))
        plain = v
        v, dt = _timed(hier.via_alternatives, m, src, dst, source_costs=sc, target_costs=tc,
                       vertex_length_m=length_m, n_routes=5)  # fmt: skip
        t_cvia.append(dt)
        n_cvia.append(len(v))
        if len(v) > 1 and len(plain) > 1:  # the same queries for both
            extra_via.append(plain[1].cost - plain[0].cost)
            extra_cvia.append(v[1].cost - v[0].cost)
    row["queries"] = len(t_dij)
    row["mismatch"] = mismatch
    row["dij_p50"], row["dij_p95"] = _pct(t_dij)
    row["cch_p50"], row["cch_p95"] = _pct(t_cch)
    row["rk_p50"], row["rk_p95"] = _pct(t_rk)
    row["rk_worst_rel"] = worst_rk
    row["via_p50"], row["via_p95"] = _pct(t_via)
    row["cvia_p50"], row["cvia_p95"] = _pct(t_cvia)
    row["via_routes"], row["cvia_routes"] = float(np.mean(n_via)), float(np.mean(n_cvia))
    row["space"] = float(np.mean(space))
    row["via_extra"] = float(np.median(extra_via)) if extra_via else float("nan")
    row["cvia_extra"] = float(np.median(extra_cvia)) if extra_cvia else float("nan")
    row["speedup"] = row["dij_p50"] / row["cch_p50"]
    row["via_speedup"] = row["via_p50"] / row["cvia_p50"]
    return row


def bench_exact(name: str, n_pairs: int) -> dict:
    """Exactness on a built region (issue 18: >= 500 pairs on the big region): the
    planner's own default weight set (``RegionRouter.weights``, hierarchy from the order
    in the region's cache), its eco and fastest searches through the hierarchy against
    plain Dijkstra on the same endpoint costs, seeded snapped node pairs."""
    rr = RegionRouter(load_region(name))
    r = rr.region
    t0 = time.process_time()
    bundle = rr.weights(load_vehicle("leaf-2013"), RouteOptions())
    row = {"region": name, "arcs": rr.graph.n_arcs, "set_cpu_s": time.process_time() - t0}
    print(f"  default weight set, hierarchy included: {row['set_cpu_s']:.1f} s CPU",
          flush=True)  # fmt: skip
    row["negative"] = sum(
        int(np.count_nonzero(w.reduced < 0)) for w in (bundle.energy, bundle.time)
    )
    rng = np.random.default_rng(500)
    stats = {"energy": [], "time": []}
    worst = {"energy": 0.0, "time": 0.0}
    while len(stats["energy"]) < n_pairs:
        a, b = rng.integers(r.n_nodes, size=2)
        o = rr.snap(float(r.node_lon[a]), float(r.node_lat[a]))
        d = rr.snap(float(r.node_lon[b]), float(r.node_lat[b]))
        if a == b or not (o.start_edges and d.end_edges):
            continue
        src, dst = np.array(o.start_edges), np.array(d.end_edges)
        s_e, s_t = rr.endpoint_costs(bundle.weights, src, o.start_offsets_m, start=True)
        t_e, t_t = rr.endpoint_costs(bundle.weights, dst, d.end_offsets_m, start=False)
        for kind, w, h, sc, tc in (
            ("energy", bundle.energy, bundle.energy_h, s_e / J_PER_KWH, t_e / J_PER_KWH),
            ("time", bundle.time, bundle.time_h, s_t, t_t),
        ):
            kw = dict(source_costs=sc, target_costs=tc, allow_single_vertex=False)
            try:
                ref, t_dij = _timed(search.shortest_path, w, src, dst, **kw)
            except search.NoRouteError:
                continue
            got, t_cch = _timed(hier.shortest_path, h, src, dst, **kw)
            rel = abs(got.cost - ref.cost) / max(abs(ref.cost), 1e-9)
            worst[kind] = max(worst[kind], rel)
            stats[kind].append((t_dij, t_cch, not np.isclose(got.cost, ref.cost, rtol=1e-9,
                                                             atol=1e-9)))  # fmt: skip
        if len(stats["energy"]) % 50 == 0:
            bad = {k: sum(x[2] for x in v) for k, v in stats.items()}
            print(
                f"  {len(stats['energy'])} pairs, mismatches {bad}, worst rel {worst}", flush=True
            )
    for kind, rows in stats.items():
        t = np.array(rows, dtype=float)
        row[f"{kind}_pairs"] = len(rows)
        row[f"{kind}_mismatch"] = int(t[:, 2].sum())
        row[f"{kind}_worst_rel"] = worst[kind]
        row[f"{kind}_dij_p50_ms"] = float(np.median(t[:, 0]) * 1e3)
        row[f"{kind}_cch_p50_ms"] = float(np.median(t[:, 1]) * 1e3)
    return row


def bench_turn_grid(side: int, n_q: int) -> dict:
    """``bench_search``'s synthetic turn graph (regenerative energy, a physical phi)."""
    from benchmarks.bench_search import grid_turn_graph

    rng = np.random.default_rng(5)
    t = time.perf_counter()
    g, energy, _dur, length, phi = grid_turn_graph(side, rng)
    weighting = search.reweight(g, energy, phi=phi)
    row = {"region": f"turn grid {side}", "vertices": g.n_vertices, "arcs": g.n_arcs,
           "weights_s": time.perf_counter() - t}  # fmt: skip
    # The same segments as grid_turn_graph: midpoints of a unit grid (~100 m cells).
    idx = np.arange(side * side).reshape(side, side)
    a = np.concatenate((idx[:, :-1].ravel(), idx[:-1, :].ravel()))
    b = np.concatenate((idx[:, 1:].ravel(), idx[1:, :].ravel()))
    mid_r = np.stack((a, b), axis=1).ravel() // side + np.stack((b, a), axis=1).ravel() // side
    mid_c = np.stack((a, b), axis=1).ravel() % side + np.stack((b, a), axis=1).ravel() % side
    lat, lon = 42.0 + mid_r * 0.5e-3, 1.5 + mid_c * 0.5e-3
    rng = np.random.default_rng(18)
    queries = []
    for _ in range(n_q):
        s, t_ = rng.integers(g.n_vertices, size=2)
        src, dst = np.array([s, s ^ 1]), np.array([t_, t_ ^ 1])  # both directions of a street
        queries.append((src, dst, rng.uniform(0, 0.01, 2), rng.uniform(0, 0.01, 2)))
    return _bench(row, g, weighting, lat, lon, queries, length)


def bench_mosaic(k: int, n_q: int) -> dict:
    """Andorra's turn graph tiled k × k (real topology at k² times the size), next tiles
    joined by 20 connector turns each way between random vertices near their common
    border. Energy: Andorra's weights per tile with its potential; a connector costs
    0.02 kWh above its potential difference (so none is negative once reduced)."""
    rr = RegionRouter(load_region("andorra"))
    r, g0 = rr.region, rr.graph
    w0 = rr.weights(load_vehicle("leaf-2013"), RouteOptions()).energy
    n0 = g0.n_vertices
    lat0 = 0.5 * (r.node_lat[r.edge_u] + r.node_lat[r.edge_v])
    lon0 = 0.5 * (r.node_lon[r.edge_u] + r.node_lon[r.edge_v])
    d_lat, d_lon = np.ptp(lat0) * 1.05, np.ptp(lon0) * 1.05
    rng = np.random.default_rng(7)
    tiles = np.arange(k * k)
    off = np.repeat(tiles * n0, g0.n_arcs)
    src = [np.tile(g0.arc_from, k * k) + off]
    dst = [np.tile(g0.arc_to, k * k) + off]
    pot = np.tile(w0.potential, k * k)
    east = np.flatnonzero(lon0 > lon0.max() - 0.15 * d_lon)
    west = np.flatnonzero(lon0 < lon0.min() + 0.15 * d_lon)
    north = np.flatnonzero(lat0 > lat0.max() - 0.15 * d_lat)
    south = np.flatnonzero(lat0 < lat0.min() + 0.15 * d_lat)
    for t in tiles:
        i, j = divmod(int(t), k)
        for (ni, nj), (here, there) in (((i, j + 1), (east, west)), ((i + 1, j), (north, south))):
            if ni < k and nj < k:
                u = rng.choice(here, 20) + t * n0
                v = rng.choice(there, 20) + (ni * k + nj) * n0
                src += [u, v]
                dst += [v, u]
    arc_from, arc_to = np.concatenate(src), np.concatenate(dst)
    key = np.unique(arc_from * (n0 * k * k) + arc_to, return_index=True)[1]
    arc_from, arc_to = arc_from[np.sort(key)], arc_to[np.sort(key)]
    is_conn = np.ones(arc_from.size, dtype=bool)
    is_conn[: k * k * g0.n_arcs] = False
    w = np.empty(arc_from.size)
    w[~is_conn] = np.tile(w0.weights, k * k)
    w[is_conn] = pot[arc_to[is_conn]] - pot[arc_from[is_conn]] + 0.02
    t = time.perf_counter()
    g = search.TurnGraph(arc_from, arc_to, n_vertices=n0 * k * k)
    weighting = search.reweight(g, w, phi=pot)
    row = {"region": f"andorra mosaic {k}×{k}", "vertices": g.n_vertices, "arcs": g.n_arcs,
           "weights_s": time.perf_counter() - t}  # fmt: skip
    ti, tj = np.divmod(np.repeat(tiles, n0), k)
    lat = np.tile(lat0, k * k) + ti * d_lat
    lon = np.tile(lon0, k * k) + tj * d_lon
    rng = np.random.default_rng(18)
    queries = []
    for _ in range(n_q):
        a, b = rng.integers(g.n_vertices, size=(2, 2))
        queries.append((a, b, np.zeros(2), np.zeros(2)))
    return _bench(row, g, weighting, lat, lon, queries, np.tile(r.edge_length_m, k * k))


COLUMNS = [
    ("region", "region", "{}"), ("vertices", "vertices", "{:,}"), ("cch_arcs", "CCH arcs", "{:,}"),
    ("weights_s", "weights s", "{:.2f}"), ("order_s", "order s", "{:.2f}"),
    ("contract_s", "contract s", "{:.2f}"), ("pre_rss_mib", "pre ΔRSS MiB", "{:.0f}"),
    ("pre_mib", "pre MiB", "{:.1f}"), ("cust_s", "custom. s", "{:.3f}"),
    ("cust_mib", "custom. MiB", "{:.1f}"), ("queries", "queries", "{}"),
    ("mismatch", "≠ Dijkstra", "{}"), ("space", "search space", "{:.0f}"),
    ("dij_p50", "Dijkstra p50 ms", "{:.2f}"), ("dij_p95", "p95", "{:.2f}"),
    ("cch_p50", "CCH p50 ms", "{:.3f}"), ("cch_p95", "p95", "{:.3f}"),
    ("speedup", "speed-up p50", "{:.1f}×"),
    ("rk_p50", "RK int p50 ms", "{:.3f}"), ("rk_worst_rel", "RK worst rel. err", "{:.1e}"),
    ("rk_cust_s", "RK custom. s", "{:.3f}"),
    ("via_p50", "via p50 ms", "{:.2f}"), ("cvia_p50", "CCH via p50 ms", "{:.2f}"),
    ("via_speedup", "via speed-up", "{:.1f}×"),
    ("via_routes", "via routes", "{:.2f}"), ("cvia_routes", "CCH via routes", "{:.2f}"),
    ("via_extra", "via 2nd +cost", "{:.3g}"), ("cvia_extra", "CCH via 2nd +cost", "{:.3g}"),
]  # fmt: skip


def table(rows: list[dict]) -> str:
    lines = ["| " + " | ".join(c[1] for c in COLUMNS) + " |",
             "|" + "---|" * len(COLUMNS)]  # fmt: skip
    for row in rows:
        cells = [fmt.format(row[k]) if k in row else "–" for k, _, fmt in COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _option(argv: list[str], name: str) -> str | None:
    """``--name=value`` (``python -m benchmarks`` reads bare words as benchmark names)."""
    return next((a.split("=", 1)[1] for a in argv if a.startswith(f"--{name}=")), None)


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if _option(argv, "exact-region"):
        row = bench_exact(_option(argv, "exact-region"), int(_option(argv, "pairs") or 500))
        for k, v in row.items():
            print(f"{k:24} {v}")
        return
    n_q = 50 if "--quick" in argv else 300
    hier.warm_up()
    warm_alternatives()
    rows = []
    data = default_data_dir() / "osm"
    regions = [
        ("andorra", lambda: load_region("andorra")),
        ("monaco", lambda: load_region("monaco")),
        (
            "krems",
            lambda: load_region(region_from_files("krems", [data / "krems.osm.gz"], country="AT")),
        ),
    ]
    if "--no-grid" not in argv:
        from benchmarks.bench_route_scale import large_region

        regions.append(("grid155", lambda: large_region()[0]))
    if "--no-regions" in argv:  # only the --pbf / --mosaic / --turn-grid rows
        regions = []
    for name, load in regions:
        rows.append(bench_router(name, RegionRouter(load()), n_q))
        print(table(rows[-1:]), flush=True)
    pbf = _option(argv, "pbf")
    if pbf is not None:
        pbf = Path(pbf)
        dem = default_data_dir() / "dem" / "N42E001.hgt.zip"
        country = _option(argv, "country") or "ES"
        name = pbf.name.split(".")[0]
        region = load_region(region_from_files(name, [pbf], [dem], country=country))
        rows.append(bench_router(pbf.name, RegionRouter(region), min(n_q, 40),
                                 model_weights="--model-weights" in argv))  # fmt: skip
        print(table(rows[-1:]), flush=True)
    if _option(argv, "mosaic"):
        rows.append(bench_mosaic(int(_option(argv, "mosaic")), min(n_q, 40)))
    if _option(argv, "turn-grid"):
        rows.append(bench_turn_grid(int(_option(argv, "turn-grid")), min(n_q, 40)))
    print("\n" + table(rows))


if __name__ == "__main__":
    main()
