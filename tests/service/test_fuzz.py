"""Every endpoint fuzzed against the service's own OpenAPI schema (schemathesis).

Inputs are generated from the schema, valid and invalid (negative testing), and every
answer is checked: never a 5xx, status codes, content types and bodies as the schema
documents them, and invalid input refused with a 4xx. Positive-data acceptance is not
asked: a schema-valid request can still be a 404 (a point off the network) or a 422
(a dwell without a stop), by design.

(schemathesis's pytest plugin reads a private attribute pytest 9 no longer has, so the
operations are parametrized here and each runs its own hypothesis test.)
"""

from __future__ import annotations

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis import GenerationMode
from schemathesis.specs.openapi import checks as oa

from app.main import create_app
from app.settings import Settings

MAX_EXAMPLES = 20
"""Per endpoint and generation mode: ~1 min for the whole fuzz on this 2-core machine."""
CHECKS = [
    schemathesis.checks.not_a_server_error,
    oa.status_code_conformance,
    oa.content_type_conformance,
    oa.response_schema_conformance,
    oa.response_headers_conformance,
    oa.negative_data_rejection,
]


def _settings(**kw) -> Settings:
    return Settings(warm=False, access_log=False, request_timeout_s=10.0,
                    max_response_bytes=4 << 20, **kw)  # fmt: skip


def _operations() -> list[tuple[str, str, GenerationMode]]:
    """(method, path, mode) of every operation; negative only for those with inputs."""
    schema = schemathesis.openapi.from_asgi("/openapi.json", create_app(_settings()))
    out = []
    for result in schema.get_all_operations():
        op = result.ok()
        out.append((op.method.upper(), op.path, GenerationMode.POSITIVE))
        if list(op.iter_parameters()) or list(op.body):
            out.append((op.method.upper(), op.path, GenerationMode.NEGATIVE))
    return out


OPERATIONS = _operations()


@pytest.fixture(scope="module")
def api_schema(monaco):
    app = create_app(_settings())
    app.state.regions = {"monaco": monaco}
    return schemathesis.openapi.from_asgi("/openapi.json", app)


def test_every_endpoint_is_fuzzed():
    paths = {p for _, p, _ in OPERATIONS}
    for path in ("/route", "/route/evaluate", "/synthesize", "/energy", "/edges", "/ready"):
        assert path in paths


@pytest.mark.parametrize(
    ("method", "path", "mode"), OPERATIONS, ids=[f"{m} {p} {g.value}" for m, p, g in OPERATIONS]
)
def test_no_5xx_and_answers_match_the_schema(api_schema, method, path, mode):
    operation = api_schema[path][method]

    @given(case=operation.as_strategy(generation_mode=mode))
    @settings(max_examples=MAX_EXAMPLES, deadline=None, derandomize=True,
              suppress_health_check=list(HealthCheck), database=None)  # fmt: skip
    def run(case):
        case.call_and_validate(checks=CHECKS)

    run()


def test_successful_answers_match_the_schema(api_schema):
    """The 200s the fuzz rarely reaches (random points are off Monaco's network)."""
    route = api_schema["/route"]["POST"].Case(body={
        "origin": {"lat": 43.7325, "lon": 7.4189}, "destination": {"lat": 43.7460, "lon": 7.4300},
        "k": 3, "profile": True,
    })  # fmt: skip
    resp = route.call_and_validate(checks=CHECKS)
    assert resp.status_code == 200
    first = resp.json()["routes"][0]
    evaluate = api_schema["/route/evaluate"]["POST"].Case(body={"nodes": first["nodes"]})
    assert evaluate.call_and_validate(checks=CHECKS).status_code == 200
    u, v = first["nodes"][1:3]
    edge = api_schema["/edges/{u}/{v}/energy"]["GET"].Case(
        path_parameters={"u": u, "v": v}, query={"region": "monaco"}
    )
    assert edge.call_and_validate(checks=CHECKS).status_code == 200
    edges = api_schema["/edges"]["GET"].Case(
        query={"region": "monaco", "bbox": "7.42,43.73,7.43,43.74", "vehicle": "leaf-2013"}
    )
    assert edges.call_and_validate(checks=CHECKS).status_code == 200
