"""Does FASTSim 3's Zoe follow the profiles we synthesize for zoe-2022? (issue 21, item 3)

``python -m benchmarks zoe_follow [--pairs=N] [--seed=S]``

Seeded pairs on Andorra and Monaco (``bench_validation.mid_edge_pairs``: points a quarter
to three quarters along two random edges), routed for ``zoe-2022`` at max_accel 2.0 m/s²
with every signal red (the setting the issue measured) and at the default 2.5 m/s² with
signals expected (both signal cases' profiles). Every returned route's profile is driven
on FASTSim's Zoe (``benchmarks/fastsim_drive.py``: grade by distance, 1 s steps, from 50 %
SoC, in its own process). A run FASTSim refuses because the braking asks more than its
motor regenerates is *braking-limited* (FASTSim has no friction brakes there; our model
sends the rest to them); of the others, the share FASTSim follows at every step is the
figure (target ≥ 99 %). For each miss: its speed and our wheel power on the 1 s trace
there, against the 92 kW FASTSim's motor and transmission deliver (100 kW × 0.92).
"""

from __future__ import annotations

import itertools
import sys

import numpy as np

from app.energy import evaluate, load_vehicle
from app.graph import load_region
from app.profile import SpeedProfile
from app.routing.router import RegionRouter, RouteOptions
from benchmarks.bench_validation import mid_edge_pairs
from benchmarks.fastsim_drive import Worker, resample

SETTINGS = {
    "2.0 m/s², red": RouteOptions(max_accel_mps2=2.0, signals="red", k=3),
    "2.5 m/s², expected": RouteOptions(max_accel_mps2=2.5, signals="expected", k=3),
}
BRAKING = "exceeds current max charge power"


def _opt(argv: list[str], name: str, default: str) -> str:
    for a in argv:
        if a.startswith(name + "="):
            return a.split("=", 1)[1]
    return default


def measure(n_pairs: int, seed: int) -> list[dict]:
    zoe = load_vehicle("zoe-2022")
    rows = []
    with Worker() as fs:
        for name in ("andorra", "monaco"):
            rr = RegionRouter(load_region(name))
            for label, options in SETTINGS.items():
                pairs = itertools.islice(mid_edge_pairs(rr, np.random.default_rng(seed)), n_pairs)
                row = {"region": name, "setting": label, "profiles": 0, "braking": 0,
                       "followed": 0, "misses": []}  # fmt: skip
                for o, d in pairs:
                    try:
                        routes, _ = rr.route(rr.snap(*o), rr.snap(*d), zoe, options)
                    except LookupError:
                        continue
                    for ev in routes:
                        for _, prof in ev.cases:
                            row["profiles"] += 1
                            trace = resample(prof)
                            run = fs.drive(trace)
                            if run.error and BRAKING in run.error:
                                row["braking"] += 1
                            elif run.followed:
                                row["followed"] += 1
                            else:
                                row["misses"].append(_miss(trace, run, zoe))
                rows.append(row)
    return rows


def _miss(trace, run, vehicle) -> tuple[float, float]:
    """Speed (km/h) and our wheel power on the 1 s trace (kW) at FASTSim's first miss."""
    if run.error or not np.isfinite(run.first_miss_s):
        return float("nan"), float("nan")
    i = int(np.searchsorted(trace.t_s, run.first_miss_s))
    prof = SpeedProfile.from_speed_trace(trace.t_s, trace.v_mps, grade=trace.grade)
    wheel_w = evaluate(prof, vehicle).trace.wheel_w
    return float(trace.v_mps[i]) * 3.6, float(wheel_w[max(i - 1, 0)]) / 1000


def print_results(rows: list[dict]) -> None:
    print("\n| region | setting | profiles | braking-limited | followed (of the others) | misses "
          "(km/h, our wheel kW on the 1 s trace) |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    for r in rows:
        other = r["profiles"] - r["braking"]
        share = 100 * r["followed"] / other if other else float("nan")
        shown = ", ".join(f"{v:.0f}/{p:.1f}" for v, p in r["misses"][:6]) or "–"
        print(f"| {r['region']} | {r['setting']} | {r['profiles']} | {r['braking']} | "
              f"{r['followed']} ({share:.1f} %) | {len(r['misses'])}: {shown} |")  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    print_results(measure(int(_opt(argv, "--pairs", "100")), int(_opt(argv, "--seed", "2081"))))


if __name__ == "__main__":
    main()
