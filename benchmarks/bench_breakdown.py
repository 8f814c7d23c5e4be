"""Where each millisecond of a warm ``POST /route`` goes, from the socket back to the socket.

``python -m benchmarks breakdown [--quick] [--seed=N] [--pairs=N]`` starts a real
``ecoroute serve`` on Andorra (uvicorn, one worker, access log off), waits for ``/ready``,
warms it, then sends seeded Andorra pairs (:func:`benchmarks.bench_route.pairs_in_band`)
with k = 1 and k = 3 alternately (the same pair one after the other, so that the host's
drift falls on both), over one keep-alive connection that accepts gzip. It prints, and
writes to ``docs/latency_breakdown.md``:

1. per phase, the mean and p50 ms and the share of the mean wall time, for k = 1 and
   k = 3. The server's phases come from each answer's ``Server-Timing`` header
   (:mod:`app.timing`): reading and validating the request (``parse``), snapping, the
   weight-set lookup, the search, the re-synthesis of the candidates (the predictive
   energy included), the full-powertrain energy of the routes returned, the summary and
   route selection, assembling the answer, JSON encoding, gzip; ``app`` is all the
   application's time, and what no phase holds is the ASGI stack (middlewares, the
   worker-thread hops). The client's wall time (request written to answer read, raw
   bytes) minus ``app`` is uvicorn's HTTP handling, loopback and the client library;
2. the answer's size, plain and gzipped, and what gunzip and JSON parsing cost the client
   (not in the wall time);
3. zlib's levels on those answers: time and size (the server's level is 5).
"""

from __future__ import annotations

import gzip
import os
import subprocess
import sys
import tempfile
import time
import zlib
from pathlib import Path

import httpx
import numpy as np
import orjson

DOCS = Path(__file__).resolve().parents[1] / "docs"
REGION = "andorra"
ROUTE_PARTS = ("weights", "search", "synthesis", "energy", "summary")
HANDLER_PARTS = ("snap", "route", "answer", "json")
PHASES = ("parse", "snap", "weights", "search", "synthesis", "energy", "summary", "route_other",
          "handler_other", "answer", "json", "gzip")  # fmt: skip
LABELS = {
    "parse": "read + parse + validate the request",
    "snap": "snap origin and destination",
    "weights": "weight-set lookup (cached)",
    "search": "search (Dijkstra trees, deviations)",
    "synthesis": "re-synthesis of the candidates (+ predictive energy)",
    "energy": "full-powertrain energy of the routes returned",
    "summary": "summary and route selection",
    "route_other": "router, other (end costs, pool bookkeeping)",
    "handler_other": "handler, other (vehicle, options, checks)",
    "answer": "assemble the answer (ids, geometry)",
    "json": "JSON encoding (orjson)",
    "gzip": "gzip (level 5)",
    "asgi": "ASGI stack: middlewares, thread hops",
    "outside": "uvicorn HTTP + loopback + client",
}


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _serve() -> tuple[subprocess.Popen, str, Path]:
    port = _free_port()
    log = Path(tempfile.mkstemp(prefix="bench-breakdown-", suffix=".log")[1])
    env = {**os.environ, "ECOROUTE_ACCESS_LOG": "false"}
    cmd = [sys.executable, "-m", "app.cli", "serve", "--host", "127.0.0.1", "--port", str(port),
           "--region", REGION, "--log-level", "warning"]  # fmt: skip
    with log.open("wb") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=env)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            msg = f"ecoroute serve exited with {proc.returncode}:\n{log.read_text()[-3000:]}"
            raise RuntimeError(msg)
        try:
            if httpx.get(url + "/ready", timeout=2).status_code == 200:
                return proc, url, log
        except httpx.TransportError:
            pass
        time.sleep(0.2)
    proc.terminate()
    msg = f"{url}/ready not 200 within 600 s"
    raise RuntimeError(msg)


def _spans(header: str) -> dict[str, float]:
    out = {}
    for part in header.split(","):
        name, _, dur = part.strip().partition(";dur=")
        out[name] = float(dur)
    return out


def _one(client: httpx.Client, body: dict) -> dict | None:
    """One request: its phases (ms), wall time (ms), raw and plain bytes, client decode."""
    t0 = time.perf_counter()
    with client.stream("POST", "/route", json=body) as resp:
        raw = b"".join(resp.iter_raw())
        wall_ms = 1e3 * (time.perf_counter() - t0)
        if resp.status_code != 200:
            return None
        spans = _spans(resp.headers["server-timing"])
        encoded = resp.headers.get("content-encoding") == "gzip"
    t1 = time.perf_counter()
    plain = gzip.decompress(raw) if encoded else raw
    t2 = time.perf_counter()
    orjson.loads(plain)
    t3 = time.perf_counter()
    # The spans nest (app > parse, handler, gzip; handler > snap, route, answer, json;
    # route > weights, search, synthesis, energy, summary): what the parts leave of each.
    spans["route_other"] = spans["route"] - sum(spans.get(p, 0.0) for p in ROUTE_PARTS)
    spans["handler_other"] = spans["handler"] - sum(spans.get(p, 0.0) for p in HANDLER_PARTS)
    spans["asgi"] = spans["app"] - spans["parse"] - spans["handler"] - spans.get("gzip", 0.0)
    spans["outside"] = wall_ms - spans["app"]
    spans["wall"] = wall_ms
    return {"spans": spans, "raw": len(raw), "plain": plain, "gunzip_ms": 1e3 * (t2 - t1),
            "parse_ms": 1e3 * (t3 - t2)}  # fmt: skip


def run(*, n_pairs: int, seed: int) -> dict:
    from app.graph import load_region
    from benchmarks.bench_route import pairs_in_band

    region = load_region(REGION)  # builds the cache the server then loads
    pairs = [(o, d) for o, d, _ in pairs_in_band(region, np.random.default_rng(seed), n_pairs)]
    del region
    proc, url, log = _serve()
    try:
        headers = {"accept-encoding": "gzip"}
        with httpx.Client(base_url=url, timeout=60.0, headers=headers) as client:

            def body(o, d, k):
                return {"origin": {"lon": o[0], "lat": o[1]},
                        "destination": {"lon": d[0], "lat": d[1]}, "k": k,
                        "signals": "expected"}  # fmt: skip

            for o, d in pairs[:10]:  # warm: compiled kernels, caches, the connection
                for k in (1, 3):
                    _one(client, body(o, d, k))
            got: dict[int, list[dict]] = {1: [], 3: []}
            for o, d in pairs:
                for k in (1, 3):
                    r = _one(client, body(o, d, k))
                    if r is not None:
                        got[k].append(r)
    finally:
        proc.terminate()
        proc.wait(timeout=30)
        log.unlink(missing_ok=True)
    return {"seed": seed, "n_pairs": n_pairs, "got": got}


def _table(res: dict) -> list[str]:
    got = res["got"]
    rows = [*PHASES, "asgi", "outside"]
    stats = {}
    for k, rs in got.items():
        m = {r: np.array([x["spans"].get(r, 0.0) for x in rs]) for r in [*rows, "app", "wall"]}
        stats[k] = m
    lines = [
        f"Seed {res['seed']}, {len(got[1])} / {len(got[3])} answered pairs (k = 1 / k = 3) of "
        f"{res['n_pairs']}, signals expected, Accept-Encoding: gzip, one keep-alive client.",
        "",
        "| phase | k=1 mean ms | k=1 p50 ms | k=1 share | k=3 mean ms | k=3 p50 ms | k=3 share |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        cells = []
        for k in (1, 3):
            a, wall = stats[k][r], stats[k]["wall"]
            cells += [
                f"{a.mean():.2f}",
                f"{np.median(a):.2f}",
                f"{100 * a.mean() / wall.mean():.1f} %",
            ]
        lines.append(f"| {LABELS[r]} | " + " | ".join(cells) + " |")
    for r, label in (("app", "**server (app) total**"), ("wall", "**wall, socket to socket**")):
        cells = []
        for k in (1, 3):
            a = stats[k][r]
            cells += [f"{a.mean():.2f}", f"{np.median(a):.2f}",
                      f"p95 {np.percentile(a, 95):.2f}"]  # fmt: skip
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    w1, w3 = np.median(stats[1]["wall"]), np.median(stats[3]["wall"])
    lines += ["", f"k=1 p50 / k=3 p50 (wall): {w1:.2f} / {w3:.2f} ms = **{w1 / w3:.2f}** "
              "(target ≤ 0.5)."]  # fmt: skip
    # Sizes and the client's decoding.
    lines += ["", "| answer | k=1 p50 | k=3 p50 |", "|---|---|---|"]
    size = {k: (np.median([len(x["plain"]) for x in got[k]]), np.median([x["raw"] for x in got[k]]))
            for k in got}  # fmt: skip
    lines.append(f"| JSON bytes | {size[1][0]:.0f} | {size[3][0]:.0f} |")
    lines.append(f"| gzip bytes | {size[1][1]:.0f} | {size[3][1]:.0f} |")
    for key, label in (
        ("gunzip_ms", "client gunzip, ms"),
        ("parse_ms", "client JSON parse (orjson), ms"),
    ):
        lines.append(f"| {label} | {np.median([x[key] for x in got[1]]):.3f} | "
                     f"{np.median([x[key] for x in got[3]]):.3f} |")  # fmt: skip
    # zlib levels on the k = 3 answers.
    bodies = [x["plain"] for x in got[3]]
    lines += ["", "zlib levels on the k = 3 answers (this process, gzip framing):", "",
              "| level | mean ms | mean bytes | ratio |", "|---|---|---|---|"]  # fmt: skip
    plain_mean = np.mean([len(b) for b in bodies])
    for level in (1, 3, 5, 6, 9):
        t0 = time.perf_counter()
        sizes = []
        for b in bodies:
            c = zlib.compressobj(level, zlib.DEFLATED, 31)
            sizes.append(len(c.compress(b) + c.flush()))
        ms = 1e3 * (time.perf_counter() - t0) / len(bodies)
        lines.append(
            f"| {level} | {ms:.3f} | {np.mean(sizes):.0f} | {np.mean(sizes) / plain_mean:.3f} |"
        )
    return lines


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    quick = "--quick" in argv
    opts = dict(a.removeprefix("--").split("=", 1) for a in argv if "=" in a)
    seed = int(opts.get("seed", 2025))
    n = int(opts.get("pairs", 40 if quick else 200))
    res = run(n_pairs=n, seed=seed)
    lines = _table(res)
    print("\n".join(lines))
    if not quick:
        _write(lines)


def _write(lines: list[str]) -> None:
    path = DOCS / "latency_breakdown.md"
    head = (
        path.read_text().split("<!-- table -->")[0] if path.exists() else "# Latency breakdown\n\n"
    )
    path.write_text(head + "<!-- table -->\n" + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
