"""Issue 19's batch throughput, against RouteE Compass's batch rate in the same run.

``python -m benchmarks batch [--pairs=N] [--rounds=R] [--vehicle=NAME]`` (Andorra):

- RouteE Compass 0.19.5 in-process, ``CompassApp.run`` on the list of N energy-optimal
  queries, ``parallelism=2`` (its own threads), on the Compass dataset of the same road
  network (``benchmarks/compass_andorra.py``);
- ``run_batch`` (what ``ecoroute batch`` runs) on a real Dask ``LocalCluster`` of 1 and of
  2 worker processes (one thread each), k = 1 and k = 3, the same N pairs in a CSV file,
  results written to Parquet: pairs per second from reading the pairs to the renamed
  results file (the cluster's start and the workers' first load are not counted: they are
  once per run of any length, and are printed apart);
- for scale, the same pairs routed in this process by ``plan_route`` in a loop (no Dask,
  one core), k = 1.

Pairs: N seeded graph nodes moved 5-20 m off the network, >= 300 m apart
(``bench_route.pairs_in_band``). Warm-up: every cluster first routes 40 other pairs at
k = 1 and k = 3 (its workers' compiled kernels and the vehicle's weight set), Compass
runs the list once untimed. Then R rounds, each timing Compass and each of ours in turn,
so that the host's drift falls on all alike; the table gives each one's median over the
rounds and its ratio to Compass's median. Targets: k = 1 with 2 workers >= Compass's
rate; k = 3 with 2 workers >= half of it. Compass's vehicle is its bundled 2017 Chevrolet
Bolt model; ours is ``bolt-2017``. The numbers go to docs/batch.md by hand, with the
machine's load; this module only prints.

``--region=NAME`` (for example ``big_region``, docs/big_region.md) measures ``run_batch``
alone on a region with no Compass dataset: N pairs 10-60 km apart as the crow flies (the
latency benchmark's band), 1 and 2 workers, k = 1 and k = 3, the server's default
vehicle leaf-2013 unless ``--vehicle`` says otherwise.
"""

from __future__ import annotations

import csv
import logging
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.bench_latency import _opt, _Quiet
from benchmarks.bench_route import pairs_in_band

SEED = 2024
WARM_PAIRS = 40
TARGET_K1 = 1.0
TARGET_K3 = 0.5


def _write_pairs(path: Path, pairs: list) -> None:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["id", "origin_lat", "origin_lon", "destination_lat", "destination_lon"])
        for i, (o, d, _) in enumerate(pairs):
            w.writerow([i, o[1], o[0], d[1], d[0]])


def _rss_mib() -> float:
    with open("/proc/self/status") as fh:
        return next(int(ln.split()[1]) for ln in fh if ln.startswith("VmRSS:")) / 1024


class _Cluster:
    """A LocalCluster of ``n`` workers, warmed on other pairs."""

    def __init__(self, n: int, job, warm_csv: Path, tmp: Path) -> None:
        from distributed import Client, LocalCluster

        from app.batch import run_batch
        from app.batch.route import Job, warm

        t = time.perf_counter()
        self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                    dashboard_address=None, silence_logs=logging.ERROR)  # fmt: skip
        self.client = Client(self.cluster)
        self.start_s = time.perf_counter() - t
        t = time.perf_counter()
        self.client.run(warm, job)
        self.load_s = time.perf_counter() - t
        t = time.perf_counter()
        for k in (1, 3):
            kjob = Job(job.region, defaults={**job.defaults, "k": k})
            run_batch(warm_csv, tmp / f"warm-{n}-{k}.parquet", kjob, self.client, progress=False)
        self.warm_s = time.perf_counter() - t
        self.n = n

    def rate(self, pairs_csv: Path, job, k: int, out: Path) -> tuple[float, int]:
        from app.batch import run_batch
        from app.batch.route import Job

        out.unlink(missing_ok=True)
        kjob = Job(job.region, defaults={**job.defaults, "k": k})
        t = time.perf_counter()
        stats = run_batch(pairs_csv, out, kjob, self.client, progress=False)
        dt = time.perf_counter() - t
        return stats.total / dt, stats.errors

    def rss_mib(self) -> list[float]:
        return sorted(self.client.run(_rss_mib).values())

    def close(self) -> None:
        self.client.close()
        self.cluster.close()


def _in_process_rate(region, pairs: list, vehicle: str) -> float:
    """k = 1 through plan_route in a loop, this process, warmed on the first 20 pairs."""
    from app.api.routes import RouteRequest, plan_route
    from app.routing.router import RegionRouter

    rr = RegionRouter(region)
    regions = {region.name: region}
    bodies = [RouteRequest(origin={"lat": o[1], "lon": o[0]},
                           destination={"lat": d[1], "lon": d[0]}, k=1, vehicle=vehicle,
                           region=region.name) for o, d, _ in pairs]  # fmt: skip
    for b in bodies[:20]:
        plan_route(b, regions, lambda _r: rr)
    t = time.perf_counter()
    for b in bodies:
        try:
            plan_route(b, regions, lambda _r: rr)
        except ValueError:
            pass
    return len(bodies) / (time.perf_counter() - t)


def measure(n_pairs: int, rounds: int, vehicle: str, worker_counts=(1, 2)) -> dict:
    from app.batch.route import Job
    from app.graph import load_region
    from benchmarks.compass_andorra import compass_app, energy_query

    region = load_region("andorra")
    rng = np.random.default_rng(SEED)
    pairs = pairs_in_band(region, rng, n_pairs)
    warm_pairs = pairs_in_band(region, rng, WARM_PAIRS)
    out: dict = {"pairs": n_pairs, "rounds": rounds, "vehicle": vehicle}
    t = time.perf_counter()
    with _Quiet():
        app = compass_app("andorra", parallelism=2)
    out["compass_load_s"] = time.perf_counter() - t
    queries = [energy_query(o, d) for o, d, _ in pairs]
    with _Quiet():
        res = app.run(queries)  # warm-up
    out["compass_failed"] = sum("error" in r for r in res)
    job = Job("andorra", defaults={"vehicle": vehicle})
    rates: dict[str, list[float]] = {"compass": []}
    with tempfile.TemporaryDirectory(prefix="bench-batch-") as tmp_name:
        tmp = Path(tmp_name)
        pairs_csv, warm_csv = tmp / "pairs.csv", tmp / "warm.csv"
        _write_pairs(pairs_csv, pairs)
        _write_pairs(warm_csv, warm_pairs)
        clusters = {}
        try:
            for n in worker_counts:  # started one after the other, measured in turn below
                clusters[n] = _Cluster(n, job, warm_csv, tmp)
                out[f"cluster{n}"] = {"start_s": clusters[n].start_s,
                                      "load_s": clusters[n].load_s,
                                      "warm_s": clusters[n].warm_s}  # fmt: skip
            for _ in range(rounds):
                with _Quiet():
                    t = time.perf_counter()
                    app.run(queries)
                    rates["compass"].append(len(queries) / (time.perf_counter() - t))
                for n, c in clusters.items():
                    for k in (1, 3):
                        rate, errors = c.rate(pairs_csv, job, k, tmp / f"out-{n}-{k}.parquet")
                        rates.setdefault(f"w{n}k{k}", []).append(rate)
                        out[f"w{n}k{k}_errors"] = errors
            for n, c in clusters.items():
                out[f"cluster{n}"]["rss_mib"] = c.rss_mib()
        finally:
            for c in clusters.values():
                c.close()
    out["in_process_k1"] = _in_process_rate(region, pairs, vehicle)
    out["rates"] = rates
    out["loadavg"] = os.getloadavg()
    return out


def measure_region(name: str, n_pairs: int, rounds: int, vehicle: str,
                   worker_counts=(1, 2)) -> dict:  # fmt: skip
    """``run_batch``'s rates on region ``name`` (no Compass reference): see the module doc."""
    from app.batch.route import Job
    from app.graph import load_region
    from benchmarks.bench_latency import TRIP_BAND_M

    region = load_region(name, verify=False)
    rng = np.random.default_rng(SEED)
    pairs = pairs_in_band(region, rng, n_pairs, band_m=TRIP_BAND_M)
    warm_pairs = pairs_in_band(region, rng, WARM_PAIRS, band_m=TRIP_BAND_M)
    out: dict = {"region": name, "edges": region.n_road_edges, "pairs": n_pairs,
                 "rounds": rounds, "vehicle": vehicle,
                 "crow_km": float(np.median([c for *_, c in pairs])) / 1e3}  # fmt: skip
    del region
    job = Job(name, defaults={"vehicle": vehicle})
    rates: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory(prefix="bench-batch-") as tmp_name:
        tmp = Path(tmp_name)
        pairs_csv, warm_csv = tmp / "pairs.csv", tmp / "warm.csv"
        _write_pairs(pairs_csv, pairs)
        _write_pairs(warm_csv, warm_pairs)
        for n in worker_counts:  # one cluster at a time: each worker holds the whole region
            c = _Cluster(n, job, warm_csv, tmp)
            try:
                out[f"cluster{n}"] = {"start_s": c.start_s, "load_s": c.load_s,
                                      "warm_s": c.warm_s}  # fmt: skip
                for _ in range(rounds):
                    for k in (1, 3):
                        rate, errors = c.rate(pairs_csv, job, k, tmp / f"out-{n}-{k}.parquet")
                        rates.setdefault(f"w{n}k{k}", []).append(rate)
                        out[f"w{n}k{k}_errors"] = errors
                out[f"cluster{n}"]["rss_mib"] = c.rss_mib()
            finally:
                c.close()
    out["rates"] = rates
    out["loadavg"] = os.getloadavg()
    return out


def print_region(res: dict) -> None:
    rates = res["rates"]
    print(f"{res['region']} ({res['edges']} road edges), {res['pairs']} pairs 10-60 km apart "
          f"(median crow-fly {res['crow_km']:.1f} km), {res['rounds']} round(s) after a "
          f"warm-up; vehicle {res['vehicle']}; host load average "
          f"{' '.join(f'{x:.1f}' for x in res['loadavg'])}")  # fmt: skip
    print(f"{'':42} {'pairs/s':>8} {'per round':>22}")
    for key in sorted(rates):
        n, k = int(key[1]), int(key[3])
        label = f"ecoroute batch, k={k}, {n} worker{'s' if n > 1 else ''}"
        per = " ".join(f"{r:.1f}" for r in rates[key])
        print(f"{label:42} {float(np.median(rates[key])):8.1f} {per:>22}")
    for n in (1, 2):
        a, b = rates.get(f"w1k{n * 2 - 1}"), rates.get(f"w2k{n * 2 - 1}")
        if a and b:
            print(f"k={n * 2 - 1}: 2 workers / 1 worker = {np.median(b) / np.median(a):.2f}")
    for key in sorted(k for k in res if k.startswith("cluster")):
        c = res[key]
        print(f"{key}: started in {c['start_s']:.1f} s, region loaded on the workers in "
              f"{c['load_s']:.1f} s, warm-up pairs (the weight set and hierarchy included) "
              f"{c['warm_s']:.1f} s, worker RSS {', '.join(f'{m:.0f}' for m in c['rss_mib'])} "
              "MiB")  # fmt: skip
    errors = {k: v for k, v in res.items() if k.endswith("_errors") and v}
    print(f"error rows: {errors or 0}")


def print_results(res: dict) -> None:
    rates = res["rates"]
    ref = float(np.median(rates["compass"]))
    print(f"Andorra, {res['pairs']} pairs, {res['rounds']} rounds after a warm-up; our vehicle "
          f"{res['vehicle']}, Compass 2017_CHEVROLET_Bolt; host load average "
          f"{' '.join(f'{x:.1f}' for x in res['loadavg'])}")  # fmt: skip
    print(f"{'':42} {'pairs/s':>8} {'per round':>22} {'/ Compass':>10}  target")
    rows = [("Compass 0.19.5, run(list), parallelism=2", "compass", None)]
    for key in sorted(k for k in rates if k != "compass"):
        n, k = int(key[1]), int(key[3])
        target = (TARGET_K1 if k == 1 else TARGET_K3) if n == 2 else None
        rows.append((f"ecoroute batch, k={k}, {n} worker{'s' if n > 1 else ''}", key, target))
    for label, key, target in rows:
        med = float(np.median(rates[key]))
        per = " ".join(f"{r:.0f}" for r in rates[key])
        mark = "" if target is None else (" ok" if med / ref >= target else " MISS")
        goal = f">= {target:g}{mark}" if target is not None else ""
        print(f"{label:42} {med:8.1f} {per:>22} {med / ref:10.2f}  {goal}")
    print(f"for scale: plan_route in a loop, this process, k=1: {res['in_process_k1']:.1f} pairs/s")
    for key in sorted(k for k in res if k.startswith("cluster")):
        c = res[key]
        print(f"{key}: started in {c['start_s']:.1f} s, region loaded on the workers in "
              f"{c['load_s']:.1f} s, warm-up {c['warm_s']:.1f} s, worker RSS "
              f"{', '.join(f'{m:.0f}' for m in c['rss_mib'])} MiB")  # fmt: skip
    errors = {k: v for k, v in res.items() if k.endswith("_errors") and v}
    print(f"Compass failed queries: {res['compass_failed']}; our error rows: {errors or 0}; "
          f"Compass loaded in {res['compass_load_s']:.1f} s")  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    import distributed  # noqa: F401  (sets its loggers' levels on import: quieter after)

    logging.getLogger("distributed").setLevel(logging.WARNING)
    from benchmarks.compass_andorra import import_compass

    try:
        import_compass()
    except ImportError as exc:  # `python -m benchmarks` runs every benchmark: go on
        print(f"skipped: {exc}")
        return
    region = _opt(argv, "--region")
    if region and region != "andorra":
        print_region(measure_region(region, int(_opt(argv, "--pairs", "100")),
                                    int(_opt(argv, "--rounds", "1")),
                                    _opt(argv, "--vehicle", "leaf-2013")))  # fmt: skip
        return
    print_results(measure(int(_opt(argv, "--pairs", "300")), int(_opt(argv, "--rounds", "2")),
                          _opt(argv, "--vehicle", "bolt-2017")))  # fmt: skip


if __name__ == "__main__":
    main()
