"""Issue 18's latency targets, each a ratio measured in the same run as its reference.

``python -m benchmarks latency [--pairs=N] [--rounds=R] [--vehicle=NAME]`` (Andorra):

- RouteE Compass 0.19.5 in-process (its Python API, ``CompassApp.run``), energy-optimal, on
  the Compass dataset of the same road network, speeds and SRTM grades
  (``benchmarks/compass_andorra.py``, built into ``graph_cache/compass-andorra/``);
- ``POST /route`` over HTTP to a real ``ecoroute serve`` on a loopback port (uvicorn, one
  worker, ready by ``/ready``), k = 1 and k = 3, one persistent httpx client;

on the same N seeded pairs (graph nodes moved 5-20 m off the network, >= 300 m apart, as in
``bench_route``). Every pair is first asked once of each (warm-up: Compass's first queries,
our vehicle's weight set, the compiled kernels); then R rounds time the three, one pair at a
time in turn (Compass, k = 1, k = 3), so that the host's drift falls on all three alike.
Targets: ours <= Compass's p50 at k = 1 and at k = 3; k = 1 p50 <= 0.5 x k = 3 p50.
Compass's vehicle is its bundled 2017 Chevrolet Bolt model; ours is ``bolt-2017`` unless
``--vehicle`` says otherwise. Compass's per-query progress bars go to stderr, which is
pointed at /dev/null while it is timed (the printing is not counted against it).

``python -m benchmarks latency --region=PATH_OR_NAME [--dem=FILE] [--country=CC]`` (a big
region: a built-in or already built region's name, or an OSM file, built first with
``ecoroute build`` into the cache; options take ``=``, as ``python -m benchmarks`` reads bare
words as benchmark names; vehicle ``leaf-2013``, the server's default, unless ``--vehicle``):

- HTTP ``POST /route`` k = 3, one worker, warm, on N pairs 10-60 km apart as the crow flies:
  p50 / p95 (targets <= 100 ms / <= 250 ms);
- 1 and 2 workers (``--workers=1,2``), 8 closed-loop clients for ``--seconds=15`` each, after
  a warm-up load that every worker answers: answers per
  second (target: 2 workers >= 1.6 x one), RSS and PSS of each worker
  (``/proc/PID/smaps_rollup``) and the RSS of its mapped cache files, and the workers' CPU
  seconds per answer (``/proc/PID/stat``): on a host whose cores other processes hold, the
  answers per second of 2 workers cannot scale, but their CPU per answer still shows
  whether a second worker adds work of its own.

The numbers are written to ``docs/performance.md`` by hand from the printed tables, with
the machine's state; this module only prints.
"""

from __future__ import annotations

import asyncio
import os
import subprocess
import sys
import time
from pathlib import Path

import httpx
import numpy as np

from benchmarks.bench_load import Server, _closed_loop, _memory
from benchmarks.bench_route import pairs_in_band

SEED = 2024
TRIP_BAND_M = (10_000.0, 60_000.0)  # big region: crow-fly distance of a pair
TARGET_RATIO_COMPASS = 1.0
TARGET_K1_OVER_K3 = 0.5
TARGET_P50_MS, TARGET_P95_MS = 100.0, 250.0
TARGET_WORKER_SCALING = 1.6


def _cpu_s(pids: list[int]) -> float:
    """CPU seconds (user + system) the processes have used so far (/proc/PID/stat)."""
    tick = os.sysconf("SC_CLK_TCK")
    total = 0
    for pid in pids:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        total += int(fields[11]) + int(fields[12])  # utime, stime (fields 14, 15)
    return total / tick


def _wait_idle(pids: list[int], cache: str, *, timeout_s: float = 600) -> None:
    """Until every process maps the region's cache files and used < 10 % of a core over
    the last second (done warming)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        c0 = [_cpu_s([p]) for p in pids]
        time.sleep(1.0)
        busy = [_cpu_s([p]) - c for p, c in zip(pids, c0, strict=True)]
        if max(busy) < 0.1 and all(_memory(p, cache)["mapped_cache"] > 0 for p in pids):
            return


def _body(o: tuple, d: tuple, k: int, vehicle: str) -> dict:
    return {"origin": {"lon": o[0], "lat": o[1]}, "destination": {"lon": d[0], "lat": d[1]},
            "k": k, "vehicle": vehicle}  # fmt: skip


def _stats_ms(seconds: list[float]) -> dict[str, float]:
    ms = np.asarray(seconds, dtype=float) * 1e3
    ms = ms[np.isfinite(ms)]
    if not len(ms):
        return {"p50": np.nan, "p95": np.nan, "n": 0}
    return {"p50": float(np.percentile(ms, 50)), "p95": float(np.percentile(ms, 95)),
            "n": len(ms)}  # fmt: skip


class _Quiet:
    """Point file descriptor 2 at /dev/null (Compass's progress bars) for a while."""

    def __enter__(self):
        sys.stderr.flush()
        self._saved = os.dup(2)
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 2)
        os.close(null)
        return self

    def __exit__(self, *exc):
        os.dup2(self._saved, 2)
        os.close(self._saved)


def versus_compass(n_pairs: int, rounds: int, vehicle: str) -> dict:
    """Compass in-process against HTTP k = 1 and k = 3 on the same Andorra pairs."""
    from app.graph import load_region
    from app.graph.regions import default_cache_dir
    from benchmarks.compass_andorra import compass_app, energy_query

    region = load_region("andorra")
    pairs = [(o, d) for o, d, _ in pairs_in_band(region, np.random.default_rng(SEED), n_pairs)]
    t = time.perf_counter()
    with _Quiet():
        app = compass_app("andorra", parallelism=1)
    compass_load_s = time.perf_counter() - t
    server = Server(default_cache_dir(), region="andorra", timeout_s=900)
    out: dict = {"pairs": len(pairs), "rounds": rounds, "vehicle": vehicle,
                 "compass_load_s": compass_load_s, "ready_s": server.ready_s}  # fmt: skip
    try:
        with httpx.Client(base_url=server.url, timeout=120.0) as client:
            qs = [energy_query(o, d) for o, d in pairs]
            bodies = {k: [_body(o, d, k, vehicle) for o, d in pairs] for k in (1, 3)}
            times: dict[str, list[list[float]]] = {"compass": [], "k1": [], "k3": []}
            inner_s: list[float] = []  # Compass's own runtime.total (search + output)
            failed = dict.fromkeys(times, 0)
            dist_m: dict[str, list[float]] = {"compass": [], "k1": []}
            for r in range(rounds + 1):  # round 0: warm-up, not timed
                row = {key: [] for key in times}
                for i, q in enumerate(qs):
                    with _Quiet():
                        t = time.perf_counter()
                        res = app.run(q)
                        dt = time.perf_counter() - t
                    ok = "error" not in res
                    row["compass"].append(dt if ok else np.nan)
                    if r and ok:
                        inner_s.append(res["info"]["runtime"]["total"])
                    if r == 0 and ok:
                        summary = res["route"]["traversal_summary"]
                        dist_m["compass"].append(summary["trip_distance"]["value"] * 1609.344)
                    for k in (1, 3):
                        t = time.perf_counter()
                        resp = client.post("/route", json=bodies[k][i])
                        dt = time.perf_counter() - t
                        ok_k = resp.status_code == 200
                        row[f"k{k}"].append(dt if ok_k else np.nan)
                        if r == 0 and k == 1 and ok_k:
                            dist_m["k1"].append(resp.json()["routes"][0]["distance_m"])
                        if r == 0 and not ok_k:
                            failed[f"k{k}"] += 1
                    if r == 0 and not ok:
                        failed["compass"] += 1
                if r:
                    for key in times:
                        times[key].append(row[key])
        mem = _memory(server.pids()[0], str(default_cache_dir()))
    finally:
        server.stop()
    for key, per_round in times.items():
        out[key] = _stats_ms([x for row in per_round for x in row])
        out[key]["round_p50"] = [_stats_ms(row)["p50"] for row in per_round]
        out[key]["failed"] = failed[key]
    ref = np.array(times["compass"])  # rounds x pairs
    for key in ("k1", "k3"):  # per pair and round, ours over Compass's: robust to drift
        out[key]["pair_ratio"] = float(np.nanmedian(np.array(times[key]) / ref))
    out["compass_inner"] = _stats_ms(inner_s)
    out["loadavg"] = os.getloadavg()
    out["median_length_km"] = {key: float(np.median(v)) / 1e3 for key, v in dist_m.items()}
    out["server_mem"] = mem
    return out


def print_versus(res: dict) -> None:
    c = res["compass"]["p50"]
    print(f"\n-- Andorra, {res['pairs']} seeded pairs, {res['rounds']} timed rounds after one "
          f"warm-up round; our vehicle {res['vehicle']}, Compass 2017_CHEVROLET_Bolt")  # fmt: skip
    print(f"{'':34} {'p50 ms':>7} {'p95 ms':>7} {'p50 per round':>20} {'/ Compass p50':>14}"
          f" {'target':>8} {'failed':>6} {'median pair ratio':>18}")  # fmt: skip
    rows = (("Compass 0.19.5, in-process", "compass", "ref"),
            ("ours, HTTP POST /route, k=1", "k1", f"<= {TARGET_RATIO_COMPASS:.1f}"),
            ("ours, HTTP POST /route, k=3", "k3", f"<= {TARGET_RATIO_COMPASS:.1f}"))  # fmt: skip
    for label, key, target in rows:
        s = res[key]
        per = " ".join(f"{x:.1f}" for x in s["round_p50"])
        ratio = s["p50"] / c
        mark = "" if key == "compass" else (" ok" if ratio <= TARGET_RATIO_COMPASS else " MISS")
        pair = f"{s['pair_ratio']:.2f}" if "pair_ratio" in s else ""
        print(f"{label:34} {s['p50']:7.1f} {s['p95']:7.1f} {per:>20} {ratio:14.2f} "
              f"{target:>8}{mark:5} {s['failed']:3d} {pair:>18}")  # fmt: skip
    k = res["k1"]["p50"] / res["k3"]["p50"]
    mark = "ok" if k <= TARGET_K1_OVER_K3 else "MISS"
    print(f"k=1 p50 / k=3 p50: {k:.2f} (target <= {TARGET_K1_OVER_K3}) {mark}")
    ci = res["compass_inner"]
    print(f"Compass's own runtime.total (search + output plugin, inside Rust): p50 {ci['p50']:.1f}"
          f" ms, p95 {ci['p95']:.1f} ms; the rest of its p50 is JSON both ways and the Python"
          " API")  # fmt: skip
    lk = res["median_length_km"]
    m = res["server_mem"]
    print(f"median route length: Compass {lk['compass']:.2f} km, ours (eco, k=1) {lk['k1']:.2f} "
          f"km; server ready in {res['ready_s']:.1f} s, RSS {m['rss']:.0f} MiB, PSS "
          f"{m['pss']:.0f} MiB; Compass app loaded in {res['compass_load_s']:.1f} s")  # fmt: skip
    la = res["loadavg"]
    print(f"host load average at the end (1/5/15 min): {la[0]:.1f} / {la[1]:.1f} / {la[2]:.1f}"
          f" on {os.cpu_count()} cores")  # fmt: skip


# ------------------------------------------------------------------ big region
def _region_name(arg: str, dem: str | None, country: str) -> tuple[str, Path]:
    """(name to serve, cache dir): a name as is; an OSM file built first with
    ``ecoroute build`` into the default cache (its name: the file's stem)."""
    import re

    from app.graph.regions import default_cache_dir, default_data_dir

    cache = default_cache_dir()
    path = Path(arg)
    if not path.is_file():
        return arg, cache
    stem = path.name.split(".")[0].lower()
    name = re.sub(r"[^a-z0-9_-]", "-", stem)[:64]
    dem_file = Path(dem) if dem else default_data_dir() / "dem" / "N42E001.hgt.zip"
    cmd = [sys.executable, "-m", "app.cli", "build", name, "--osm", str(path.resolve()),
           "--dem", str(dem_file), "--country", country, "--cache-dir", str(cache)]  # fmt: skip
    t = time.perf_counter()
    subprocess.run(cmd, check=True)
    print(f"built (or found) region {name!r} from {path} in {time.perf_counter() - t:.1f} s")
    return name, cache


def big_region(arg: str, *, n_pairs: int, dem: str | None, country: str, vehicle: str,
               seconds: float, worker_counts: tuple[int, ...]) -> dict:  # fmt: skip
    from app.graph import load_region

    name, cache = _region_name(arg, dem, country)
    region = load_region(name, cache_dir=cache)
    pairs = pairs_in_band(region, np.random.default_rng(SEED), n_pairs, band_m=TRIP_BAND_M)
    out: dict = {"region": name, "edges": region.n_road_edges, "pairs": len(pairs),
                 "crow_km": float(np.median([c for *_, c in pairs])) / 1e3}  # fmt: skip
    del region
    bodies = [_body(o, d, 3, vehicle) for o, d, _ in pairs]
    server = Server(cache, region=name, timeout_s=900)
    out["ready_s"] = server.ready_s
    try:
        with httpx.Client(base_url=server.url, timeout=120.0) as client:
            for b in bodies:  # warm-up round
                client.post("/route", json=b)
            lat, failed, length_m = [], 0, []
            for b in bodies:
                t = time.perf_counter()
                resp = client.post("/route", json=b)
                dt = time.perf_counter() - t
                if resp.status_code == 200:
                    lat.append(dt)
                    length_m.append(resp.json()["routes"][0]["distance_m"])
                else:
                    failed += 1
        route_km = float(np.median(length_m)) / 1e3 if length_m else np.nan
        out["k3"] = {**_stats_ms(lat), "failed": failed, "route_km": route_km}
    finally:
        server.stop()
    out["workers"] = {}
    for n in worker_counts:
        server = Server(cache, region=name, workers=n, timeout_s=900)
        try:
            # Every worker warms its default weight set in the background after it starts
            # accepting (app/main.py), so /ready can come from the first one alone: wait
            # until each maps the cache and idles, then load until all answers are 200s.
            _wait_idle(server.pids(), str(cache))
            for _ in range(30):
                w = asyncio.run(_closed_loop(server.url, bodies, 8, seconds=2.0))
                if set(w["statuses"]) == {200} and w["p95"] < 5_000:
                    break
            pids = server.pids()
            cpu0 = _cpu_s(pids)
            r = asyncio.run(_closed_loop(server.url, bodies, 8, seconds=seconds))
            r["cpu_ms_per_answer"] = 1e3 * (_cpu_s(pids) - cpu0) / max(r["statuses"].get(200, 0), 1)
            mems = [_memory(p, str(cache)) for p in pids]
        finally:
            server.stop()
        out["workers"][n] = {**r, "mem": mems}
    return out


def print_big(res: dict) -> None:
    print(f"\n-- region {res['region']} ({res['edges']} road edges), {res['pairs']} pairs "
          f"{TRIP_BAND_M[0] / 1e3:.0f}-{TRIP_BAND_M[1] / 1e3:.0f} km apart (median crow-fly "
          f"{res['crow_km']:.1f} km), server ready in {res['ready_s']:.1f} s")  # fmt: skip
    s = res["k3"]
    ok50 = "ok" if s["p50"] <= TARGET_P50_MS else "MISS"
    ok95 = "ok" if s["p95"] <= TARGET_P95_MS else "MISS"
    print(f"HTTP POST /route k=3, 1 worker, warm: p50 {s['p50']:.1f} ms (target <= "
          f"{TARGET_P50_MS:.0f}) {ok50}, p95 {s['p95']:.1f} ms (target <= {TARGET_P95_MS:.0f}) "
          f"{ok95}; median eco route {s['route_km']:.1f} km; failed {s['failed']}")  # fmt: skip
    print(f"{'workers':>7} {'ok/s':>7} {'p50 ms':>7} {'p95 ms':>7} {'CPU ms/answer':>13}  per "
          f"worker RSS / PSS / mapped cache MiB   statuses")  # fmt: skip
    for n, r in res["workers"].items():
        per = ", ".join(f"{m['rss']:.0f} / {m['pss']:.0f} / {m['mapped_cache']:.0f}"
                        for m in r["mem"])  # fmt: skip
        print(f"{n:7d} {r['ok_per_s']:7.1f} {r['p50']:7.1f} {r['p95']:7.1f} "
              f"{r['cpu_ms_per_answer']:13.1f}  {per}   {r['statuses']}")  # fmt: skip
    w = res["workers"]
    if 1 in w and 2 in w:
        scale = w[2]["ok_per_s"] / w[1]["ok_per_s"]
        mark = "ok" if scale >= TARGET_WORKER_SCALING else "MISS"
        print(f"2 workers / 1 worker answers per second: {scale:.2f} (target >= "
              f"{TARGET_WORKER_SCALING}) {mark}")  # fmt: skip
    la = os.getloadavg()
    print(f"host load average at the end (1/5/15 min): {la[0]:.1f} / {la[1]:.1f} / {la[2]:.1f}"
          f" on {os.cpu_count()} cores")  # fmt: skip


def _opt(argv: list[str], name: str, default: str | None = None) -> str | None:
    for i, a in enumerate(argv):
        if a == name and i + 1 < len(argv):
            return argv[i + 1]
        if a.startswith(name + "="):
            return a.split("=", 1)[1]
    return default


def main(argv: list[str] | None = None) -> None:
    import logging

    argv = sys.argv[1:] if argv is None else argv
    logging.getLogger("httpx").setLevel(logging.WARNING)  # one INFO line per request otherwise
    n_pairs = int(_opt(argv, "--pairs", "200"))
    region = _opt(argv, "--region")
    # Against Compass: the vehicle its Bolt model stands for; a big region: the server's
    # default vehicle, whose weights it builds before /ready.
    vehicle = _opt(argv, "--vehicle", "bolt-2017" if region is None else "leaf-2013")
    if region is None:
        from benchmarks.compass_andorra import import_compass

        try:
            import_compass()
        except ImportError as exc:  # `python -m benchmarks` runs every benchmark: go on
            print(f"skipped: {exc}")
            return
        print_versus(versus_compass(n_pairs, int(_opt(argv, "--rounds", "3")), vehicle))
        return
    workers = tuple(int(w) for w in _opt(argv, "--workers", "1,2").split(","))
    print_big(big_region(region, n_pairs=n_pairs, dem=_opt(argv, "--dem"),
                         country=_opt(argv, "--country", "AD"), vehicle=vehicle,
                         seconds=float(_opt(argv, "--seconds", "15")),
                         worker_counts=workers))  # fmt: skip


if __name__ == "__main__":
    main()
