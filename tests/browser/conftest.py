"""A real browser against a real server: Debian's Chromium driven by Playwright for Python.

The server is the application itself (``create_app``) under uvicorn on a free loopback
port, with the session's Andorra graph. The browser is ``/usr/bin/chromium`` (or
``$ECOROUTE_CHROMIUM``), installed by ``scripts/ensure-chromium.sh`` (``make test`` runs
it first); Playwright's own browser download is never used. Without a browser the tests
skip, except under CI (``CI`` set), where a missing browser is a failure.

Screenshots go to ``test-artifacts/browser/`` (``$ECOROUTE_ARTIFACTS`` overrides).
"""

from __future__ import annotations

import os
import shutil
import socket
import threading
import time
from pathlib import Path

import pytest

from app.main import create_app
from app.settings import Settings

CHROMIUM = os.environ.get("ECOROUTE_CHROMIUM", "/usr/bin/chromium")
# What runs here: headless, no GPU, and no background connections (the closed network
# refuses them, many at a time); see scripts/ensure-chromium.sh.
CHROMIUM_ARGS = [
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
ARTIFACTS = Path(
    os.environ.get("ECOROUTE_ARTIFACTS", Path(__file__).resolve().parents[2] / "test-artifacts")
)


def _missing(reason: str) -> None:
    if os.environ.get("CI"):
        pytest.fail(f"{reason} (CI must run the browser tests: scripts/ensure-chromium.sh)")
    pytest.skip(f"{reason}; run scripts/ensure-chromium.sh")


@pytest.fixture(scope="session")
def browser():
    if not (Path(CHROMIUM).is_file() or shutil.which(CHROMIUM)):
        _missing(f"no Chromium at {CHROMIUM}")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _missing("Playwright for Python is not installed (pip install -e '.[dev]')")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def server(andorra, graph_cache):
    """Base URL of the service on a loopback port (uvicorn in a thread of this process)."""
    import uvicorn

    app = create_app(Settings(regions=("andorra",), cache_dir=graph_cache))
    app.state.regions = {"andorra": andorra}
    port = _free_port()
    config = uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning")
    srv = uvicorn.Server(config)
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not srv.started:
        assert thread.is_alive(), "uvicorn stopped while starting"
        assert time.monotonic() < deadline, "uvicorn did not start within 30 s"
        time.sleep(0.05)
    yield f"http://127.0.0.1:{port}"
    srv.should_exit = True
    thread.join(timeout=10)


@pytest.fixture(scope="session")
def artifacts() -> Path:
    path = ARTIFACTS / "browser"
    path.mkdir(parents=True, exist_ok=True)
    return path


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Keep each phase's report on the test item, so the page fixture knows a test failed."""
    outcome = yield
    rep = outcome.get_result()
    setattr(item, f"rep_{rep.when}", rep)
