"""Helpers for the service tests: an in-process app, and a real ``ecoroute serve``."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_ready(server, *, timeout_s: float = 120, path: str = "/health") -> httpx.Response:
    """Poll ``path`` until it answers (``/ready``: until 200); fail if the server exits."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            resp = httpx.get(server.url + path, timeout=2)
            if path != "/ready" or resp.status_code == 200:
                return resp
        except httpx.TransportError:
            pass
        if server.proc.poll() is not None:
            pytest.fail(f"server exited with {server.proc.returncode}:\n{server.log()[-3000:]}")
        if time.monotonic() > deadline:
            pytest.fail(f"{server.url}{path} not answering within {timeout_s} s")
        time.sleep(0.2)


@dataclass
class Server:
    url: str
    proc: subprocess.Popen
    log_path: Path

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")

    def json_lines(self) -> list[dict]:
        out = []
        for line in self.log().splitlines():
            if line.startswith("{"):
                try:
                    out.append(json.loads(line))
                except ValueError:
                    pass
        return out


@contextmanager
def served(*args: str, env: dict[str, str] | None = None, ready: bool = True,
           timeout_s: float = 120, user: int | None = None):  # fmt: skip
    """Run ``ecoroute serve`` on a free port (its output in a log file); yields a Server."""
    port = free_port()
    cmd = [sys.executable, "-m", "app.cli", "serve", "--host", "127.0.0.1", "--port", str(port),
           *args]  # fmt: skip
    if user is not None:  # util-linux's setpriv: what `docker run --user` does
        cmd = ["setpriv", f"--reuid={user}", f"--regid={user}", "--clear-groups", *cmd]
    fd, log_name = tempfile.mkstemp(prefix="ecoroute-serve-", suffix=".log")
    log_path = Path(log_name)
    with os.fdopen(fd, "wb") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT,
                                env={**os.environ, **(env or {})})  # fmt: skip
    server = Server(f"http://127.0.0.1:{port}", proc, log_path)
    try:
        wait_ready(server, path="/ready" if ready else "/health", timeout_s=timeout_s)
        yield server
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log_path.unlink(missing_ok=True)


@pytest.fixture(scope="session")
def built_cache(graph_cache, andorra, monaco):
    """The session's graph cache with Andorra and Monaco built in it."""
    return graph_cache


@pytest.fixture(scope="session")
def andorra_server(built_cache):
    """One real ``ecoroute serve`` of the session's Andorra, for the third-party clients'
    tests (routingpy, VROOM), which only read from it."""
    with served("--region", "andorra", "--cache-dir", str(built_cache)) as s:
        yield s
