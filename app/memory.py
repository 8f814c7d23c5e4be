"""Memory this process may still take: what a step checks before it allocates, so that
running out is a clear refusal (a 503 for a weight set, an error line for a build)
instead of the kernel killing the process."""

from __future__ import annotations

import contextlib
import ctypes
import math
import resource
import threading
import time


def available_memory_bytes() -> float:
    """Memory this process may still allocate: the least of the kernel's estimate of what
    is available (``MemAvailable``) and what an address-space limit (``RLIMIT_AS``) leaves
    above the process's present size; ``inf`` where neither is known."""
    left = [math.inf]
    with contextlib.suppress(OSError, ValueError, IndexError):
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    left.append(int(line.split()[1]) * 1024.0)
    with contextlib.suppress(OSError, ValueError, IndexError):
        soft, _hard = resource.getrlimit(resource.RLIMIT_AS)
        if soft != resource.RLIM_INFINITY:
            with open("/proc/self/status") as fh:
                size = next(int(ln.split()[1]) * 1024 for ln in fh if ln.startswith("VmSize:"))
            left.append(float(soft - size))
    return min(left)


TRIM_EVERY_S = 2.0
"""Least time between two heap trims (one takes ~7 ms at 10^6 edges, and holds the
allocator meanwhile)."""
_trim_lock = threading.Lock()
_last_trim = [0.0]


def _libc(name: str):
    with contextlib.suppress(OSError, AttributeError):
        return getattr(ctypes.CDLL("libc.so.6"), name)
    return None


_MALLOC_TRIM = _libc("malloc_trim")
_MALLOPT = _libc("mallopt")
_M_MMAP_THRESHOLD = -3  # glibc's malloc.h

MMAP_THRESHOLD_BYTES = 4 << 20
"""Allocations at least this large get pages of their own, unmapped when freed."""


def configure_heap() -> None:
    """Set glibc's mmap threshold to :data:`MMAP_THRESHOLD_BYTES` (elsewhere nothing).

    glibc raises its threshold to the size of each large block freed, up to 32 MiB, so
    a route's arrays of a few MiB come from the heap and their pages stay there once
    freed; fixed, they are unmapped when freed. 4 MiB: a much lower threshold faults
    every medium array in again (measurements: docs/scale.md). Written by hand because
    no library wraps ``mallopt``."""
    if _MALLOPT is not None:
        _MALLOPT(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)
        _heap["fixed"] = True


BULK_MMAP_THRESHOLD_BYTES = 32 << 20
"""The threshold while a weight set is computed (glibc's own ceiling): its thousands of
large temporaries come from the heap instead of being faulted in one by one, and the
trim after it returns them (docs/scale.md)."""
_heap = {"fixed": False, "bulk": 0}
_heap_lock = threading.Lock()


@contextlib.contextmanager
def bulk_allocations():
    """Within: :data:`BULK_MMAP_THRESHOLD_BYTES` (if :func:`configure_heap` set one);
    after the last such block ends, :data:`MMAP_THRESHOLD_BYTES` again."""
    with _heap_lock:
        _heap["bulk"] += 1
        if _heap["fixed"] and _heap["bulk"] == 1:
            _MALLOPT(_M_MMAP_THRESHOLD, BULK_MMAP_THRESHOLD_BYTES)
    try:
        yield
    finally:
        with _heap_lock:
            _heap["bulk"] -= 1
            if _heap["fixed"] and _heap["bulk"] == 0:
                _MALLOPT(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)


def trim_heap(*, force: bool = False) -> None:
    """Give the heap's free pages back to the system (glibc's ``malloc_trim``; elsewhere
    nothing), at most every TRIM_EVERY_S unless ``force``.

    A route's and a weight set's working arrays are freed into glibc's heap, which keeps
    their pages: a worker on the 10^6-edge region held ~0.2 GiB more after 30 routes than
    it needed, which a trim returned (docs/scale.md). Written by hand because no library
    wraps it (see also :func:`configure_heap`)."""
    if _MALLOC_TRIM is None:
        return
    now = time.monotonic()
    if not force and now - _last_trim[0] < TRIM_EVERY_S:
        return
    if not _trim_lock.acquire(blocking=False):
        return  # another thread is trimming
    try:
        _last_trim[0] = now
        _MALLOC_TRIM(0)
    finally:
        _trim_lock.release()
