"""Deployment, tested without a Docker daemon: the image's entrypoint script run as it is,
and Debian's nginx with docker/nginx.conf in front of two local replicas."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from .conftest import Server, free_port, served, wait_ready

ROOT = Path(__file__).resolve().parents[2]
ENTRYPOINT = ROOT / "docker" / "entrypoint.sh"
MONACO = {"origin": {"lat": 43.7325, "lon": 7.4189}, "destination": {"lat": 43.7460, "lon": 7.4300}}


def _env(**kw: str) -> dict[str, str]:
    bin_dir = str(Path(sys.executable).parent)  # the venv's ecoroute and python
    return {**os.environ, "PATH": f"{bin_dir}:{os.environ.get('PATH', '')}", **kw}


def test_entrypoint_builds_serves_and_checks_health(tmp_path):
    cache = tmp_path / "cache"
    env = _env(ECOROUTE_REGIONS="monaco", ECOROUTE_CACHE_DIR=str(cache), ECOROUTE_WARM="true")
    subprocess.run(["sh", str(ENTRYPOINT), "build"], env=env, check=True, timeout=300,
                   capture_output=True)  # fmt: skip
    assert list(cache.glob("monaco.*/meta.json"))
    port = free_port()
    env = {**env, "ECOROUTE_PORT": str(port), "ECOROUTE_BUILD_ON_START": "false"}
    health = ["sh", str(ENTRYPOINT), "healthcheck"]
    assert subprocess.run(health, env=env, capture_output=True).returncode == 1  # not up yet
    log = tmp_path / "serve.log"
    with log.open("wb") as out:
        proc = subprocess.Popen(["sh", str(ENTRYPOINT)], env=env, stdout=out,
                                stderr=subprocess.STDOUT)  # fmt: skip
    try:
        wait_ready(Server(f"http://127.0.0.1:{port}", proc, log), path="/ready")
        assert subprocess.run(health, env=env, capture_output=True).returncode == 0
        resp = httpx.post(f"http://127.0.0.1:{port}/route", json=MONACO, timeout=30)
        assert resp.status_code == 200
    finally:
        proc.terminate()
        proc.wait(timeout=15)
    assert proc.returncode in (0, -signal.SIGTERM)


def _nginx() -> str | None:
    return shutil.which("nginx") or next(
        (p for p in ("/usr/sbin/nginx",) if os.access(p, os.X_OK)), None
    )


@pytest.mark.skipif(_nginx() is None, reason="nginx not installed (scripts/ensure-nginx.sh)")
def test_nginx_fronts_two_replicas_and_rides_out_one_dying(built_cache, tmp_path):
    env = {"ECOROUTE_CACHE_DIR": str(built_cache), "ECOROUTE_WARM": "false"}
    with served("--region", "monaco", env=env) as a, served("--region", "monaco", env=env) as b:
        conf = _nginx_conf(tmp_path, [a.url, b.url])
        port = int(conf.read_text().split("listen 127.0.0.1:")[1].split(";")[0])
        nginx = subprocess.Popen([_nginx(), "-p", str(tmp_path), "-c", str(conf)],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)  # fmt: skip
        try:
            front = f"http://127.0.0.1:{port}"
            wait_ready(Server(front, nginx, tmp_path / "error.log"))
            with httpx.Client(timeout=30) as client:
                ids = []
                for i in range(12):
                    resp = client.post(front + "/route", json=MONACO,
                                       headers={"X-Request-ID": f"via-nginx-{i}"})  # fmt: skip
                    assert resp.status_code == 200
                    ids.append(resp.headers["x-request-id"])
                assert ids == [f"via-nginx-{i}" for i in range(12)]
                for _ in range(50):  # a replica logs its line just after answering
                    served_by = [sum(f'"via-nginx-{i}"' in s.log() for i in range(12))
                                 for s in (a, b)]  # fmt: skip
                    if sum(served_by) == 12:
                        break
                    time.sleep(0.1)
                assert sum(served_by) == 12 and min(served_by) > 0, served_by
                a.proc.send_signal(signal.SIGKILL)
                a.proc.wait()
                for _ in range(12):  # every request answered, by the survivor
                    assert client.post(front + "/route", json=MONACO).status_code == 200
        finally:
            nginx.terminate()
            nginx.wait(timeout=10)


def _nginx_conf(prefix: Path, upstreams: list[str]) -> Path:
    """docker/nginx.conf in a main context of its own, with the local replicas and ports."""
    site = (ROOT / "docker" / "nginx.conf").read_text()
    servers = "".join(f"    server {u.removeprefix('http://')} max_fails=1 fail_timeout=5s;\n"
                      for u in upstreams)  # fmt: skip
    site = site.replace("    server api:8000 max_fails=1 fail_timeout=5s;\n", servers)
    assert servers in site
    site = site.replace("    listen 80;", f"    listen 127.0.0.1:{free_port()};")
    conf = prefix / "nginx.conf"
    conf.write_text(
        "daemon off;\nworker_processes 1;\n"
        f"pid {prefix}/nginx.pid;\nerror_log {prefix}/error.log warn;\n"
        "events { worker_connections 256; }\n"
        "http {\n"
        f"  access_log {prefix}/access.log;\n"
        + "".join(
            f"  {k}_temp_path {prefix}/{k};\n"
            for k in ("client_body", "proxy", "fastcgi", "uwsgi", "scgi")
        )
        + site
        + "}\n"
    )
    return conf
