"""Memory this process may still take: what a step checks before it allocates, so that
running out is a clear refusal (a 503 for a weight set, an error line for a build)
instead of the kernel killing the process."""

from __future__ import annotations

import contextlib
import math
import resource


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
