"""The service as a user starts it: ``ecoroute serve`` answers ``GET /health`` over TCP."""

from __future__ import annotations

import socket
import subprocess
import sys
import time

import httpx


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_serve_answers_health_and_synthesize():
    port = _free_port()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "app.cli",
            "serve",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--log-level",
            "warning",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                resp = httpx.get(f"http://127.0.0.1:{port}/health", timeout=2)
                break
            except httpx.TransportError:
                assert proc.poll() is None, proc.stdout.read().decode()
                assert time.monotonic() < deadline, "service did not start within 60 s"
                time.sleep(0.2)
        assert resp.status_code == 200
        assert resp.json()["status"] == "ok"
        resp = httpx.post(
            f"http://127.0.0.1:{port}/synthesize",
            timeout=10,
            json={"segments": [{"length_m": 500, "speed_kph": 50}]},
        )
        assert resp.status_code == 200
        assert abs(resp.json()["distance_m"] - 500) < 1e-9
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_map_page_is_served_and_root_redirects():
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings

    client = TestClient(create_app(Settings()))
    page = client.get("/map")
    assert page.status_code == 200
    assert page.headers["content-type"].startswith("text/html")
    # The page's script calls the published endpoints (tests/browser drives it for real).
    script = client.get("/static/map.js")
    assert script.status_code == 200 and "/static/map.js" in page.text
    for endpoint in ("/regions", "/vehicles", "/edges?", "/route", "/basemap"):
        assert endpoint in script.text
    resp = client.get("/", follow_redirects=False)
    assert resp.status_code in (302, 307) and resp.headers["location"] == "/map"
