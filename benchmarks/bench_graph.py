"""Road graph: cold build and warm load per built-in region (into a temporary cache).

Warm load = ``load_region`` of an already built region: key hashing of the
inputs, size and SHA-256 checks of every array, memory-mapped open.
"""

from __future__ import annotations

import tempfile
import time

from app.graph import load_region


def main() -> None:
    with tempfile.TemporaryDirectory(prefix="ecoroute-bench-") as cache:
        print(f"{'region':10} {'nodes':>6} {'edges':>6} {'cold build s':>13} {'warm load ms':>13}"
              f" {'no-verify ms':>13}")  # fmt: skip
        for name in ("andorra", "monaco", "helsinki"):
            t0 = time.perf_counter()
            r = load_region(name, cache_dir=cache)
            cold = time.perf_counter() - t0
            warm = []
            for _ in range(5):
                t0 = time.perf_counter()
                load_region(name, cache_dir=cache)
                warm.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            load_region(name, cache_dir=cache, verify=False)
            fast = time.perf_counter() - t0
            print(f"{name:10} {r.n_nodes:6d} {r.n_edges:6d} {cold:13.2f} {min(warm) * 1e3:13.1f}"
                  f" {fast * 1e3:13.1f}")  # fmt: skip


if __name__ == "__main__":
    main()
