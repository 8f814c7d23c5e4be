"""A build that would not fit in memory stops with one clear message and writes nothing.

A child process builds a real extract (Andorra 2021) either under an address-space limit
a little above what it holds after its imports (the allocator fails while reading), or
with the per-reference estimate raised past what the machine has (the check after
reading refuses, naming what it needed).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

_CHILD = r"""
import json, resource, sys
from pathlib import Path
from app.graph import load_region, region_from_files
import app.graph.build, osmium, scipy.sparse.csgraph, pandas, shapely  # imports before the cap
spec = region_from_files("capped", [Path(sys.argv[1])], country="AD")
if sys.argv[3] == "cap":
    size = next(int(l.split()[1]) * 1024 for l in open("/proc/self/status")
                if l.startswith("VmSize"))
    resource.setrlimit(resource.RLIMIT_AS, (size + 96 * 2**20, resource.RLIM_INFINITY))
else:  # an estimate of 1 TB per reference: more than any machine has
    app.graph.build.BUILD_BYTES_PER_REF = 1e12
try:
    load_region(spec, cache_dir=sys.argv[2])
    print(json.dumps({"built": True}))
except MemoryError as exc:
    print(json.dumps({"built": False, "type": type(exc).__name__, "msg": str(exc)}))
"""


@pytest.mark.parametrize("how", ["cap", "estimate"])
def test_a_build_short_of_memory_is_refused_and_leaves_no_cache(tmp_path: Path, how: str):
    from app.graph import default_data_dir

    osm = default_data_dir() / "osm" / "andorra-2021.osm.pbf"
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, str(osm), str(tmp_path), how],
        capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["built"] is False, got
    assert got["type"] == "BuildMemoryError", got
    assert "region 'capped': building it" in got["msg"] and "GiB are available" in got["msg"]
    assert "nothing was written" in got["msg"]
    if how == "estimate":  # what it needed, from what it read
        assert "drivable way nodes read" in got["msg"] and "needs about" in got["msg"]
    left = [p.name for p in tmp_path.iterdir() if not p.name.endswith(".lock")]
    assert left == [], left  # no cache and no half-written temp folder
