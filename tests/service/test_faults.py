"""The five faults of issue 13, each on a real server or a real cache.

- a cache the serving user cannot read, and a cache folder it cannot write: run as
  ``nobody`` (the suite runs as root in CI, and root reads everything);
- a disk that fills while the cache is written: a 200 KiB tmpfs;
- a worker killed (SIGKILL) in the middle of a request: ``serve --workers 2``;
- a cache file truncated under a running server: the region is refused with the reason
  logged, the other region is still served, the process lives on.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path

import httpx
import pytest

from app.graph import get_region
from app.graph.cache import CacheError, load_or_build

from .conftest import served

NOBODY = 65534
ANDORRA = {"origin": {"lat": 42.5063, "lon": 1.5218},
           "destination": {"lat": 42.5440, "lon": 1.5960}}  # fmt: skip
MONACO = {"origin": {"lat": 43.7325, "lon": 7.4189}, "destination": {"lat": 43.7460, "lon": 7.4300}}


def _copy_cache(src: Path, dst: Path, *names: str) -> Path:
    dst.mkdir(parents=True, exist_ok=True)
    for d in src.iterdir():
        if d.is_dir() and d.name.split(".")[0] in names:
            shutil.copytree(d, dst / d.name)
    return dst


def _as_nobody_env(cache: Path) -> dict[str, str]:
    return {"ECOROUTE_CACHE_DIR": str(cache), "HOME": "/tmp", "ECOROUTE_WARM": "false"}


def _nobody_can_run_python() -> bool:
    if os.geteuid() != 0:
        return False
    import sys

    cmd = ["setpriv", f"--reuid={NOBODY}", f"--regid={NOBODY}", "--clear-groups",
           sys.executable, "-c", "import app.main"]  # fmt: skip
    try:
        r = subprocess.run(cmd, capture_output=True, timeout=60, env={**os.environ, "HOME": "/tmp"})
    except (OSError, subprocess.SubprocessError):
        return False
    return r.returncode == 0


needs_nobody = pytest.mark.skipif(
    not _nobody_can_run_python(), reason="needs root, to serve as the user nobody"
)


@pytest.fixture
def shared_tmp(tmp_path_factory):
    """A folder every user can enter (pytest's tmp_path is 0700)."""
    d = tmp_path_factory.mktemp("shared")
    os.chmod(d, 0o755)
    for p in d.parents:
        if str(p).startswith("/tmp/pytest-of-"):
            os.chmod(p, 0o755)
    return d


@needs_nobody
def test_cache_unreadable_by_the_serving_user(built_cache, shared_tmp):
    cache = _copy_cache(built_cache, shared_tmp / "cache", "andorra", "monaco")
    for f in next(cache.glob("andorra.*")).iterdir():  # built by root with umask 077
        f.chmod(0o600)
    with served("--region", "andorra", "--region", "monaco",
                env=_as_nobody_env(cache), ready=False, user=NOBODY) as server:  # fmt: skip
        ready = httpx.get(server.url + "/ready").json()
        assert ready["detail"][0]["loc"] == ["regions", "andorra"]
        assert "not readable by user nobody (uid 65534)" in ready["detail"][0]["msg"]
        assert httpx.post(server.url + "/route", json=MONACO, timeout=30).status_code == 200
        resp = httpx.post(server.url + "/route", json={**ANDORRA, "region": "andorra"})
        assert resp.status_code == 503 and "not readable" in resp.json()["detail"][0]["msg"]
        assert "Traceback" not in server.log()


@needs_nobody
def test_cache_folder_not_writable(built_cache, shared_tmp):
    """A read-only cache with Monaco built is served; Andorra, not built there, is refused
    with what to do, and the server says it rather than dying with a traceback."""
    cache = _copy_cache(built_cache, shared_tmp / "ro", "monaco")
    cache.chmod(0o555)
    with served("--region", "monaco", "--region", "andorra",
                env=_as_nobody_env(cache), ready=False, user=NOBODY) as server:  # fmt: skip
        detail = httpx.get(server.url + "/ready").json()["detail"]
        assert [d["loc"] for d in detail] == [["regions", "andorra"]]
        assert "not writable by user nobody" in detail[0]["msg"]
        assert "ecoroute build andorra" in detail[0]["msg"]
        assert httpx.post(server.url + "/route", json=MONACO, timeout=30).status_code == 200
        assert "Traceback" not in server.log()


def test_disk_full_while_writing_the_cache(tmp_path):
    mnt = tmp_path / "small"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=200k", "tmpfs", str(mnt)],
                      capture_output=True).returncode != 0:  # fmt: skip
        pytest.skip("cannot mount a tmpfs here")
    try:
        spec = get_region("monaco")  # its cache is ~310 KiB
        with pytest.raises(CacheError, match="No space left on device"):
            load_or_build(spec, mnt)
        leftovers = [p.name for p in mnt.iterdir() if not p.name.endswith(".lock")]
        assert leftovers == []  # no partial region, no temporary folder
    finally:
        subprocess.run(["umount", str(mnt)], check=False)


def _children(pid: int) -> list[int]:
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


def _cpu_ticks(pid: int) -> int:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return int(fields[11]) + int(fields[12])


def _workers(server) -> list[int]:
    # uvicorn's parent runs the workers; a multiprocessing resource tracker may sit beside.
    tracker = "multiprocessing.resource_tracker"
    return [p for p in _children(server.proc.pid)
            if tracker not in Path(f"/proc/{p}/cmdline").read_text()]  # fmt: skip


def test_worker_killed_mid_request(built_cache):
    """The request on the killed worker fails (its connection is cut); the other worker
    answers meanwhile, and the supervisor starts a new worker that serves again."""
    env = {"ECOROUTE_CACHE_DIR": str(built_cache), "ECOROUTE_WARM": "false"}
    with served("--region", "andorra", "--workers", "2", env=env) as server:
        deadline = time.monotonic() + 30
        while len(_workers(server)) < 2 and time.monotonic() < deadline:
            time.sleep(0.2)
        before = _workers(server)
        assert len(before) == 2
        ticks = {p: _cpu_ticks(p) for p in before}
        result: dict = {}

        def slow():  # a new weight set: ~1 s of computing on one worker
            try:
                result["resp"] = httpx.post(server.url + "/route", timeout=60,
                                            json={**ANDORRA, "max_accel": 0.9})  # fmt: skip
            except httpx.TransportError as exc:
                result["error"] = exc

        t = threading.Thread(target=slow)
        t.start()
        time.sleep(0.5)
        busy = max(before, key=lambda p: _cpu_ticks(p) - ticks[p])
        os.kill(busy, signal.SIGKILL)
        t.join(60)
        assert "error" in result or result["resp"].status_code == 200
        # The survivor answers while the supervisor replaces the dead one.
        for _ in range(10):
            assert httpx.get(server.url + "/health", timeout=10).status_code == 200
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            now = _workers(server)
            if len(now) == 2 and busy not in now:
                break
            time.sleep(0.5)
        assert len(now) == 2 and busy not in now
        assert server.proc.poll() is None
        for _ in range(4):  # both workers, the new one included, route again
            assert httpx.post(server.url + "/route", json=ANDORRA, timeout=60).status_code == 200


def test_cache_file_truncated_under_a_running_server(built_cache, tmp_path):
    cache = _copy_cache(built_cache, tmp_path / "cache", "andorra", "monaco")
    env = {"ECOROUTE_CACHE_DIR": str(cache), "ECOROUTE_WARM": "false"}
    with served("--region", "andorra", "--region", "monaco", env=env) as server:
        assert httpx.post(server.url + "/route", json=MONACO, timeout=30).status_code == 200
        victim = next(cache.glob("monaco.*")) / "edge_length_m.npy"
        os.truncate(victim, 64)
        resp = httpx.post(server.url + "/route", json=MONACO, timeout=30)
        assert resp.status_code == 404  # Monaco is no longer a served region
        resp = httpx.post(server.url + "/route", json={**MONACO, "region": "monaco"}, timeout=30)
        assert resp.status_code == 503
        assert "edge_length_m.npy is 64 bytes" in resp.json()["detail"][0]["msg"]
        assert httpx.post(server.url + "/route", json=ANDORRA, timeout=60).status_code == 200
        assert httpx.get(server.url + "/health").json()["loaded"] == ["andorra"]
        assert server.proc.poll() is None
        lines = server.json_lines()
        # Found through the kernel's change notice (dnotify), not a check per request.
        assert not [r for r in lines if r.get("msg") == "cache folders not watched"]
        refused = [r for r in lines if r.get("msg") == "region refused"]
        assert refused and refused[0]["region"] == "monaco"
        assert "truncated" in refused[0]["reason"] or "64 bytes" in refused[0]["reason"]
