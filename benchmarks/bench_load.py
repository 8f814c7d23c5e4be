"""The HTTP service under load, on loopback against a real ``ecoroute serve`` (Andorra).

``python -m benchmarks load`` prints four tables (``--quick``: shorter runs; ``python -m
benchmarks.bench_load clients workers``: those only):

1. single flight: one first request for a new weight setting, then 16 concurrent first
   requests for another (target: the 16 take at most ~3x the one);
2. closed-loop load at 1/8/32/128 concurrent clients (``POST /route`` between random
   node pairs, a bounded time each): throughput, p50/p95/p99, errors by status (0 below
   saturation, clean 503s with Retry-After above), server memory;
3. 1 and 2 worker processes at 8 clients: throughput, and each worker's memory (RSS,
   PSS, and the mapped cache files' pages, shared between workers);
4. memory over 20 000 requests (RSS sampled every 2 000).

The clients run in this process (asyncio + httpx) and share the 2 cores with the server:
the figures are the service's on this machine with its load generator beside it.
"""

from __future__ import annotations

import asyncio
import os
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import httpx
import numpy as np

REGION = "andorra"


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """``ecoroute serve`` in a subprocess on a free loopback port, with its log in a file,
    waited for by ``/ready`` (``ready_s``: how long that took)."""

    def __init__(self, cache: str, *, workers: int = 1, env: dict | None = None,
                 region: str = REGION, timeout_s: float = 300) -> None:  # fmt: skip
        self.port = _free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.log = tempfile.NamedTemporaryFile(prefix="bench-serve-", suffix=".log", delete=False)
        full = {**os.environ, "ECOROUTE_CACHE_DIR": str(cache), "ECOROUTE_ACCESS_LOG": "false",
                **(env or {})}  # fmt: skip
        cmd = [sys.executable, "-m", "app.cli", "serve", "--port", str(self.port),
               "--region", region, "--workers", str(workers), "--log-level", "warning"]  # fmt: skip
        t0 = time.perf_counter()
        self.proc = subprocess.Popen(cmd, stdout=self.log, stderr=subprocess.STDOUT, env=full)
        try:
            while time.perf_counter() - t0 < timeout_s:
                try:
                    if httpx.get(self.url + "/ready", timeout=2).status_code == 200:
                        break
                except httpx.TransportError:
                    pass
                if self.proc.poll() is not None:
                    raise RuntimeError(Path(self.log.name).read_text()[-3000:])
                time.sleep(0.3)
            else:
                raise RuntimeError(f"server not ready in {timeout_s:.0f} s")
        except BaseException:
            self.stop()
            raise
        self.ready_s = time.perf_counter() - t0

    def pids(self) -> list[int]:
        """The processes serving: the workers (or the only process)."""
        out = subprocess.run(["pgrep", "-P", str(self.proc.pid)], capture_output=True,
                             text=True).stdout.split()  # fmt: skip
        kids = [int(p) for p in out
                if "resource_tracker" not in Path(f"/proc/{p}/cmdline").read_text()]  # fmt: skip
        return kids or [self.proc.pid]

    def stop(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        Path(self.log.name).unlink(missing_ok=True)


def _memory(pid: int, cache: str) -> dict[str, float]:
    """RSS and PSS (MiB) of a process, and the RSS of its mapped cache files."""
    rollup = {}
    for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines()[1:]:
        key, value = line.split(":", 1)
        rollup[key] = int(value.split()[0]) / 1024
    mapped = 0.0
    current = None
    for line in Path(f"/proc/{pid}/smaps").read_text().splitlines():
        parts = line.split()
        if len(parts) >= 6 and "-" in parts[0]:
            current = parts[5] if parts[5].startswith(cache) else None
        elif current and line.startswith("Rss:"):
            mapped += int(parts[1]) / 1024
    return {"rss": rollup["Rss"], "pss": rollup["Pss"], "mapped_cache": mapped}


def _points(n: int, seed: int = 7) -> list[dict]:
    from app.graph import load_region

    r = load_region(REGION)
    rng = np.random.default_rng(seed)
    a, b = rng.integers(r.n_nodes, size=(2, n))
    return [{"origin": {"lat": float(r.node_lat[i]), "lon": float(r.node_lon[i])},
             "destination": {"lat": float(r.node_lat[j]), "lon": float(r.node_lon[j])}}
            for i, j in zip(a, b, strict=True) if i != j]  # fmt: skip


async def _closed_loop(url: str, bodies: list[dict], clients: int, *, seconds: float = 0,
                       total: int = 0, on_progress=None) -> dict:  # fmt: skip
    """``clients`` loops each sending its next request when the last is answered."""
    latencies: list[float] = []
    statuses: Counter = Counter()
    retry_after_ok = True
    sent = 0
    next_report = 2000
    stop_at = time.monotonic() + seconds if seconds else float("inf")
    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(base_url=url, timeout=60, limits=limits) as client:

        async def loop(k: int) -> None:
            nonlocal sent, retry_after_ok, next_report
            i = k
            while time.monotonic() < stop_at and (not total or sent < total):
                sent += 1
                t0 = time.perf_counter()
                try:
                    resp = await client.post("/route", json=bodies[i % len(bodies)])
                    statuses[resp.status_code] += 1
                    if resp.status_code == 503:
                        retry_after_ok &= "retry-after" in resp.headers
                    else:
                        latencies.append(time.perf_counter() - t0)
                except httpx.TransportError as exc:
                    statuses[type(exc).__name__] += 1
                i += clients
                if on_progress and sent >= next_report:
                    next_report += 2000
                    on_progress(sent)

        t0 = time.perf_counter()
        await asyncio.gather(*(loop(k) for k in range(clients)))
        elapsed = time.perf_counter() - t0
    lat = np.array(latencies) * 1e3 if latencies else np.array([np.nan])
    ok = statuses.get(200, 0)
    return {"answers": sum(statuses.values()), "ok_per_s": ok / elapsed, "elapsed": elapsed,
            "p50": np.percentile(lat, 50), "p95": np.percentile(lat, 95),
            "p99": np.percentile(lat, 99), "statuses": dict(statuses),
            "retry_after_ok": retry_after_ok}  # fmt: skip


def single_flight(cache: str) -> None:
    print("\n-- single flight: first requests for a new weight setting (max_accel, p_red)")
    server = Server(cache)
    try:
        body = _points(4)[0]
        t0 = time.perf_counter()
        assert httpx.post(server.url + "/route", json={**body, "max_accel": 1.7, "p_red": 0.3},
                          timeout=120).status_code == 200  # fmt: skip
        one = time.perf_counter() - t0

        async def burst() -> list[float]:
            async with httpx.AsyncClient(base_url=server.url, timeout=120) as client:

                async def req() -> float:
                    t = time.perf_counter()
                    r = await client.post("/route", json={**body, "max_accel": 1.2, "p_red": 0.8})
                    assert r.status_code == 200, r.text
                    return time.perf_counter() - t

                return await asyncio.gather(*(req() for _ in range(16)))

        times = asyncio.run(burst())
        print(f"{'one request s':>14} {'16 at once: max s':>18} {'median s':>9} {'ratio':>6}")
        print(f"{one:14.2f} {max(times):18.2f} {np.median(times):9.2f} {max(times) / one:6.2f}")
    finally:
        server.stop()


def load(cache: str, quick: bool) -> None:
    seconds = 5 if quick else 15
    print(f"\n-- closed-loop load, POST /route at random {REGION} pairs, {seconds} s per row,"
          " 1 worker (max_concurrency 8, max_queue 64)")  # fmt: skip
    bodies = _points(400)
    server = Server(cache)
    try:
        print(f"{'clients':>7} {'answers':>8} {'ok/s':>6} {'p50 ms':>7} {'p95 ms':>7} "
              f"{'p99 ms':>7} {'RSS MiB':>8}  statuses")  # fmt: skip
        for clients in (1, 8, 32, 128):
            r = asyncio.run(_closed_loop(server.url, bodies, clients, seconds=seconds))
            mem = _memory(server.pids()[0], cache)
            note = "" if r["retry_after_ok"] else "  (a 503 without Retry-After!)"
            print(f"{clients:7d} {r['answers']:8d} {r['ok_per_s']:6.1f} {r['p50']:7.1f} "
                  f"{r['p95']:7.1f} {r['p99']:7.1f} {mem['rss']:8.1f}  "
                  f"{r['statuses']}{note}")  # fmt: skip
    finally:
        server.stop()


def workers(cache: str, quick: bool) -> None:
    seconds = 5 if quick else 15
    print(f"\n-- worker processes, 8 clients, {seconds} s each")
    bodies = _points(400)
    print(f"{'workers':>7} {'ok/s':>6} {'p50 ms':>7} {'p95 ms':>7}  per worker: RSS / PSS / "
          "mapped cache MiB")  # fmt: skip
    for n in (1, 2):
        server = Server(cache, workers=n)
        try:
            r = asyncio.run(_closed_loop(server.url, bodies, 8, seconds=seconds))
            mems = [_memory(p, cache) for p in server.pids()]
            per = ", ".join(f"{m['rss']:.0f} / {m['pss']:.0f} / {m['mapped_cache']:.2f}"
                            for m in mems)  # fmt: skip
            print(f"{n:7d} {r['ok_per_s']:6.1f} {r['p50']:7.1f} {r['p95']:7.1f}  {per}"
                  f"  statuses {r['statuses']}")  # fmt: skip
        finally:
            server.stop()


def soak(cache: str, quick: bool) -> None:
    total = 4000 if quick else 20_000
    print(f"\n-- memory over {total} requests (8 clients), RSS MiB every 2000")
    bodies = _points(1000, seed=3)
    server = Server(cache)
    try:
        pid = server.pids()[0]
        samples = [(0, _memory(pid, cache)["rss"])]
        r = asyncio.run(_closed_loop(server.url, bodies, 8, total=total,
                                     on_progress=lambda n: samples.append(
                                         (n, _memory(pid, cache)["rss"]))))  # fmt: skip
        print("  ".join(f"{n}: {rss:.0f}" for n, rss in samples))
        print(f"statuses {r['statuses']}, {r['ok_per_s']:.1f} ok/s, p50 {r['p50']:.1f} ms, "
              f"p99 {r['p99']:.1f} ms")  # fmt: skip
    finally:
        server.stop()


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    quick = "--quick" in argv
    from app.graph import load_region

    with tempfile.TemporaryDirectory(prefix="ecoroute-bench-") as cache:
        load_region(REGION, cache_dir=cache)
        os.environ["ECOROUTE_CACHE_DIR"] = cache  # for _points
        parts = {"single_flight": single_flight, "clients": load, "workers": workers, "soak": soak}
        chosen = [a for a in argv if a in parts] or list(parts)
        for name in chosen:
            if name == "single_flight":
                single_flight(cache)
            else:
                parts[name](cache, quick)


if __name__ == "__main__":
    main()
