"""Synthesis throughput: route plans of 10–500 segments into 10 Hz profiles.

Prints, per plan size, the median time to plan the plateaus and to sample the
profile, over seeded random plans with real-world-like limits (30–130 km/h),
lengths (10–800 m) and a stop every ~8 segments.
"""

from __future__ import annotations

import time

import numpy as np

from app.synthesis import DriverModel, Segment, plan_plateaus, synthesize_route


def _plan(rng: np.random.Generator, n: int) -> list[Segment]:
    limits = rng.choice([30.0, 50.0, 70.0, 90.0, 110.0, 130.0], size=n)
    lengths = rng.uniform(10.0, 800.0, size=n)
    stops = rng.random(n) < 0.12
    return [
        Segment.kph(float(length), float(kph), stop_at_end=bool(s), dwell_s=25.0 if s else 0.0)
        for length, kph, s in zip(lengths, limits, stops, strict=True)
    ]


def main() -> None:
    rng = np.random.default_rng(7)
    driver = DriverModel(2.5)
    print(f"{'segments':>8} {'plan ms':>9} {'synthesize ms':>14} {'samples':>9} {'µs/segment':>11}")
    for n in (10, 50, 100, 500):
        plans = [_plan(rng, n) for _ in range(20)]
        t_plan, t_full, samples = [], [], []
        for segs in plans:
            t0 = time.perf_counter()
            plan_plateaus(segs, driver)
            t1 = time.perf_counter()
            prof = synthesize_route(segs, driver, dt_s=0.1)
            t2 = time.perf_counter()
            t_plan.append(t1 - t0)
            t_full.append(t2 - t1)
            samples.append(prof.n_samples)
        med_full = float(np.median(t_full))
        print(
            f"{n:>8} {np.median(t_plan) * 1e3:>9.2f} {med_full * 1e3:>14.2f} "
            f"{int(np.median(samples)):>9} {med_full / n * 1e6:>11.1f}"
        )


if __name__ == "__main__":
    main()
