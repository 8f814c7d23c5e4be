"""A weight set that does not fit is a 503 naming the region and what it needed.

Issue 18: under an address-space cap, warming a large region failed with ``MemoryError``
and the first ``/route`` answered a 5xx the access log recorded as status 0. Here a real
server process runs under ``RLIMIT_AS`` set just above its own size, so that a new weight
set (about ``SET_BYTES_PER_ARC`` per arc plus its working memory) cannot fit; the
request is refused with a clear 503 and the process goes on answering.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent(
    """
    import json, resource, sys
    from fastapi.testclient import TestClient
    from app.main import create_app
    from app.settings import Settings

    settings = Settings(regions=("andorra",), cache_dir=sys.argv[1], warm=False)
    with TestClient(create_app(settings)) as client:
        with open("/proc/self/status") as fh:
            size = next(int(l.split()[1]) * 1024 for l in fh if l.startswith("VmSize:"))
        # 64 MiB above the present size: less than a new set's working memory.
        resource.setrlimit(resource.RLIMIT_AS, (size + (64 << 20), resource.RLIM_INFINITY))
        body = {"origin": {"lat": 42.5063, "lon": 1.5218},
                "destination": {"lat": 42.5440, "lon": 1.5960}, "max_accel": 1.7}
        first = client.post("/route", json=body)
        second = client.post("/route", json=body)
        health = client.get("/health")
        print(json.dumps({"first": [first.status_code, first.json()],
                          "second": second.status_code, "health": health.status_code}))
    """
)


def test_weight_set_beyond_memory_is_a_503_naming_the_region(graph_cache, andorra):
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(graph_cache)],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    result = json.loads(out.stdout.strip().splitlines()[-1])
    status, body = result["first"]
    assert status == 503
    (detail,) = body["detail"]
    assert detail["loc"] == ["region"] and detail["type"] == "insufficient_memory"
    assert "'andorra'" in detail["msg"] and "MiB" in detail["msg"]
    assert result["second"] == 503  # refused again, not a crash or a 500
    assert result["health"] == 200
