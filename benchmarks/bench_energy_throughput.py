"""Energy throughput: a 1-hour profile at 10 Hz (36 001 samples) through every model.

Target (issue 3): well under 10 ms for ``evaluate`` (tractive + full powertrain +
predictive + SOC); also the vectorized per-edge predictive cruise power.
"""

from __future__ import annotations

import time

import numpy as np

from app.energy import evaluate, load_vehicle, predictive_power_w
from app.profile import SpeedProfile


def _hour_profile() -> SpeedProfile:
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 3600.0 + 1e-9, 0.1)
    # smooth random speed trace, 0-35 m/s, with hills
    v = 15 + 10 * np.sin(t / 90.0) + 5 * np.sin(t / 17.0 + 1.0) + rng.normal(0, 0.05, t.size)
    v = np.clip(v, 0.0, None)
    g = 0.04 * np.sin(t / 300.0)
    return SpeedProfile.from_speed_trace(t, v, g)


def _median_ms(fn, repeat: int = 30) -> float:
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def main() -> None:
    prof = _hour_profile()
    for name in ("leaf-2013", "zoe-2022", "bolt-2017"):
        veh = load_vehicle(name)
        ms = _median_ms(lambda veh=veh: evaluate(prof, veh))
        print(f"evaluate {name:10s} {prof.n_samples} samples: {ms:6.2f} ms (median of 30)")
    veh = load_vehicle("leaf-2013")
    rng = np.random.default_rng(5)
    v = rng.uniform(5, 35, 100_000)
    g = rng.uniform(-0.1, 0.1, 100_000)
    ms = _median_ms(lambda: predictive_power_w(v, 0.0, g, veh))
    print(f"predictive_power_w, 100 000 edges: {ms:6.2f} ms")
