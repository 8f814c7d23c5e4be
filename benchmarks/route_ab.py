"""Warm ``/route`` latency of two checkouts, compared query by query on the same host seconds.

``python -m benchmarks.route_ab OTHER [--passes N]`` starts one warm router per checkout
(this one and ``OTHER``, each with its own ``.venv``), then runs each of the 200 seeded
Andorra pairs of :mod:`benchmarks.bench_route` (k = 3, signals expected, Leaf 2013) on both,
back to back, the order alternating, and prints per pass both p50s, their ratio and the
median of the per-query ratios. A shared host's speed drifts by ±20 % within minutes;
alternating whole runs of 200 queries leaves that drift in the ratio, alternating single
queries cancels it.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

# Runs in each checkout's own interpreter: reads pair indices, answers seconds per query.
_WORKER = """
import sys, time
import numpy as np
from benchmarks.bench_route import _pairs, VEHICLE
from app.graph import load_region
from app.energy import load_vehicle
from app.routing import router as P
region = load_region("andorra"); rr = P.RegionRouter(region); veh = load_vehicle(VEHICLE)
opt = P.RouteOptions(k=3, signals="expected"); rr.weights(veh, opt)
pairs = _pairs(region, np.random.default_rng(2024), 200)
for o, d in pairs[:20]:  # warm: caches, kernels
    try:
        rr.route(rr.snap(*o), rr.snap(*d), veh, opt)
    except P.RouteNotFoundError:
        pass
print("ready", flush=True)
for line in sys.stdin:
    o, d = pairs[int(line)]
    t = time.perf_counter()
    try:
        rr.route(rr.snap(*o), rr.snap(*d), veh, opt)
        ok = 1
    except P.RouteNotFoundError:
        ok = 0
    print(time.perf_counter() - t, ok, flush=True)
"""


def _worker(root: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(root)}
    p = subprocess.Popen(
        [str(root / ".venv" / "bin" / "python"), "-c", _WORKER],
        cwd=root, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    if p.stdout.readline().strip() != "ready":
        msg = f"the router of {root} did not start"
        raise RuntimeError(msg)
    return p


def _ask(p: subprocess.Popen, i: int) -> tuple[float, bool]:
    p.stdin.write(f"{i}\n")
    p.stdin.flush()
    seconds, ok = p.stdout.readline().split()
    return float(seconds), ok == "1"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("other", type=Path, help="the checkout to compare with (e.g. /work/main)")
    ap.add_argument("--passes", type=int, default=3)
    args = ap.parse_args(argv)
    here = Path(__file__).resolve().parents[1]
    other, this = _worker(args.other.resolve()), _worker(here)
    for k in range(args.passes):
        t_other, t_this = [], []
        for i in range(200):
            if (i + k) % 2:
                (a, ok_a), (b, ok_b) = _ask(other, i), _ask(this, i)
            else:
                (b, ok_b), (a, ok_a) = _ask(this, i), _ask(other, i)
            if ok_a and ok_b:
                t_other.append(a)
                t_this.append(b)
        a, b = np.array(t_other), np.array(t_this)
        print(
            f"pass {k + 1}: {args.other} p50 {1e3 * np.median(a):.1f} ms, this checkout "
            f"{1e3 * np.median(b):.1f} ms; ratio of p50 {np.median(b) / np.median(a):.3f}, "
            f"median per-query ratio {np.median(b / a):.3f} (n {a.size})",
            flush=True,
        )
    for p in (other, this):
        p.stdin.close()
        p.wait()


if __name__ == "__main__":
    main(sys.argv[1:])
