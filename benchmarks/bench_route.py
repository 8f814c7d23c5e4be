"""Eco routing on the real Andorra and Monaco graphs: latency, optimality, fidelity, savings.

``python -m benchmarks route [--quick] [--part=latency|quality|savings ...]`` prints, and writes to
``docs/routing_benchmark.md`` (with ``docs/eco_vs_fastest.png``):

1. **Latency** of a warm ``/route`` query (k = 3) over 200 seeded origin /
   destination pairs per region, p50 / p95, and the share of time spent in
   search, synthesis and energy; the same through HTTP, from a client to a
   real ``ecoroute serve`` process (uvicorn, JSON included).
2. **Optimality** against an independent search: for 100 seeded pairs, Yen's
   20 shortest simple paths by length, by time and by additive energy, every
   one re-synthesized and evaluated exactly as ``/route/evaluate`` does; how
   often one beats the returned eco route by more than 0.5 % (relative to
   max(|best|, 0.1 kWh)), and by how much.
3. **Fidelity** of the additive weights: their energy against the end-to-end
   re-synthesis of the same path, over every candidate evaluated.
4. **Eco vs fastest**: energy saving and time penalty of the eco route against
   the fastest, per region and signal mode.
5. **Distinct routes**: how many of the k = 3 routes come back (each a different
   path, the alternatives sharing ≤ 80 % of their length with every other), between
   graph nodes and between points off the network, on Andorra, Monaco and Krems.

Pairs are graph nodes moved 5–20 m in a random direction (so they snap onto
edges, not nodes), at least 300 m apart as the crow flies.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import ClassVar

import numpy as np

from app.energy import load_vehicle
from app.graph import load_region
from app.routing import router as P
from app.routing import sections as S
from app.routing.alternatives import k_shortest_simple_paths
from app.routing.alternatives import warm_up as warm_up_routing
from app.routing.search import NoRouteError, reweight
from app.synthesis.capping import warm_up as warm_up_synthesis

DOCS = Path(__file__).resolve().parents[1] / "docs"
REGIONS = ("andorra", "monaco")
VEHICLE = "leaf-2013"


def pairs_in_band(region, rng: np.random.Generator, n: int, band_m=(300.0, np.inf)) -> list:
    """(origin, destination, crow-fly m): graph nodes moved 5–20 m off the network, their
    crow-fly distance within ``band_m``."""
    out = []
    lat0 = np.radians(float(np.mean(region.node_lat)))
    while len(out) < n:
        a, b = rng.integers(region.n_nodes, size=2)
        dx = (region.node_lon[b] - region.node_lon[a]) * 111_320 * np.cos(lat0)
        dy = (region.node_lat[b] - region.node_lat[a]) * 110_540
        if not band_m[0] <= np.hypot(dx, dy) <= band_m[1]:
            continue
        pts = []
        for node in (a, b):
            r, th = rng.uniform(5, 20), rng.uniform(0, 2 * np.pi)
            pts.append(
                (
                    float(region.node_lon[node] + r * np.cos(th) / (111_320 * np.cos(lat0))),
                    float(region.node_lat[node] + r * np.sin(th) / 110_540),
                )
            )
        out.append((pts[0], pts[1], float(np.hypot(dx, dy))))
    return out


def _pairs(region, rng: np.random.Generator, n: int) -> list[tuple[tuple, tuple]]:
    """Origin / destination pairs at least 300 m apart (module docstring)."""
    return [(o, d) for o, d, _ in pairs_in_band(region, rng, n)]


class _Timer:
    """Adds up the time spent in selected planner functions (search / synthesis / energy)."""

    GROUPS: ClassVar[dict[str, tuple[tuple[object, str], ...]]] = {
        "search": ((P, "shortest_path"), (P, "via_alternatives"), (P, "deviations")),
        "synthesis": ((S, "plan_runs"), (S, "synthesize_runs"), (S, "join_sections")),
        "energy": ((P, "section_totals"), (S, "cumulative_energy_j")),
    }

    def __init__(self) -> None:
        self.acc = dict.fromkeys(self.GROUPS, 0.0)
        self._orig = {}

    def __enter__(self):
        for group, names in self.GROUPS.items():
            for mod, name in names:
                f = getattr(mod, name)
                self._orig[(mod, name)] = f

                def wrapped(*a, _f=f, _g=group, **k):
                    t = time.perf_counter()
                    try:
                        return _f(*a, **k)
                    finally:
                        self.acc[_g] += time.perf_counter() - t

                setattr(mod, name, wrapped)
        return self

    def __exit__(self, *exc):
        for (mod, name), f in self._orig.items():
            setattr(mod, name, f)


def latency(name: str, n: int) -> dict:
    region = load_region(name)
    rr = P.RegionRouter(region)
    veh = load_vehicle(VEHICLE)
    opt = P.RouteOptions(k=3, signals="expected")
    rr.weights(veh, opt)  # warm
    warm_up_synthesis()  # the compiled kernels, as a server does at start (app/main.py)
    warm_up_routing()
    pairs = _pairs(region, np.random.default_rng(2024), n)

    def one_pass() -> list[float]:
        out = []
        for o, d in pairs:
            t = time.perf_counter()
            try:
                rr.route(rr.snap(*o), rr.snap(*d), veh, opt)
            except P.RouteNotFoundError:
                out.append(np.nan)
                continue
            out.append(time.perf_counter() - t)
        return out

    with _Timer() as timer:
        first = one_pass()
    lat = [x for x in first if np.isfinite(x)]
    total = sum(lat)
    # The same pairs twice more, each pair's best of the three passes: what a query costs
    # when no other tenant of this shared machine takes the core meanwhile (timeit's
    # reading); the first pass alone is the plain figure.
    best = np.fmin(np.fmin(first, one_pass()), one_pass())
    best = best[np.isfinite(best)]
    http = _http_latency(name, pairs)
    t_w = time.perf_counter()
    P.RegionRouter(region).weights(veh, opt)
    weights_s = time.perf_counter() - t_w
    return {
        "region": name,
        "n": len(lat),
        "p50_ms": 1e3 * float(np.percentile(lat, 50)),
        "p95_ms": 1e3 * float(np.percentile(lat, 95)),
        "best_p50_ms": 1e3 * float(np.percentile(best, 50)),
        "best_p95_ms": 1e3 * float(np.percentile(best, 95)),
        "http_p50_ms": 1e3 * float(np.percentile(http, 50)),
        "http_p95_ms": 1e3 * float(np.percentile(http, 95)),
        "shares": {g: v / total for g, v in timer.acc.items()},
        "weights_s": weights_s,
    }


@contextmanager
def served_region(name: str, *, timeout_s: float = 60.0, ready_s: float = 60.0):
    """A ``httpx.Client`` on ``ecoroute serve --region name`` in its own process (uvicorn)
    on a free port, once its ``/health`` answers (it loads the region from graph_cache/);
    the server is stopped on exit."""
    import httpx

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    cmd = [sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--region", name,
           "--log-level", "warning"]  # fmt: skip
    server = subprocess.Popen(cmd, stdout=subprocess.DEVNULL)
    try:
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=timeout_s) as client:
            for _ in range(int(ready_s / 0.1)):
                try:
                    if client.get("/health").status_code == 200:
                        break
                except httpx.TransportError:
                    pass
                time.sleep(0.1)
            yield client
    finally:
        server.terminate()
        server.wait(timeout=30)


def _http_latency(name: str, pairs: list) -> list[float]:
    """Seconds per ``POST /route`` (k = 3, signals expected) to a real server: ``ecoroute
    serve`` in its own process (uvicorn), one keep-alive client, the same pairs, after a
    warm-up query (which builds the weights)."""

    def body(o, d):
        return {"origin": {"lon": o[0], "lat": o[1]},
                "destination": {"lon": d[0], "lat": d[1]},
                "k": 3, "signals": "expected"}  # fmt: skip

    with served_region(name) as client:
        client.post("/route", json=body(*pairs[0])).raise_for_status()
        http = []
        for o, d in pairs:
            t = time.perf_counter()
            client.post("/route", json=body(o, d))
            http.append(time.perf_counter() - t)
    return http


def quality(name: str, n: int, n_yen: int = 20) -> dict:
    region = load_region(name)
    rr = P.RegionRouter(region)
    veh = load_vehicle(VEHICLE)
    opt = P.RouteOptions(k=3, signals="red")
    bundle = rr.weights(veh, opt)
    L = rr.region.edge_length_m
    to_edge = rr.region.turn_to_edge[rr.turn_ids]
    length_w = reweight(rr.graph, L[to_edge])
    pairs = _pairs(region, np.random.default_rng(7), n)
    gaps, add_diff, worse = [], [], []
    for o, d in pairs:
        so, sd = rr.snap(*o), rr.snap(*d)
        try:
            routes, _ = rr.route(so, sd, veh, opt)
        except P.RouteNotFoundError:
            continue
        eco = routes[0]
        for ev in routes:
            if ev.additive_energy_j is not None and np.isfinite(ev.additive_energy_j):
                add_diff.append((ev.additive_energy_j - ev.energy_j) / max(abs(ev.energy_j), 3.6e5))
        s_off = dict(zip(so.start_edges, so.start_offsets_m, strict=True))
        d_off = dict(zip(sd.end_edges, sd.end_offsets_m, strict=True))
        src, dst = list(so.start_edges), list(sd.end_edges)
        found = set()
        for w in (length_w, bundle.time, bundle.energy):
            try:
                paths = k_shortest_simple_paths(w, src, dst, k=n_yen, allow_single_vertex=False)
            except NoRouteError:
                paths = []
            found.update(tuple(int(v) for v in p.vertices) for p in paths)
        best = eco.energy_j
        for edges in found:
            ev = rr.evaluate_path(
                list(edges),
                veh,
                opt,
                start_offset_m=s_off[edges[0]],
                end_offset_m=d_off[edges[-1]],
                full=False,
            )
            best = min(best, ev.energy_j)
        gap = (eco.energy_j - best) / max(abs(best), 3.6e5)
        gaps.append(gap)
        if gap > 0.005:
            worse.append(gap)
    g = np.array(gaps)
    a = np.abs(np.array(add_diff))
    return {
        "region": name,
        "n": len(g),
        "beaten_pct": 100.0 * float(np.mean(g > 0.005)),
        "beaten_any_pct": 100.0 * float(np.mean(g > 1e-9)),
        "worst_gap_pct": 100.0 * float(g.max(initial=0.0)),
        "mean_gap_when_beaten_pct": 100.0 * float(np.mean(worse)) if worse else 0.0,
        "additive_median_pct": 100.0 * float(np.median(a)),
        "additive_p90_pct": 100.0 * float(np.percentile(a, 90)),
        "additive_n": int(a.size),
    }


def savings(name: str, n: int) -> dict:
    region = load_region(name)
    rr = P.RegionRouter(region)
    veh = load_vehicle(VEHICLE)
    pairs = _pairs(region, np.random.default_rng(99), n)
    out = {}
    for signals in ("red", "green", "expected"):
        opt = P.RouteOptions(k=3, signals=signals)
        s, t = [], []
        for o, d in pairs:
            try:
                _, summary = rr.route(rr.snap(*o), rr.snap(*d), veh, opt)
            except P.RouteNotFoundError:
                continue
            s.append(summary["eco_saving_pct"])
            t.append(summary["time_penalty_pct"])
        out[signals] = (np.array(s), np.array(t))
    return out


def distinct(name: str, n: int) -> dict:
    """Routes returned per k = 3 answer (signals expected) between ``n`` seeded node pairs
    and ``n`` off-network pairs, and how much the eco and the fastest route share."""
    region = _region(name)
    rr = P.RegionRouter(region)
    veh = load_vehicle(VEHICLE)
    opt = P.RouteOptions(k=3, signals="expected")
    rng = np.random.default_rng(31)
    out = {}
    for kind in ("nodes", "off"):
        counts, alt_shared, eco_fastest = [], [], []
        for o, d, _ in pairs_in_band(region, rng, n):
            if kind == "nodes":  # the nodes the off-network points were drawn around
                o, d = (_nearest_node(region, *p) for p in (o, d))
            try:
                routes, summary = rr.route(rr.snap(*o), rr.snap(*d), veh, opt)
            except P.RouteNotFoundError:
                continue
            counts.append(len(routes))
            eco_fastest.append(summary["eco_fastest_shared_pct"])
            for r in routes:
                if not (r.flags["eco"] or r.flags["fastest"]):
                    others = [x for x in routes if x is not r]
                    alt_shared.append(max(P.shared_fraction(r, x, rr.region) for x in others))
        c = np.array(counts)
        out[kind] = {
            "n": c.size,
            "returned": [int(np.sum(c == m)) for m in (3, 2, 1)],
            "alt_shared_max_pct": 100.0 * max(alt_shared, default=0.0),
            "eco_fastest_shared_median_pct": float(np.median(eco_fastest)),
            "eco_is_fastest_pct": 100.0 * float(np.mean(np.array(eco_fastest) >= 100.0 - 1e-9)),
        }
    return out


def _region(name: str):
    """A built-in region, or Krems from the shared data (a region never tuned on)."""
    if name != "krems":
        return load_region(name)
    from app.graph import default_data_dir, region_from_files

    osm = default_data_dir() / "osm" / "krems.osm.gz"
    return load_region(region_from_files("krems", [osm], country="AT"))


def _nearest_node(region, lon: float, lat: float) -> tuple[float, float]:
    d = np.hypot((region.node_lon - lon) * np.cos(np.radians(lat)), region.node_lat - lat)
    i = int(np.argmin(d))
    return float(region.node_lon[i]), float(region.node_lat[i])


def _plot(sv: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(sv), figsize=(6 * len(sv), 4.5), sharey=True)
    for ax, (name, modes) in zip(np.atleast_1d(axes), sv.items(), strict=True):
        for signals, (s, t) in modes.items():
            ax.scatter(t, s, s=12, alpha=0.6, label=signals)
        ax.set_title(f"{name}: eco route vs fastest ({VEHICLE})")
        ax.set_xlabel("time penalty (%)")
        ax.grid(alpha=0.3)
        ax.legend(title="signals")
    np.atleast_1d(axes)[0].set_ylabel("energy saving (%)")
    fig.tight_layout()
    fig.savefig(DOCS / "eco_vs_fastest.png", dpi=100)


def _replace_section(path: Path, section: list[str]) -> None:
    """Swap the section that starts with ``section[0]`` in ``path`` (a re-run of one part)."""
    if not path.exists():
        return
    old = path.read_text().split("\n")
    if section[0] not in old:  # a new part: appended
        path.write_text("\n".join([*old, *section]))
        return
    start = old.index(section[0])
    end = next((i for i in range(start + 1, len(old)) if old[i].startswith("## ")), len(old))
    path.write_text("\n".join([*old[:start], *section, *old[end:]]))


def _latency_section(n: int) -> list[str]:
    lines = [
        "## Latency of a warm /route, k = 3, signals expected",
        "",
        "p50 / p95: one pass over the pairs; *best of 3*: each pair's least time over three "
        "passes (other tenants of this shared machine take cores at times).",
        "",
        "| region | pairs | p50 ms | p95 ms | best of 3: p50 ms | p95 ms | HTTP p50 ms "
        "| HTTP p95 ms | search | synthesis | energy | weights build s |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in REGIONS:
        r = latency(name, n)
        sh = r["shares"]
        lines.append(
            f"| {name} | {r['n']} | {r['p50_ms']:.1f} | {r['p95_ms']:.1f} | "
            f"{r['best_p50_ms']:.1f} | {r['best_p95_ms']:.1f} | {r['http_p50_ms']:.1f} "
            f"| {r['http_p95_ms']:.1f} | {100 * sh['search']:.0f} % | "
            f"{100 * sh['synthesis']:.0f} % | {100 * sh['energy']:.0f} % | {r['weights_s']:.2f} |"
        )
        print(lines[-1], flush=True)
    return [*lines, ""]


def _quality_section(n: int) -> list[str]:
    lines = [
        "## Optimality against Yen (20 by length, time, energy) and additive fidelity",
        "",
        "signals red. *beaten*: some independently found path, re-synthesized, uses "
        "more than 0.5 % less energy than the eco route (target: under 2 % of pairs).",
        "",
        "| region | pairs | beaten > 0.5 % | beaten at all | worst gap | mean gap when beaten "
        "| additive vs synthesis: median abs | p90 abs | candidates |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name in REGIONS:
        q = quality(name, n)
        lines.append(
            f"| {name} | {q['n']} | {q['beaten_pct']:.1f} % | {q['beaten_any_pct']:.1f} % | "
            f"{q['worst_gap_pct']:.2f} % | {q['mean_gap_when_beaten_pct']:.2f} % | "
            f"{q['additive_median_pct']:.2f} % | {q['additive_p90_pct']:.2f} % | "
            f"{q['additive_n']} |"
        )
        print(lines[-1], flush=True)
    return [*lines, ""]


def _savings_section(n: int) -> list[str]:
    lines = [
        "## Eco route vs fastest route",
        "",
        "Saving relative to max(|E_fastest|, 0.1 kWh) (a downhill route's net energy can be ~0).",
        "",
        "| region | signals | pairs | saving median | saving p90 | saving max | penalty median "
        "| penalty p90 | eco ≠ fastest |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    sv = {}
    for name in REGIONS:
        sv[name] = savings(name, n)
        for signals, (s, t) in sv[name].items():
            lines.append(
                f"| {name} | {signals} | {s.size} | {np.median(s):.2f} % | "
                f"{np.percentile(s, 90):.2f} % | {s.max():.2f} % | {np.median(t):.2f} % | "
                f"{np.percentile(t, 90):.2f} % | {100 * np.mean(s > 1e-9):.0f} % |"
            )
            print(lines[-1], flush=True)
    _plot(sv)
    return [*lines, "", "![eco vs fastest](eco_vs_fastest.png)", ""]


def _distinct_section(n: int) -> list[str]:
    lines = [
        "## Distinct routes",
        "",
        "k = 3, signals expected; *nodes*: origin and destination on graph nodes, *off*: "
        "5–20 m off the network. Alternatives (neither eco nor fastest) share at most 80 % of "
        "the shorter route's length with every other route returned.",
        "",
        "| region | ends | answers | 3 / 2 / 1 routes | alternatives' largest share "
        "| eco–fastest share, median | eco is fastest |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in (*REGIONS, "krems"):
        for kind, r in distinct(name, n).items():
            lines.append(
                f"| {name} | {kind} | {r['n']} | {' / '.join(map(str, r['returned']))} | "
                f"{r['alt_shared_max_pct']:.1f} % | {r['eco_fastest_shared_median_pct']:.1f} % | "
                f"{r['eco_is_fastest_pct']:.0f} % |"
            )
            print(lines[-1], flush=True)
    return [*lines, ""]


PARTS = {"latency": _latency_section, "quality": _quality_section, "savings": _savings_section,
         "distinct": _distinct_section}  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    """``--quick`` for small samples (nothing written); ``--part=NAME`` (repeatable) to
    re-run some sections and replace them in docs/routing_benchmark.md."""
    argv = sys.argv[1:] if argv is None else argv
    quick = "--quick" in argv
    sizes = {"latency": 40, "quality": 15, "savings": 20, "distinct": 10} if quick else {
        "latency": 200, "quality": 100, "savings": 100, "distinct": 50}  # fmt: skip
    chosen = [a.removeprefix("--part=") for a in argv if a.startswith("--part=")] or list(PARTS)
    out = DOCS / "routing_benchmark.md"
    header = [
        "# Routing benchmark",
        "",
        f"`python -m benchmarks route` (vehicle {VEHICLE}, "
        f"max_accel 2.5 m/s², 2-core machine; generated by benchmarks/bench_route.py)",
        "",
    ]
    sections = {name: PARTS[name](sizes[name]) for name in chosen}
    if quick:
        return
    if set(chosen) == set(PARTS):
        out.write_text("\n".join(header + [line for name in PARTS for line in sections[name]]))
    else:
        for section in sections.values():
            _replace_section(out, section)


if __name__ == "__main__":
    main()
