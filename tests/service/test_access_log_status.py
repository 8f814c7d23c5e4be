"""A 5xx is logged and counted with its real status (issue 21, item 4): an error raised
past the middlewares is answered 500 by the server's outermost handler, and the access
log and the request counter must say 500, not 0. The failing route is added to the real
app: what is under test is the middleware stack around it."""

from __future__ import annotations

import logging

from fastapi.testclient import TestClient

from app.api import metrics
from app.main import create_app
from app.settings import Settings


def test_an_unhandled_error_is_logged_as_500(caplog):
    app = create_app(Settings())

    def boom() -> None:
        raise RuntimeError("a bug")

    app.add_api_route("/boom", boom)
    with TestClient(app, raise_server_exceptions=False) as c, caplog.at_level(logging.INFO):
        before = metrics.REQUESTS.labels(method="GET", route="/boom", status="500")._value.get()
        r = c.get("/boom")
    assert r.status_code == 500
    logged = [rec for rec in caplog.records if rec.name == "ecoroute.access"
              and getattr(rec, "path", "") == "/boom"]  # fmt: skip
    assert [rec.status for rec in logged] == [500]
    after = metrics.REQUESTS.labels(method="GET", route="/boom", status="500")._value.get()
    assert after == before + 1
