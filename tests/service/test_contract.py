"""Errors in one shape, limits, operations endpoints, CORS, offline docs, settings."""

from __future__ import annotations

import logging
import re
import threading
import time

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings

ROUTE = {"origin": {"lat": 43.7325, "lon": 7.4189}, "destination": {"lat": 43.7460, "lon": 7.4300}}


def _client(monaco=None, **kw) -> TestClient:
    app = create_app(Settings(warm=False, **kw))
    if monaco is not None:
        app.state.regions = {"monaco": monaco}
    return TestClient(app)


def _one_error(resp, status: int, loc: list) -> str:
    assert resp.status_code == status, resp.text
    body = resp.json()
    assert set(body) == {"detail"} and isinstance(body["detail"], list), body
    item = body["detail"][0]
    assert set(item) == {"loc", "msg", "type"}, item
    assert item["loc"] == loc, item
    return item["msg"]


# ---------------------------------------------------------------------- one error shape
def test_issue_13_inputs_get_4xx_in_the_one_shape(monaco):
    c = _client(monaco)
    # 2**70 overflowed int64 in the planner: a 500, then reset connections.
    _one_error(c.post("/route/evaluate", json={"nodes": [2**70, 1]}), 422, ["body", "nodes", 0])
    _one_error(c.get(f"/edges/{2**70}/1/energy?region=monaco"), 422, ["path", "u"])
    # 100k-deep JSON was a 400 whose detail was a string.
    deep = c.post("/route", content=b"[" * 100_000, headers={"content-type": "application/json"})
    msg = _one_error(deep, 400, ["body"])
    assert "nested too deeply" in msg
    # The vehicle query parameter was reported in the body.
    resp = c.get("/edges", params={"region": "monaco", "bbox": "7.42,43.73,7.43,43.74",
                                   "vehicle": "tesla"})  # fmt: skip
    assert "tesla" in _one_error(resp, 422, ["query", "vehicle"])
    # NaN was "should be less than or equal to 90".
    resp = c.post("/route", content=b'{"origin": {"lat": NaN, "lon": 7.4},'
                  b' "destination": {"lat": 43.7, "lon": 7.4}}',
                  headers={"content-type": "application/json"})  # fmt: skip
    assert _one_error(resp, 422, ["body", "origin", "lat"]) == "Input should be a finite number"
    # A misspelt option was silently dropped.
    resp = c.post("/route", json={**ROUTE, "max_acel": 1.0})
    assert _one_error(resp, 422, ["body", "max_acel"]) == "Extra inputs are not permitted"
    _one_error(c.get("/no/such/path"), 404, ["path"])
    _one_error(c.delete("/route"), 405, ["method"])
    _one_error(c.post("/route", json={**ROUTE, "region": "atlantis"}), 404, ["body", "region"])


def test_openapi_lists_response_schemas_and_errors():
    spec = _client().get("/openapi.json").json()
    for path in ("/route", "/route/evaluate"):
        op = spec["paths"][path]["post"]
        assert "$ref" in str(op["responses"]["200"]["content"]["application/json"]["schema"])
        for code in ("400", "404", "413", "422", "503", "504"):
            assert op["responses"][code]["content"]["application/json"]["schema"] == {
                "$ref": "#/components/schemas/ErrorResponse"
            }


# ---------------------------------------------------------------------- limits
def test_body_over_the_limit_is_a_413_in_shape():
    c = _client(max_body_bytes=4096)
    big = {"segments": [{"length_m": 100, "speed_kph": 50}] * 200}
    msg = _one_error(c.post("/synthesize", json=big), 413, ["body"])
    assert "4096" in msg

    def chunks():  # no content-length: counted as it arrives
        yield b'{"segments": ['
        for _ in range(300):
            yield b'{"length_m": 100, "speed_kph": 50},'
        yield b'{"length_m": 100, "speed_kph": 50}]}'

    resp = c.post("/synthesize", content=chunks(), headers={"content-type": "application/json"})
    _one_error(resp, 413, ["body"])


def test_a_too_large_answer_is_refused_before_it_is_computed():
    c = _client()
    plan = {"segments": [{"length_m": 1_000_000, "speed_kph": 50}] * 100, "dt_s": 0.01}
    t0 = time.perf_counter()
    msg = _one_error(c.post("/synthesize", json=plan), 422, ["body", "dt_s"])
    assert time.perf_counter() - t0 < 1.0
    assert "response limit" in msg


def test_budget_spent_waiting_for_a_new_weight_set_is_a_504_and_the_set_still_lands(andorra):
    """A new (vehicle, max_accel) set of both signal cases takes ~0.15 s of CPU on Andorra
    (docs/cost_model.md), its hierarchy's customization more: a 0.02 s budget gives a 504
    while waiting for it; the computation it joined goes on and is cached, so the retry
    is answered."""
    from app.api.loading import router_of

    app = create_app(Settings(warm=False, request_timeout_s=0.02))
    app.state.regions = {"andorra": andorra}
    body = {"origin": {"lat": 42.5063, "lon": 1.5218}, "destination": {"lat": 42.5440,
            "lon": 1.5960}, "max_accel": 1.3, "signals": "expected"}  # fmt: skip
    with TestClient(app) as c:
        rr = router_of(app, andorra)  # the routing state first: the budget is the set's
        t0 = time.perf_counter()
        msg = _one_error(c.post("/route", json=body), 504, [])
        assert time.perf_counter() - t0 < 2.0  # answered at the budget, not after the set
        assert "0.02 s" in msg
        for _ in range(200):
            if len(rr.weight_sets):
                break
            time.sleep(0.05)
        assert len(rr.weight_sets) == 1
    # The retry, with a budget that the route alone fits on a loaded machine: the same
    # routing state, its set already computed (no second build).
    again = create_app(Settings(warm=False, request_timeout_s=30))
    again.state.regions, again.state.routers = app.state.regions, app.state.routers
    with TestClient(again) as c:
        assert c.post("/route", json=body).status_code == 200
    assert len(rr.weight_sets) == 1


def test_a_spent_budget_stops_the_route_computation(monaco):
    """The router checks the budget between its steps: with none left it stops at once."""
    from app import deadline
    from app.energy import load_vehicle
    from app.routing.router import RegionRouter, RouteOptions

    rr = RegionRouter(monaco)
    vehicle = load_vehicle("leaf-2013")
    rr.weights(vehicle, RouteOptions())
    o, d = rr.snap(7.4189, 43.7325), rr.snap(7.4300, 43.7460)
    with deadline.budget(0.0), pytest.raises(deadline.DeadlineExceeded):
        rr.route(o, d, vehicle, RouteOptions())
    rr.route(o, d, vehicle, RouteOptions())  # no budget: answered


# ---------------------------------------------------------------------- operations
def test_request_id_is_echoed_or_made_and_logged(monaco):
    records = []
    handler = logging.Handler()
    handler.emit = records.append
    logging.getLogger("ecoroute.access").addHandler(handler)
    try:
        c = _client(monaco)
        resp = c.get("/health", headers={"X-Request-ID": "trace-42"})
        assert resp.headers["x-request-id"] == "trace-42"
        made = c.get("/regions").headers["x-request-id"]
        assert re.fullmatch(r"[0-9a-f]{32}", made)
        bad = c.get("/health", headers={"X-Request-ID": "x" * 500}).headers["x-request-id"]
        assert bad != "x" * 500
    finally:
        logging.getLogger("ecoroute.access").removeHandler(handler)
    ids = [r.request_id for r in records]
    assert "trace-42" in ids and made in ids
    rec = next(r for r in records if r.request_id == "trace-42")
    assert (rec.method, rec.path, rec.route, rec.status) == ("GET", "/health", "/health", 200)
    assert rec.duration_ms >= 0 and rec.bytes > 0


def test_access_log_line_is_json():
    from app.api.logs import JsonFormatter

    rec = logging.LogRecord("ecoroute.access", logging.INFO, __file__, 1, "request", (), None)
    rec.request_id, rec.status = "abc", 200
    import json

    line = json.loads(JsonFormatter().format(rec))
    assert line["request_id"] == "abc" and line["status"] == 200 and line["msg"] == "request"


def test_ready_waits_for_the_warm_weight_set_and_metrics_count(monaco):
    app = create_app(Settings(regions=("monaco",)))
    app.state.regions = {"monaco": monaco}
    with TestClient(app) as c:
        first = c.get("/ready")
        if first.status_code == 503:  # still warming (Monaco's set takes ~0.3 s)
            assert first.json()["detail"][0]["loc"] == ["regions", "monaco"]
        for _ in range(300):
            if c.get("/ready").status_code == 200:
                break
            time.sleep(0.05)
        assert c.get("/ready").json() == {
            "ready": True, "regions": {"monaco": {"loaded": True, "warm": True}}
        }  # fmt: skip
        assert c.post("/route", json=ROUTE).status_code == 200
        text = c.get("/metrics").text
    assert 'ecoroute_weight_sets_total{event="build",region="monaco"}' in text
    assert 'ecoroute_weight_sets_total{event="hit",region="monaco"}' in text
    assert re.search(r'ecoroute_requests_total\{method="POST",route="/route",status="200"\}', text)
    assert 'ecoroute_request_duration_seconds_bucket{le="0.05",route="/route"}' in text


def test_ready_is_503_for_a_region_that_could_not_be_loaded(tmp_path):
    app = create_app(Settings(regions=("atlantis",), cache_dir=tmp_path, warm=False))
    with TestClient(app) as c:
        msg = _one_error(c.get("/ready"), 503, ["regions", "atlantis"])
        assert "refused" in msg
        assert c.get("/health").json()["refused"].keys() == {"atlantis"}


def test_cors_preflight_and_simple_requests_from_another_origin():
    c = _client()
    asks = {"Origin": "https://maps.example.org", "Access-Control-Request-Method": "POST",
            "Access-Control-Request-Headers": "content-type"}  # fmt: skip
    pre = c.options("/route", headers=asks)
    assert pre.status_code == 200
    assert pre.headers["access-control-allow-origin"] == "*"
    assert "POST" in pre.headers["access-control-allow-methods"]
    resp = c.get("/vehicles", headers={"Origin": "https://maps.example.org"})
    assert resp.headers["access-control-allow-origin"] == "*"
    only = _client(cors_origins=("https://a.example",))
    resp = only.get("/vehicles", headers={"Origin": "https://b.example"})
    assert "access-control-allow-origin" not in resp.headers


def test_docs_page_and_its_assets_are_served_locally():
    c = _client()
    page = c.get("/docs")
    assert page.status_code == 200
    srcs = re.findall(r'(?:src|href)="([^"]+)"', page.text)
    assert srcs and all(s.startswith("/") for s in srcs), srcs  # nothing from a CDN
    for src in srcs:
        assert c.get(src).status_code == 200, src
    assert len(c.get("/docs/assets/swagger-ui-bundle.js").content) > 1_000_000


def test_settings_from_file_env_and_arguments(tmp_path, monkeypatch):
    f = tmp_path / "ecoroute.yaml"
    f.write_text("max_concurrency: 3\nrequest_timeout_s: 12\nregions: [monaco]\n")
    monkeypatch.setenv("ECOROUTE_SETTINGS_FILE", str(f))
    monkeypatch.setenv("ECOROUTE_REQUEST_TIMEOUT_S", "7.5")
    monkeypatch.setenv("ECOROUTE_CORS_ORIGINS", "https://a.example, https://b.example")
    s = Settings(max_queue=5)
    assert (s.max_concurrency, s.request_timeout_s, s.max_queue) == (3, 7.5, 5)
    assert s.regions == ("monaco",)
    assert s.cors_origins == ("https://a.example", "https://b.example")
    f.write_text("max_concurency: 3\n")  # misspelt: an error, not a silent default
    with pytest.raises(ValueError, match="max_concurency"):
        Settings()


def test_concurrent_first_requests_share_one_weight_computation(monaco):
    from app.energy import load_vehicle
    from app.routing.router import RegionRouter, RouteOptions

    rr = RegionRouter(monaco)
    events = []
    rr.weight_sets.observer = lambda e, s: events.append(e)
    vehicle = load_vehicle("leaf-2013")
    got = []
    threads = [
        threading.Thread(target=lambda: got.append(rr.weights(vehicle, RouteOptions(1.7))))
        for _ in range(8)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert events.count("build") == 1 and len(got) == 8
    assert all(g is got[0] for g in got)


def test_weight_sets_are_keyed_at_their_resolution(monaco):
    """max_accel at 0.1 m/s², p_red at 0.05: nearby values share a set, the route's
    re-synthesis keeps the request's own max_accel."""
    from app.energy import load_vehicle
    from app.routing.router import RegionRouter, RouteOptions

    rr = RegionRouter(monaco)
    v = load_vehicle("leaf-2013")
    a = rr.weights(v, RouteOptions(max_accel_mps2=2.47, signals="expected", p_red=0.51))
    b = rr.weights(v, RouteOptions(max_accel_mps2=2.53, signals="expected", p_red=0.49))
    assert a is b and len(rr.weight_sets) == 1
    assert rr.weights(v, RouteOptions(max_accel_mps2=2.6, signals="expected")) is not a
    o, d = rr.snap(7.4189, 43.7325), rr.snap(7.4300, 43.7460)
    routes, _ = rr.route(o, d, v, RouteOptions(max_accel_mps2=2.47))
    assert routes[0].profile.meta["max_accel_mps2"] == 2.47


def test_a_failed_flight_reaches_every_waiter_and_is_not_cached():
    from app.routing.flight import SingleFlight

    flights: SingleFlight[int] = SingleFlight(2)
    started = threading.Event()
    calls = []

    def fails() -> int:
        calls.append(1)
        started.set()
        time.sleep(0.2)
        msg = "negative cycle"
        raise ValueError(msg)

    errors = []

    def ask() -> None:
        try:
            flights.get("k", fails)
        except ValueError as exc:
            errors.append(str(exc))

    threads = [threading.Thread(target=ask) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == ["negative cycle"] * 4 and len(calls) == 1
    assert "k" not in flights
    assert flights.get("k", lambda: 7) == 7  # tried again, and kept
    flights.get("a", lambda: 1)
    flights.get("b", lambda: 2)  # size 2: "k" is dropped
    assert "k" not in flights and len(flights) == 2


def test_saturated_server_answers_503_with_retry_after_and_probes_still_answer(built_cache):
    """One request computing, none may wait: the others are refused at once with the shape
    and Retry-After, on connections that stay usable. Six requests are sent at the same
    instant, each with a new weight set (another max_accel: ~0.1-0.3 s of computing), so
    they overlap however fast the machine is."""
    import httpx

    from .conftest import served

    env = {"ECOROUTE_CACHE_DIR": str(built_cache), "ECOROUTE_WARM": "false",
           "ECOROUTE_MAX_CONCURRENCY": "1", "ECOROUTE_MAX_QUEUE": "0"}  # fmt: skip
    body = {"origin": {"lat": 42.5063, "lon": 1.5218},
            "destination": {"lat": 42.5440, "lon": 1.5960}}  # fmt: skip
    n = 6
    with served("--region", "andorra", env=env) as server:
        start = threading.Barrier(n)
        results: list = []

        def ask(i: int) -> None:
            with httpx.Client(base_url=server.url, timeout=120) as client:
                client.get("/health")  # connected before the barrier: only the POSTs race
                start.wait()
                resp = client.post("/route", json={**body, "max_accel": 0.8 + 0.3 * i})
                probe = client.get("/health").status_code  # same connection
                results.append((resp, probe))

        threads = [threading.Thread(target=ask, args=(i,)) for i in range(n)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(120)
    assert len(results) == n
    busy = [(r, p) for r, p in results if r.status_code == 503]
    assert busy and any(r.status_code == 200 for r, _ in results)
    assert all(r.status_code in (200, 503) for r, _ in results)
    for resp, probe in busy:
        assert _one_error(resp, 503, []).startswith("the server is busy")
        assert resp.headers["retry-after"] == "1"
        assert probe == 200


# ---------------------------------------------------------------------- the driver option
MAX_ACCEL_ENDPOINTS = (
    ("post", "/route", "body", ROUTE),
    ("post", "/route/evaluate", "body", {"nodes": [1, 2]}),
    ("post", "/synthesize", "body", {"segments": [{"length_m": 100, "speed_kph": 50}]}),
    ("get", "/edges", "query", {"region": "monaco", "bbox": "7.42,43.73,7.43,43.74",
                                "vehicle": "leaf-2013"}),
    ("get", "/edges/1/2/energy", "query", {"region": "monaco"}),
)  # fmt: skip


@pytest.mark.parametrize(("method", "path", "where", "base"), MAX_ACCEL_ENDPOINTS,
                         ids=[p for _, p, _, _ in MAX_ACCEL_ENDPOINTS])  # fmt: skip
@pytest.mark.parametrize("bad", [0.29, 6.01, "fast", float("inf")])
def test_max_accel_out_of_its_bounds_is_a_422_naming_it_at_every_endpoint(
    monaco, method, path, where, base, bad
):
    """MaxAccel's bounds (0.3-6 m/s², app/synthesis/driver.py) at every endpoint that takes
    the option, refused before any work in the one error shape."""
    c = _client(monaco)
    if where == "body":
        body = {**base, "max_accel": bad}
        raw = __import__("json").dumps(body, allow_nan=True)
        resp = c.post(path, content=raw, headers={"content-type": "application/json"})
    else:
        resp = c.get(path, params={**base, "max_accel": bad})
    _one_error(resp, 422, [where, "max_accel"])


def test_max_accel_is_declared_once_with_its_bounds_and_default():
    from app.routing.router import RouteOptions
    from app.synthesis.driver import MaxAccel, MaxAccelError

    assert (MaxAccel.MIN_MPS2, MaxAccel.DEFAULT_MPS2, MaxAccel.MAX_MPS2) == (0.3, 2.5, 6.0)
    assert MaxAccel() == 2.5 and RouteOptions().max_accel_mps2 == MaxAccel()
    # A plain number given to the router's options becomes the type, checked.
    opts = RouteOptions(max_accel_mps2=0.3)
    assert isinstance(opts.max_accel_mps2, MaxAccel) and opts.driver.max_accel_mps2 == 0.3
    for bad in (0.29, 6.01, float("nan")):
        with pytest.raises(MaxAccelError, match="max_accel"):
            RouteOptions(max_accel_mps2=bad)
    assert MaxAccel(2.47).quantized(0.1) == 2.5 and MaxAccel(0.31).quantized(0.1) == 0.3
    c = _client()
    for edge in (0.3, 6.0):  # the bounds themselves are in
        plan = {"segments": [{"length_m": 100, "speed_kph": 50}], "max_accel": edge}
        assert c.post("/synthesize", json=plan).status_code == 200
    # Every endpoint publishes the same contract: a number in m/s², 0.3-6, default 2.5.
    spec = c.get("/openapi.json").json()
    schemas = spec["components"]["schemas"]
    found = []
    for model in ("RouteRequest", "EvaluateRequest", "SynthesizeRequest"):
        found.append(schemas[model]["properties"]["max_accel"])
    for path in ("/edges", "/edges/{u}/{v}/energy"):
        (param,) = [p for p in spec["paths"][path]["get"]["parameters"]
                    if p["name"] == "max_accel"]  # fmt: skip
        found.append({**param["schema"], "default": param["schema"].get("default")})
    for s in found:
        assert (s["type"], s["minimum"], s["maximum"], s["default"]) == ("number", 0.3, 6.0, 2.5)
        assert "m/s²" in s["description"]


# ---------------------------------------------------------------------- the answer
ROUTE_FIELDS = {"region", "vehicle", "signals", "routes", "eco_saving_pct", "time_penalty_pct",
                "eco_fastest_shared_pct", "snap"}  # fmt: skip
ROUTE_OUT_FIELDS = {"rank", "energy_kwh", "energy_full_kwh", "tractive_kwh", "ttt_s",
                    "distance_m", "stops", "eco", "fastest", "pareto", "additive_energy_kwh",
                    "additive_ttt_s", "feasible", "message", "limited_s", "nodes", "edges",
                    "start_offset_m", "end_offset_m", "geometry"}  # fmt: skip
SNAP_FIELDS = {"lat", "lon", "distance_m", "edge", "candidate_edges", "node"}
ADDED_FIELDS = {"fastest", "eco_fastest_edges_apart", "omitted"}
"""Fields added since (issue 21): an answer may carry them beside the published ones."""


def _decimals_at_most(x: float, n: int) -> bool:
    return x == round(x, n)


@pytest.mark.parametrize("k", [1, 3])
def test_route_answer_keeps_its_field_names_and_rounds_its_numbers(monaco, k):
    """The published field names, unchanged; coordinates to 1e-6 degrees, energies to the
    Wh (kWh to 3 decimals), times to 0.1 s, distances to 0.1 m, percentages to 0.01."""
    c = _client(monaco)
    resp = c.post("/route", json={**ROUTE, "k": k})
    assert resp.status_code == 200, resp.text
    body = resp.json()
    assert ROUTE_FIELDS <= set(body) <= ROUTE_FIELDS | ADDED_FIELDS
    assert set(body["fastest"]) == {"rank", "ttt_s", "energy_kwh", "distance_m"}
    assert set(body["snap"]["origin"]) == SNAP_FIELDS
    assert 1 <= len(body["routes"]) <= k
    for key in ("eco_saving_pct", "time_penalty_pct", "eco_fastest_shared_pct"):
        assert _decimals_at_most(body[key], 2), body[key]
    for route in body["routes"]:
        assert set(route) == ROUTE_OUT_FIELDS
        for key in ("energy_kwh", "energy_full_kwh", "tractive_kwh", "additive_energy_kwh"):
            assert _decimals_at_most(route[key], 3), (key, route[key])
        for key in ("ttt_s", "additive_ttt_s", "limited_s", "distance_m"):
            assert _decimals_at_most(route[key], 1), (key, route[key])
        coords = route["geometry"]["coordinates"]
        assert len(coords) >= 2
        assert all(_decimals_at_most(x, 6) for p in coords for x in p)
    # Rounding only: the same route sent back to /route/evaluate with its exact offsets
    # gets the same rounded figures.
    eco = body["routes"][0]
    again = c.post("/route/evaluate", json={"edges": eco["edges"], "region": "monaco",
                                            "start_offset_m": eco["start_offset_m"],
                                            "end_offset_m": eco["end_offset_m"]})  # fmt: skip
    assert again.status_code == 200, again.text
    for key, tol in (("energy_kwh", 1e-3), ("distance_m", 0.1), ("ttt_s", 0.1)):
        assert again.json()[key] == pytest.approx(eco[key], abs=1.01 * tol)


def test_gzip_answer_decodes_to_the_same_json(monaco):
    """Accept-Encoding: gzip gives a gzip body (Content-Length its own size, Vary set) that
    decodes to the bytes of the plain answer; small answers and clients that do not accept
    gzip get plain bytes."""
    import gzip

    c = _client(monaco)
    plain = c.post("/route", json=ROUTE, headers={"accept-encoding": "identity"})
    assert plain.status_code == 200 and "content-encoding" not in plain.headers
    with c.stream("POST", "/route", json=ROUTE, headers={"accept-encoding": "gzip"}) as resp:
        raw = b"".join(resp.iter_raw())
        assert resp.headers["content-encoding"] == "gzip"
        assert int(resp.headers["content-length"]) == len(raw)
        assert "accept-encoding" in resp.headers["vary"].lower()
    assert gzip.decompress(raw) == plain.content
    assert len(raw) < 0.5 * len(plain.content)  # JSON of coordinates: several times smaller
    refused = c.post("/route", json=ROUTE, headers={"accept-encoding": "gzip;q=0"})
    assert "content-encoding" not in refused.headers and refused.content == plain.content
    small = c.get("/health", headers={"accept-encoding": "gzip"})
    assert small.status_code == 200 and "content-encoding" not in small.headers
    # A streamed answer (a 1.8 MB static file, sent in chunks) is compressed as it goes.
    from app.api.docs import ASSETS

    with c.stream("GET", "/docs/assets/swagger-ui-bundle.js",
                  headers={"accept-encoding": "gzip"}) as resp:  # fmt: skip
        raw = b"".join(resp.iter_raw())
        assert resp.headers["content-encoding"] == "gzip"
        assert "content-length" not in resp.headers
    assert gzip.decompress(raw) == (ASSETS / "swagger-ui-bundle.js").read_bytes()


def test_route_answer_says_where_its_time_went(monaco):
    """Server-Timing names the phases of a /route answer, each a duration in ms, and the
    access log carries the same."""
    c = _client(monaco)
    resp = c.post("/route", json=ROUTE, headers={"accept-encoding": "gzip"})
    spans = {}
    for part in resp.headers["server-timing"].split(","):
        name, _, dur = part.strip().partition(";dur=")
        spans[name] = float(dur)
    inside = {"app": ("parse", "handler", "gzip"), "handler": ("snap", "route", "answer", "json"),
              "route": ("weights", "search", "synthesis", "energy", "summary")}  # fmt: skip
    for outer, parts in inside.items():
        for name in parts:
            assert name in spans and spans[name] >= 0.0, (name, spans)
        assert sum(spans[p] for p in parts) <= spans[outer] + 0.05, (outer, spans)
