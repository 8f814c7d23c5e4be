"""The big region: write the mosaic PBF (benchmarks/big_region.py), build it with the
project's builder and load it, printing sizes, times and peak memory (docs/big_region.md).

``python -m benchmarks big_region [--out=PATH] [--cells=N] [--no-build]``: the PBF goes
to ``graph_cache/big_region.osm.pbf`` by default and the built region beside it, in
that folder's cache (``load_region("big_region", cache_dir=<its folder>)`` serves it by
name afterwards). The build and the load each run in a child process, so that their
peak RSS (VmHWM) is theirs alone.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

from benchmarks.big_region import DEFAULT_CELLS, big_region_spec, write_big_region

_PROJECT = Path(__file__).resolve().parents[1]

_CHILD = r"""
import json, sys, time
from benchmarks.big_region import big_region_spec
from app.graph import load_region
pbf, cache, verify = sys.argv[1], sys.argv[2], sys.argv[3] == "1"
t0 = time.perf_counter()
r = load_region(big_region_spec(pbf), cache_dir=cache, verify=verify)
dt = time.perf_counter() - t0
hwm = [int(x.split()[1]) for x in open("/proc/self/status") if x.startswith("VmHWM")][0]
m = r.meta
tr = m["turn_restrictions"]
print(json.dumps({
    "seconds": dt, "vmhwm_kib": hwm, "edges": r.n_edges, "road_edges": r.n_road_edges,
    "nodes": r.n_nodes, "turns": int(len(r.arrays["turn_from_edge"])),
    "restrictions_parsed": tr["parsed"], "restrictions_applied": tr["applied"],
    "restrictions_skipped": tr["skipped"], "scc": m["scc"],
    "signals": int((r.arrays["node_stop"] == 2).sum()),
    "clipped_pieces": m.get("clipped_pieces"), "elevation": m.get("elevation", {}),
}))
"""


def _child(pbf: Path, cache: Path, *, verify: bool = True) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, str(pbf), str(cache), "1" if verify else "0"],
        cwd=_PROJECT, check=True, capture_output=True, text=True,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def _dir_size(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks big_region")
    parser.add_argument("--out", type=Path, default=_PROJECT / "graph_cache" / "big_region.osm.pbf")
    parser.add_argument("--cells", type=int, default=DEFAULT_CELLS)
    parser.add_argument("--no-build", action="store_true")
    args, _ = parser.parse_known_args(sys.argv[1:] if argv is None else argv)
    out = args.out.expanduser().resolve()

    t0 = time.perf_counter()
    mosaic = write_big_region(out, cells=args.cells)
    write_s = time.perf_counter() - t0
    kinds: dict[str, int] = {}
    for c in mosaic.copies:
        kinds[c.source] = kinds.get(c.source, 0) + 1
    lon0, lat0, lon1, lat1 = mosaic.bbox
    print(f"wrote {out} in {write_s:.1f} s: {out.stat().st_size / 2**20:.1f} MiB, "
          f"{mosaic.cells} cells, {len(mosaic.copies)} copies {kinds}, "
          f"{len(mosaic.connectors)} connectors, "
          f"bbox {lon0:.3f},{lat0:.3f},{lon1:.3f},{lat1:.3f}")  # fmt: skip
    if args.no_build:
        return
    cache = out.parent
    before = {p.name for p in cache.iterdir()}
    built = _child(out, cache)
    new = [p for p in cache.iterdir() if p.name not in before and p.is_dir()]
    cache_mib = sum(_dir_size(p) for p in new) / 2**20
    load = _child(out, cache)
    fast = _child(out, cache, verify=False)
    print(f"{'quantity':32} {'value':>14}")
    rows = [
        ("directed edges (turn graph)", built["edges"]),
        ("road edges", built["road_edges"]),
        ("nodes", built["nodes"]),
        ("turns", built["turns"]),
        ("restrictions parsed", built["restrictions_parsed"]),
        ("restrictions applied", built["restrictions_applied"]),
        ("signal nodes", built["signals"]),
        ("SCC kept length share", f"{built['scc'].get('kept_length_share', 0):.3f}"),
        ("PBF MiB", f"{out.stat().st_size / 2**20:.1f}"),
        ("write s", f"{write_s:.1f}"),
        ("build s", f"{built['seconds']:.1f}"),
        ("build peak RSS GiB (VmHWM)", f"{built['vmhwm_kib'] / 2**20:.2f}"),
        ("cache MiB on disk", f"{cache_mib:.1f}"),
        ("load s (SHA-256 verified)", f"{load['seconds']:.2f}"),
        ("load peak RSS MiB", f"{load['vmhwm_kib'] / 1024:.0f}"),
        ("load s (verify=False)", f"{fast['seconds']:.2f}"),
    ]
    for name, value in rows:
        print(f"{name:32} {value!s:>14}")
    print("skipped restrictions:", built["restrictions_skipped"])
    print(f"load it: load_region(big_region_spec({str(out)!r}), cache_dir={str(cache)!r}) "
          f"or load_region('big_region', cache_dir={str(cache)!r})")  # fmt: skip
    stats = {
        "write_s": write_s, "build": built, "load": load, "load_noverify": fast,
        "cache_mib": cache_mib, "pbf_bytes": out.stat().st_size, "copies": kinds,
        "connectors": len(mosaic.connectors), "cells": mosaic.cells, "bbox": mosaic.bbox,
    }  # fmt: skip
    (out.parent / "big_region.stats.json").write_text(json.dumps(stats, indent=1))


__all__ = ["big_region_spec", "main"]

if __name__ == "__main__":
    main()
