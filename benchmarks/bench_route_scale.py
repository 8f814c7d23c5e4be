"""How a warm ``/route`` (k = 3) scales: Andorra against a synthetic graph ten times larger.

``python -m benchmarks route_scale [--quick]`` prints, and writes ``docs/routing_scale.md``.

The large graph is a street grid written as an OSM PBF file and built by the
project's own builder (``region_from_files`` → ``load_region``: osmium reader,
osmnx drive filter, simplification, largest strongly connected component, speed
imputation, DEM grades, turns), cached in a temporary folder, never in the
project. What is real about it:

- **Terrain**: its nodes lie on the Andorra SRTM tile (N42E001), at the
  tile's southern edge (pre-Pyrenees near Berga: of all ~20 km windows of the
  tile, the one whose grid grades can follow real road grades with the most
  segments kept), and the builder samples its grades from the DEM like any
  region's.
- **Which streets exist**: a grid laid straight over this terrain is far
  steeper than real roads (mean |grade| 14–20 % in every window of the tile;
  real roads in Andorra and Monaco: 7–9 %). Roads avoid slopes, so each grid
  segment is kept with a probability proportional to (real road length at its
  |grade|) / (grid length at its |grade|), capped at 1 and scaled so that
  ``KEEP`` of the segments are kept (just above the square lattice's bond
  percolation threshold, 0.5, so that a large connected component exists); the
  histograms are of mean |piece grade| per edge, measured on the Andorra and
  Monaco graphs. Steep hillsides become sparse and valleys dense.
- **Road classes, speed limits, one-ways, stops**: per grid line a class drawn
  from the length share of each class in Andorra + Monaco; per way a
  ``maxspeed`` tag with that class's tagged share, its value drawn from the
  tagged values of that class (length-weighted), the rest imputed by the builder
  (osmnx, as for real regions); one-way ways at each class's real share;
  ``traffic_signals`` and ``mini_roundabout`` nodes on intersections at the
  real density of signals and roundabout stops per edge. (No stop or give-way
  signs: Andorra and Monaco have none.)

Latency is measured as in ``bench_route.latency`` (same pair generator, same
``_Timer`` shares), for all pairs ≥ 300 m apart and for a crow-fly band
(``BAND_M``) that makes the routes of the two graphs comparable in length.

BLAS is pinned to one thread (``OPENBLAS_NUM_THREADS=1`` etc., unless set, and
only when numpy is not imported yet): on this shared 2-core machine, with
another process busy, OpenBLAS's threads made Andorra's p50 ~3× slower
(35 → 99 ms) and noisy, which would swamp the comparison.
"""

from __future__ import annotations

import os
import sys

BLAS_PINNED = "numpy" not in sys.modules
if BLAS_PINNED:
    for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_var, "1")

import itertools  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections import defaultdict  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from app.energy import load_vehicle  # noqa: E402
from app.graph import STOP_ROUNDABOUT, STOP_SIGNAL, load_region, region_from_files  # noqa: E402
from app.graph.dem import load_dem  # noqa: E402
from app.graph.regions import default_data_dir  # noqa: E402
from app.routing import router as P  # noqa: E402
from benchmarks.bench_route import VEHICLE, _Timer, pairs_in_band  # noqa: E402

DOCS = Path(__file__).resolve().parents[1] / "docs"
CACHE = Path(tempfile.gettempdir()) / "ecoroute-bench-route-scale"
REAL = ("andorra", "monaco")
CLASSES = ("primary", "secondary", "tertiary", "unclassified", "residential")
# Grid: SIDE x SIDE intersections SPACING_M apart, south-west corner at ORIGIN (lon, lat).
SIDE, SPACING_M, ORIGIN = 155, 125.0, (1.70, 42.005)
KEEP = 0.55  # target share of grid segments kept (before the largest component)
BAND_M = (1000.0, 4000.0)
SEED = 2024
M_LAT = 110_540.0


def _m_lon(lat: float) -> float:
    return 111_320.0 * np.cos(np.radians(lat))


def _abs_grade_bins() -> np.ndarray:
    return np.array([*np.arange(0.0, 0.25, 0.02), 0.2501])


def real_mix() -> dict:
    """What the Andorra and Monaco graphs hold, length-weighted: class shares, tagged
    speed limits per class, one-way shares, stop densities, |grade| histogram."""
    length = defaultdict(float)
    tagged = defaultdict(float)
    values = defaultdict(lambda: defaultdict(float))
    oneway = defaultdict(float)
    g_hist = np.zeros(len(_abs_grade_bins()) - 1)
    n_edges = n_nodes = n_signal_nodes = n_round_edges = 0
    for name in REAL:
        r = load_region(name)
        hw = np.array(r.highway_names)[r.edge_highway]
        L = r.edge_length_m
        for e in range(r.n_edges):
            c = str(hw[e]).removesuffix("_link")
            if c not in CLASSES:
                continue
            length[c] += L[e]
            if r.edge_speed_tagged[e]:
                tagged[c] += L[e]
                values[c][round(float(r.edge_speed_kph[e]))] += L[e]
            if r.edge_oneway[e] and not r.edge_roundabout[e]:
                oneway[c] += L[e]
        piece_abs = np.abs(r.gp_grade)
        edge_abs = np.add.reduceat(piece_abs, r.gp_ptr[:-1]) / np.diff(r.gp_ptr)
        g_hist += np.histogram(edge_abs, bins=_abs_grade_bins(), weights=L)[0]
        n_edges += r.n_edges
        n_nodes += r.n_nodes
        n_signal_nodes += int(np.sum(r.node_stop == STOP_SIGNAL))
        n_round_edges += int(np.sum(r.edge_end_stop == STOP_ROUNDABOUT))
    total = sum(length.values())
    mix = {}
    for c in CLASSES:
        vs = values[c]
        # Share of *ways* that are one-way: a one-way street has one directed edge, a
        # two-way street two, so f (share of directed length) = q / (2 - q).
        f = oneway[c] / length[c]
        mix[c] = {
            "share": length[c] / total,
            "tagged": tagged[c] / length[c],
            "values": np.array(sorted(vs)),
            "p": np.array([vs[v] for v in sorted(vs)]) / max(sum(vs.values()), 1e-9),
            "oneway": 2 * f / (1 + f),
        }
    return {
        "classes": mix,
        "signal_per_node": n_signal_nodes / n_nodes,
        "roundabout_stop_per_edge": n_round_edges / n_edges,
        "grade_hist": g_hist / g_hist.sum(),
    }


def write_grid_osm(path: Path, mix: dict, rng: np.random.Generator) -> dict:
    """Write the synthetic region's OSM file; returns what was generated."""
    import osmium

    n = SIDE
    lon0, lat0 = ORIGIN
    mlon = _m_lon(lat0 + n * SPACING_M / M_LAT / 2)
    # Intersections, jittered by up to ±20 % of the spacing.
    jy, jx = (rng.uniform(-0.2, 0.2, (2, n, n)) + np.mgrid[0:n, 0:n]) * SPACING_M
    lon = lon0 + jx / mlon
    lat = lat0 + jy / M_LAT
    # Segments: horizontal (i, j)-(i, j+1) and vertical (i, j)-(i+1, j).
    ids = np.arange(n * n).reshape(n, n)
    h_a, h_b = ids[:, :-1].ravel(), ids[:, 1:].ravel()
    v_a, v_b = ids[:-1, :].ravel(), ids[1:, :].ravel()
    seg_a, seg_b = np.concatenate([h_a, v_a]), np.concatenate([h_b, v_b])
    flon, flat = lon.ravel(), lat.ravel()

    # Mean |grade| of each segment over 4 equal pieces, from the same DEM the builder reads.
    dem_file = default_data_dir() / "dem" / "N42E001.hgt.zip"
    bounds = (float(flon.min()), float(flat.min()), float(flon.max()), float(flat.max()))
    dem = load_dem((dem_file,), bounds)
    t = np.linspace(0, 1, 5)[:, None]
    plon = flon[seg_a] + t * (flon[seg_b] - flon[seg_a])
    plat = flat[seg_a] + t * (flat[seg_b] - flat[seg_a])
    seg_len = np.hypot((flon[seg_b] - flon[seg_a]) * mlon, (flat[seg_b] - flat[seg_a]) * M_LAT)
    heights, _source = dem.sample(plon, plat)
    seg_grade = np.abs(np.diff(heights, axis=0)).mean(axis=0) / (seg_len / 4)
    bins = _abs_grade_bins()
    b = np.clip(np.digitize(np.minimum(seg_grade, 0.25), bins) - 1, 0, len(bins) - 2)
    grid_hist = np.bincount(b, minlength=len(bins) - 1) / b.size
    ratio = mix["grade_hist"] / np.maximum(grid_hist, 1e-12)
    lo, hi = 0.0, 1e3  # scale so that the mean keep probability is KEEP (capped at 1)
    for _ in range(60):
        c = (lo + hi) / 2
        lo, hi = (c, hi) if np.minimum(1, c * ratio[b]).mean() < KEEP else (lo, c)
    keep = rng.random(b.size) < np.minimum(1, c * ratio[b])

    # Ways: maximal runs of kept segments along each grid line; class per line.
    classes = list(CLASSES)
    share = np.array([mix["classes"][k]["share"] for k in classes])
    line_class = rng.choice(len(classes), size=2 * n, p=share / share.sum())
    m = n - 1
    kept_h = keep[: n * m].reshape(n, m)
    kept_v = keep[n * m :].reshape(m, n).T  # [column j, step i]
    ways: list[tuple[list[int], dict[str, str]]] = []
    for line in range(2 * n):
        row = kept_h[line] if line < n else kept_v[line - n]
        k = line if line < n else line - n
        run: list[int] = []
        for step in range(m + 1):
            on = step < m and row[step]
            if on:
                node_a = ids[k, step] if line < n else ids[step, k]
                if not run:
                    run.append(int(node_a))
                run.append(int(ids[k, step + 1] if line < n else ids[step + 1, k]))
            elif run:
                ways.append((run, _way_tags(classes[line_class[line]], mix, rng)))
                run = []

    degree = np.bincount(np.concatenate([seg_a[keep], seg_b[keep]]), minlength=n * n)
    junctions = np.flatnonzero(degree >= 3)
    # Roundabout stops per edge as in the real graphs: each mini-roundabout stops the
    # ~degree approaches of its node.
    p_round = mix["roundabout_stop_per_edge"] * 2 * keep.sum() / degree[junctions].sum()
    u = rng.random(junctions.size)
    p_signal = mix["signal_per_node"]
    node_tags = {int(j): {"highway": "traffic_signals"} for j in junctions[u < p_signal]}
    node_tags.update(
        {
            int(j): {"highway": "mini_roundabout"}
            for j in junctions[(u >= p_signal) & (u < p_signal + p_round)]
        }
    )

    # Two shape nodes per segment, ±4 m off the straight line (geometry like real streets).
    shape_id = n * n + 1
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.pbf")
    tmp.unlink(missing_ok=True)
    used = set()
    with osmium.SimpleWriter(str(tmp)) as w:
        way_nodes = []
        for refs, _tags in ways:
            out = [refs[0] + 1]
            for a, bb in itertools.pairwise(refs):
                for f in (1 / 3, 2 / 3):
                    dx, dy = rng.normal(0, 4.0, 2)
                    w.add_node(
                        osmium.osm.mutable.Node(
                            id=shape_id,
                            location=(
                                float(flon[a] + f * (flon[bb] - flon[a]) + dx / mlon),
                                float(flat[a] + f * (flat[bb] - flat[a]) + dy / M_LAT),
                            ),
                        )
                    )
                    out.append(shape_id)
                    shape_id += 1
                out.append(bb + 1)
            way_nodes.append(out)
            used.update(refs)
        for i in sorted(used):
            w.add_node(
                osmium.osm.mutable.Node(
                    id=i + 1, location=(float(flon[i]), float(flat[i])), tags=node_tags.get(i, {})
                )
            )
        for wid, (out, (_refs, tags)) in enumerate(zip(way_nodes, ways, strict=True), start=1):
            w.add_way(osmium.osm.mutable.Way(id=wid, nodes=out, tags=tags))
    tmp.replace(path)
    return {
        "grid": f"{n} x {n}",
        "segments": int(keep.size),
        "kept": int(keep.sum()),
        "ways": len(ways),
        "signals": sum(t["highway"] == "traffic_signals" for t in node_tags.values()),
        "mini_roundabouts": sum(t["highway"] == "mini_roundabout" for t in node_tags.values()),
        "grid_mean_abs_grade": float(np.minimum(seg_grade, 0.25).mean()),
        "kept_mean_abs_grade": float(np.minimum(seg_grade[keep], 0.25).mean()),
    }


def _way_tags(cls: str, mix: dict, rng: np.random.Generator) -> dict[str, str]:
    c = mix["classes"][cls]
    tags = {"highway": cls}
    if c["values"].size and rng.random() < c["tagged"]:
        tags["maxspeed"] = str(int(rng.choice(c["values"], p=c["p"])))
    if rng.random() < c["oneway"]:
        tags["oneway"] = "yes" if rng.random() < 0.5 else "-1"
    return tags


def large_region(rebuild: bool = False):
    """The synthetic region (built through the project's builder, cached in CACHE)."""
    mix = real_mix()
    osm = CACHE / f"grid{SIDE}.osm.pbf"
    gen = write_grid_osm(osm, mix, np.random.default_rng(SEED))
    dem = default_data_dir() / "dem" / "N42E001.hgt.zip"
    spec = region_from_files(f"grid{SIDE}", [osm], [dem], "AD")
    t = time.perf_counter()
    region = load_region(spec, cache_dir=CACHE, rebuild=rebuild)
    gen["load_or_build_s"] = time.perf_counter() - t
    gen["rebuilt"] = rebuild
    return region, gen, mix


def measure(region, n: int, band_m) -> dict:
    """Warm /route (k = 3, signals expected) over ``n`` seeded pairs in ``band_m``."""
    veh = load_vehicle(VEHICLE)
    opt = P.RouteOptions(k=3, signals="expected")
    t = time.perf_counter()
    rr = P.RegionRouter(region)
    init_s = time.perf_counter() - t
    t = time.perf_counter()
    rr.weights(veh, opt)
    weights_s = time.perf_counter() - t
    lat, snap, length, crow = [], [], [], []
    failed = 0
    with _Timer() as timer:
        for o, d, dist in pairs_in_band(region, np.random.default_rng(SEED), n, band_m):
            t = time.perf_counter()
            so, sd = rr.snap(*o), rr.snap(*d)
            t1 = time.perf_counter()
            try:
                routes, _ = rr.route(so, sd, veh, opt)
            except P.RouteNotFoundError:
                failed += 1
                continue
            lat.append(time.perf_counter() - t1)
            snap.append((t1 - t) / 2)
            length.append(routes[0].distance_m)
            crow.append(dist)
    total = sum(lat)
    return {
        "n": len(lat),
        "failed": failed,
        "init_s": init_s,
        "weights_s": weights_s,
        "mean_ms": 1e3 * float(np.mean(lat)),
        "p50_ms": 1e3 * float(np.percentile(lat, 50)),
        "p95_ms": 1e3 * float(np.percentile(lat, 95)),
        "snap_ms": 1e3 * float(np.median(snap)),
        "crow_km": float(np.mean(crow)) / 1e3,
        "route_km": float(np.mean(length)) / 1e3,
        "shares": {g: v / total for g, v in timer.acc.items()},
    }


def _graph_row(name: str, r) -> str:
    s = r.summary()
    L = r.edge_length_m
    return (
        f"| {name} | {r.n_nodes} | {r.n_edges} | {r.turn_from_edge.size} | {L.sum() / 2e3:.0f} "
        f"| {np.median(L):.0f} | {100 * np.mean(r.edge_oneway):.0f} % "
        f"| {100 * s['grade']['mean_abs']:.1f} % | {100 * np.mean(np.abs(r.gp_grade)):.1f} % "
        f"| {100 * np.mean(r.edge_speed_tagged):.0f} % "
        f"| {np.average(r.edge_speed_kph, weights=L):.0f} "
        f"| {s['stops']['signal']} | {s['stops']['roundabout']} |"
    )


def main(argv: list[str] | None = None) -> None:
    """``--quick``: 30 pairs per row, nothing written."""
    argv = sys.argv[1:] if argv is None else argv
    quick = "--quick" in argv
    n = 30 if quick else 150
    andorra = load_region("andorra")
    large, gen, _mix = large_region(rebuild=not quick)
    graphs = {"andorra": andorra, large.name: large}
    lines = [
        "# Routing at 10× scale",
        "",
        f"`python -m benchmarks route_scale` (generated by benchmarks/bench_route_scale.py; "
        f"vehicle {VEHICLE}, max_accel 2.5 m/s², signals expected, k = 3, shared 2-core machine, "
        f"BLAS threads: {os.environ.get('OPENBLAS_NUM_THREADS', 'default')}).",
        "",
        f"**{large.name}**: a synthetic {gen['grid']} street grid, {SPACING_M:.0f} m spacing "
        f"(intersections jittered ±20 %), on the Andorra SRTM tile at "
        f"{ORIGIN[1]:.3f}° N {ORIGIN[0]:.2f}° E (pre-Pyrenees near Berga), written as OSM PBF and "
        "built by the project's builder (`region_from_files` + `load_region`). Of its "
        f"{gen['segments']} segments (mean |grade| {100 * gen['grid_mean_abs_grade']:.1f} %), "
        f"{gen['kept']} are kept, chosen by grade so that their |grade| histogram follows the "
        f"real roads of Andorra and Monaco (kept: {100 * gen['kept_mean_abs_grade']:.1f} %); "
        f"{gen['ways']} ways with classes, maxspeed tags (or none, imputed), one-ways, "
        f"{gen['signals']} signal and {gen['mini_roundabouts']} mini-roundabout nodes drawn from "
        "the Andorra and Monaco graphs (see the module docstring). The builder keeps the largest "
        "strongly connected component. "
        f"{'Build' if gen['rebuilt'] else 'Cache load'} of the large graph: "
        f"{gen['load_or_build_s']:.1f} s. Its intersections are mostly 4-way, so it has "
        f"{large.turn_from_edge.size / large.n_edges:.1f} turns per edge (Andorra "
        f"{andorra.turn_from_edge.size / andorra.n_edges:.1f}) and fewer degree-2 nodes: "
        f"{large.n_edges / andorra.n_edges:.1f}× Andorra's edges (the search graph's vertices), "
        f"{large.turn_from_edge.size / andorra.turn_from_edge.size:.1f}× its turns (arcs), "
        f"{large.n_nodes / andorra.n_nodes:.1f}× its nodes.",
        "",
        "## Graphs",
        "",
        "| graph | nodes | edges | turns | road km (edges / 2) | median edge m | one-way edges "
        "| mean abs edge grade | mean abs piece grade | limits tagged | mean limit km/h "
        "| signals | roundabout nodes |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    lines += [_graph_row(name, r) for name, r in graphs.items()]
    lines += [
        "",
        "## Warm /route, k = 3",
        "",
        f"{n} seeded pairs per row (graph nodes moved 5–20 m off the network, as in "
        "bench_route). *all*: crow-fly ≥ 300 m; *band*: crow-fly "
        f"{BAND_M[0] / 1e3:.0f}–{BAND_M[1] / 1e3:.0f} km, so that routes are comparable. "
        "Latency is `RegionRouter.route` (snapping excluded: its median per point is its own "
        "column; `/route` snaps two points). Shares: time in search / synthesis / energy "
        "(bench_route._Timer) over total route time. Router init and weights: a fresh "
        "RegionRouter's first `weights()` (cold, once per vehicle and options).",
        "",
        "| graph | pairs | crow-fly mean km | eco route mean km | p50 ms | p95 ms | mean ms "
        "| search | synthesis | energy | snap ms / point | router init s | weights build s "
        "| no route |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for label, band in (("all", (300.0, np.inf)), ("band", BAND_M)):
        for name, r in graphs.items():
            m = measure(r, n, band)
            sh = m["shares"]
            lines.append(
                f"| {name} ({label}) | {m['n']} | {m['crow_km']:.1f} | {m['route_km']:.1f} "
                f"| {m['p50_ms']:.1f} | {m['p95_ms']:.1f} | {m['mean_ms']:.1f} "
                f"| {100 * sh['search']:.0f} % "
                f"| {100 * sh['synthesis']:.0f} % | {100 * sh['energy']:.0f} % "
                f"| {m['snap_ms']:.1f} | {m['init_s']:.2f} | {m['weights_s']:.2f} "
                f"| {m['failed']} |"
            )
            print(lines[-1], flush=True)
    lines.append("")
    print("\n".join(lines[: lines.index("## Warm /route, k = 3")]))
    if not quick:
        (DOCS / "routing_scale.md").write_text("\n".join(lines))


if __name__ == "__main__":
    main()
