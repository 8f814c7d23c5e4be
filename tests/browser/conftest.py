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


class Watch:
    """What a page did that a user would call broken: console errors, page exceptions, API
    errors, and any request that leaves the server (a CDN, a tile server), which is
    refused."""

    def __init__(self, page, base: str) -> None:
        self.console_errors: list[str] = []
        self.page_errors: list[str] = []
        self.api_errors: list[str] = []
        self.outside: list[str] = []
        self.requests: list[str] = []
        page.on("console", lambda m: m.type == "error" and self.console_errors.append(m.text))
        page.on("pageerror", lambda e: self.page_errors.append(str(e)))
        page.on(
            "response",
            lambda r: r.status >= 400 and self.api_errors.append(f"{r.status} {r.url}"),
        )

        def gate(route):
            self.requests.append(route.request.url)
            if route.request.url.startswith(base) or route.request.url.startswith("data:"):
                route.continue_()
            else:
                self.outside.append(route.request.url)
                route.abort()

        page.context.route("**/*", gate)

    def assert_clean(self, *, allow_api_errors: bool = False) -> None:
        assert not self.page_errors, self.page_errors
        assert not self.outside, f"requests left the machine: {self.outside}"
        if not allow_api_errors:
            assert not self.api_errors, self.api_errors
            assert not self.console_errors, self.console_errors


@pytest.fixture
def page(browser, server, artifacts, request):
    """A fresh page (1400 × 900, downloads accepted) watched by :class:`Watch`; a
    screenshot of it goes to the artifacts when the test fails."""
    context = browser.new_context(viewport={"width": 1400, "height": 900}, accept_downloads=True)
    pg = context.new_page()
    pg.watch = Watch(pg, server)
    yield pg
    report = getattr(request.node, "rep_call", None)
    if report is not None and report.failed:
        pg.screenshot(path=artifacts / f"FAILED-{request.node.name}.png")
    context.close()
