"""What a new weight set costs: time, peak memory and bytes per arc, per region.

``python -m benchmarks weights [--pbf=PATH] [--dem=PATH] [--grid=SIDE] [--tile=N] [--regions=a,b]``

For each region, in a fresh subprocess (so that the peak RSS is that process's alone):
load the region, build its :class:`~app.routing.router.RegionRouter`, compute one weight
set (``first``: kernels loaded from numba's cache, the region's first set), then two new
settings, each measured alone: ``red`` (another ``max_accel``, every signal red) and
``expected`` (another ``max_accel``, signals red with ``p_red``, i.e. the red and the
green case blended). Each is timed, and its peak RSS increment is the kernel's high-water
mark (``VmHWM``, reset through ``/proc/self/clear_refs`` just before) minus the RSS just
before. Bytes per arc are the arrays of one weight bundle (``Weights`` and the reweighted
energy, time and length of every arc) over the allowed turns (arcs of the turn graph).
"vs main": the largest relative difference of the ``red`` and ``expected`` sets' sums
from those of the numpy cost model (:data:`MAIN_SUMS`; Andorra and its tiling).

Regions:

* ``andorra``, ``monaco`` (the built real regions);
* ``--pbf=PATH``: any OSM extract, built by ``region_from_files`` + ``load_region`` on the
  Andorra SRTM tile (``--dem=PATH`` to change it) with Andorra's speed defaults
  (``--country=XX``) into a temporary cache;
* ``--grid=SIDE``: the synthetic street grid of ``bench_route_scale`` at ``SIDE × SIDE``
  intersections (155: 27.6k edges), written and built the same way;
* ``--tile=N``: Andorra's graph repeated ``N`` times side by side (disjoint copies, with
  their real grades, turns, limits and stops; 360 copies: 1.0 × 10^6 edges). It stands in
  for a country-size region until one is built here (a 10^6-edge build takes ~7 GiB).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
MAIN_SUMS = {
    "andorra": {"red": (354300493.90599954, 18020194.65645484, 8111.83721468445),
                "expected": (354646812.98966837, 25365471.56464404, 6179.046685868166)},
    "andorrax360": {"red": (127548177806.15985, 6487270076.323744, 2920261.3972864016),
                    "expected": (127672852676.28061, 9131569763.271854, 2224456.8069125395)},
}  # fmt: skip
"""Sums of the edge energies, turn energies and turn times (J, J, s) of the ``red`` and
``expected`` sets, computed by the numpy cost model the compiled one replaced (main at
bf5d3a2): each row reports the largest relative difference from them."""
CACHE = Path(tempfile.gettempdir()) / "ecoroute-bench-weights"
VEHICLE = "leaf-2013"


def tile_region(region, n: int):
    """``region`` repeated ``n`` times (disjoint copies shifted east by its width)."""
    from app.graph.region import RegionGraph

    a = {k: np.asarray(v) for k, v in region.arrays.items()}
    sizes = {
        "node": a["node_osmid"].size,
        "edge": a["edge_u"].size,
        "gp": a["gp_offset_m"].size,
        "geom": a["geom_lon"].size,
        "out": int(a["node_out_ptr"][-1]),
    }
    index_of = {  # array -> which id space its values index (shifted per copy)
        "edge_u": "node", "edge_v": "node", "turn_from_edge": "edge", "turn_to_edge": "edge",
        "edge_original": "edge", "node_osmid": "node", "edge_osmid": "edge",
    }  # fmt: skip
    ptrs = {"gp_ptr": "gp", "geom_ptr": "geom", "node_out_ptr": "out"}
    width = float(np.ptp(a["node_lon"])) + 0.01
    out = {}
    for k, v in a.items():
        if k in ("name_utf8", "name_ptr"):  # one string table: the copies index it alike
            out[k] = v
            continue
        if k in ptrs:
            step = sizes[ptrs[k]]
            parts = [v[:1]] + [v[1:] + i * step for i in range(n)]
            out[k] = np.concatenate(parts).astype(v.dtype)
            continue
        reps = [v] * n
        if k in index_of:
            step = sizes[index_of[k]]
            reps = [(v.astype(np.int64) + i * step).astype(v.dtype) for i in range(n)]
        elif k in ("node_lon", "geom_lon", "edge_min_lon", "edge_max_lon"):
            reps = [v + i * width for i in range(n)]
        out[k] = np.concatenate(reps)
    meta = dict(region.meta)
    meta["road_edges"] = region.n_road_edges * n if region.n_road_edges == region.n_edges else 0
    if meta["road_edges"] == 0:
        msg = "tiling a region with restricted edge copies is not supported"
        raise ValueError(msg)
    return RegionGraph(f"{region.name}x{n}", out, meta)


def _region(spec: dict):
    from app.graph import load_region, region_from_files
    from app.graph.regions import default_data_dir

    kind = spec["kind"]
    if kind == "named":
        return load_region(spec["name"])
    if kind == "tile":
        return tile_region(load_region("andorra"), spec["n"])
    dem = Path(spec.get("dem") or default_data_dir() / "dem" / "N42E001.hgt.zip")
    if kind == "grid":
        from benchmarks import bench_route_scale as S

        S.SIDE = spec["side"]
        osm = CACHE / f"grid{S.SIDE}.osm.pbf"
        if not osm.exists():
            S.write_grid_osm(osm, S.real_mix(), np.random.default_rng(S.SEED))
        name = f"grid{S.SIDE}"
    else:
        osm = Path(spec["pbf"])
        name = osm.name.split(".")[0]
    country = spec.get("country") or "AD"
    return load_region(region_from_files(name, [osm], [dem], country), cache_dir=CACHE)


def _status_kib(field: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    return 0


def _measured(fn):
    """(wall s, CPU s, peak RSS increment in MiB) of ``fn()`` (on a shared machine the CPU
    time is the steadier figure)."""
    rss0 = _status_kib("VmRSS")
    try:
        Path("/proc/self/clear_refs").write_text("5")  # reset VmHWM to the current RSS
    except OSError:
        pass
    t, c = time.perf_counter(), time.process_time()
    fn()
    dt, dc = time.perf_counter() - t, time.process_time() - c
    return dt, dc, (_status_kib("VmHWM") - rss0) / 1024.0


def _bundle_bytes(bundle) -> int:
    total = bundle.weights.nbytes
    for g in (bundle.energy, bundle.time, bundle.length):
        total += sum(x.nbytes for x in vars(g).values() if isinstance(x, np.ndarray))
    return total


def child(spec: dict) -> dict:
    """One region's measurements (run in a fresh process)."""
    from app.energy import load_vehicle
    from app.routing import router as P
    from app.routing import weights as W
    from app.synthesis.capping import warm_up

    warm_up()
    t = time.perf_counter()
    region = _region(spec)
    load_s = time.perf_counter() - t
    t = time.perf_counter()
    rr = P.RegionRouter(region)
    router_s = time.perf_counter() - t
    veh = load_vehicle(VEHICLE)
    out = {"region": region.name, "edges": region.n_edges, "arcs": int(rr.turn_ids.size),
           "load_s": load_s, "router_s": router_s,
           "rss_mib": _status_kib("VmRSS") / 1024}  # fmt: skip
    bundle = {}

    def run(key, **opt):
        bundle[key] = rr.weights(veh, P.RouteOptions(**opt))

    def settle():  # a small region's endpoint tables fill in the background: not timed
        for t in threading.enumerate():
            if t is not threading.current_thread() and t.daemon:
                t.join()

    out["first_s"], out["first_cpu_s"], out["first_mib"] = _measured(
        lambda: run("first", max_accel_mps2=2.5)
    )
    settle()
    out["red_s"], out["red_cpu_s"], out["red_mib"] = _measured(
        lambda: run("red", max_accel_mps2=2.0)
    )
    settle()
    out["expected_s"], out["expected_cpu_s"], out["expected_mib"] = _measured(
        lambda: run("expected", max_accel_mps2=3.0, signals="expected", p_red=0.5)
    )
    out["bytes_per_arc"] = _bundle_bytes(bundle["red"]) / out["arcs"]
    if region.name in MAIN_SUMS:
        diff = 0.0
        for key, ref in MAIN_SUMS[region.name].items():
            w = bundle[key].weights
            got = (w.edge_energy_j.sum(), w.turn_energy_j.sum(), w.turn_time_s.sum())
            diff = max(diff, *(abs(g / r - 1.0) for g, r in zip(got, ref, strict=True)))
        out["vs_main"] = diff
    settle()
    if region.n_edges <= W.ENDPOINT_PREFILL_EDGES:  # what the background fill costs
        c = time.process_time()
        bundle["red"].weights.ends.prefill(region.n_edges)
        out["prefill_cpu_s"] = time.process_time() - c
    return out


def _specs(argv: list[str]) -> list[dict]:
    opts = dict(a.removeprefix("--").split("=", 1) for a in argv if a.startswith("--") and "=" in a)
    names = opts.get("regions", "andorra,monaco").split(",")
    specs = [{"kind": "named", "name": n} for n in names if n]
    if "pbf" in opts:
        specs.append({"kind": "pbf", "pbf": opts["pbf"], "dem": opts.get("dem"),
                      "country": opts.get("country")})  # fmt: skip
    if "grid" in opts:
        specs.append({"kind": "grid", "side": int(opts["grid"]), "dem": opts.get("dem")})
    if "tile" in opts:
        specs.append({"kind": "tile", "n": int(opts["tile"])})
    return specs


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "--child":
        print("RESULT " + json.dumps(child(json.loads(argv[1]))), flush=True)
        return
    rows = []
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for spec in _specs([a for a in argv if a != "weights"]):
        proc = subprocess.run(
            [sys.executable, "-m", "benchmarks.bench_weights", "--child", json.dumps(spec)],
            capture_output=True, text=True, cwd=ROOT, env=env, check=False,
        )  # fmt: skip
        res = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
        if proc.returncode or not res:
            print(f"{spec}: failed (exit {proc.returncode})\n{proc.stderr[-2000:]}")
            continue
        rows.append(json.loads(res[-1].removeprefix("RESULT ")))
        print(_row(rows[-1]), flush=True) if len(rows) > 1 else print(_header() + _row(rows[-1]))
    return rows


def _header() -> str:
    return (
        "| region | edges | arcs | first s | red s (CPU s) | red +MiB | expected s (CPU s) "
        "| expected +MiB | B/arc | ends prefill CPU s | vs main |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n"
    )


def _row(r: dict) -> str:
    prefill = f"{r['prefill_cpu_s']:.3f}" if "prefill_cpu_s" in r else "(on demand)"
    return (
        f"| {r['region']} | {r['edges']:,} | {r['arcs']:,} | {r['first_s']:.2f} | "
        f"{r['red_s']:.3f} ({r['red_cpu_s']:.3f}) | {r['red_mib']:.0f} | "
        f"{r['expected_s']:.3f} ({r['expected_cpu_s']:.3f}) | "
        f"{r['expected_mib']:.0f} | {r['bytes_per_arc']:.0f} | {prefill} | "
        + (f"{r['vs_main']:.1e} |" if "vs_main" in r else "— |")
    )


if __name__ == "__main__":
    main()
