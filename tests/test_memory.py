"""``app.memory.trim_heap`` gives freed heap pages back to the system (glibc's malloc_trim)."""

from __future__ import annotations

import json
import subprocess
import sys

_CHILD = r"""
import json
import numpy as np
from app.memory import trim_heap

def anon_mib():
    return next(int(l.split()[1]) for l in open("/proc/self/status")
                if l.startswith("RssAnon")) / 1024

# 2000 arrays of 96 KiB (under glibc's mmap threshold: on the heap), every other one freed
# and the last kept, so the freed pages are holes the heap cannot shrink past by itself.
blocks = [np.ones(12 * 1024) for _ in range(2000)]
del blocks[::2]
before = anon_mib()
trim_heap(force=True)
print(json.dumps({"before": before, "after": anon_mib()}))
"""


def test_trim_returns_the_heaps_free_pages():
    out = subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True,
                         check=True, timeout=120)  # fmt: skip
    got = json.loads(out.stdout.strip().splitlines()[-1])
    # 1000 freed blocks of 96 KiB: ~94 MiB of holes; most of it comes back.
    assert got["before"] - got["after"] > 60, got
