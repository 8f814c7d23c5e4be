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


_CHILD_THRESHOLD = r"""
import json, sys
import numpy as np
import contextlib
from app.memory import bulk_allocations, configure_heap

def anon_mib():
    return next(int(l.split()[1]) for l in open("/proc/self/status")
                if l.startswith("RssAnon")) / 1024

if sys.argv[1] != "default":
    configure_heap()
scope = bulk_allocations() if sys.argv[1] == "bulk" else contextlib.nullcontext()
scope.__enter__()
big = np.ones(30 << 17)  # 30 MiB, mapped; freed, it raises glibc's own threshold to 30 MiB
del big
base = anon_mib()
blocks = [np.ones(1 << 20) for _ in range(10)]  # 10 x 8 MiB
keep = np.ones(1 << 17)  # a 1 MiB block after them, on the heap either way
del blocks
print(json.dumps({"held": anon_mib() - base}))
"""


def _held_mib(mode: str) -> float:
    out = subprocess.run([sys.executable, "-c", _CHILD_THRESHOLD, mode], capture_output=True,
                         text=True, check=True, timeout=120)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])["held"]


def test_fixed_mmap_threshold_returns_freed_large_arrays():
    """80 MiB of 8 MiB arrays, freed: within bulk_allocations (a weight set's computation;
    32 MiB, where glibc's adaptive threshold goes after freeing a 30 MiB block) they stay
    in the heap; with configure_heap's 4 MiB they are unmapped. (glibc's own adaptive
    case is not asserted: in one full test run it had unmapped them too.)"""
    assert _held_mib("bulk") > 60
    assert _held_mib("fixed") < 10
