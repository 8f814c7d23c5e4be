"""Prometheus metrics (``GET /metrics``), with prometheus-client.

With several worker processes (``ecoroute serve --workers N``) the command line sets
``PROMETHEUS_MULTIPROC_DIR`` before any worker starts; every worker then writes its
samples there and a scrape of any worker reports the sum over all of them.
"""

from __future__ import annotations

import os

from prometheus_client import (
    CONTENT_TYPE_LATEST,
    CollectorRegistry,
    Counter,
    Gauge,
    Histogram,
    generate_latest,
)
from prometheus_client import multiprocess as _multiprocess

MULTIPROC_VAR = "PROMETHEUS_MULTIPROC_DIR"
_LATENCY_BUCKETS_S = (0.005, 0.01, 0.02, 0.035, 0.05, 0.075, 0.1, 0.2, 0.5, 1, 2, 5, 10, 30, 60)

REQUESTS = Counter(
    "ecoroute_requests", "HTTP requests answered", ["method", "route", "status"]
)  # fmt: skip
LATENCY = Histogram(
    "ecoroute_request_duration_seconds",
    "time from the request's arrival to its answer",
    ["route"],
    buckets=_LATENCY_BUCKETS_S,
)
IN_PROGRESS = Gauge(
    "ecoroute_requests_in_progress", "requests being computed", multiprocess_mode="livesum"
)
REJECTED = Counter(
    "ecoroute_requests_rejected",
    "requests refused by a limit (body_too_large, saturated, timeout, response_too_large)",
    ["reason"],
)
WEIGHT_SETS = Counter(
    "ecoroute_weight_sets",
    "weight-set look-ups: hit (cached), wait (joined a computation), build, error",
    ["region", "event"],
)
WEIGHT_BUILD = Histogram(
    "ecoroute_weight_build_seconds",
    "time to compute one weight set",
    ["region"],
    buckets=(0.1, 0.25, 0.5, 1, 2, 5, 10, 30, 60, 120),
)
REGIONS_REFUSED = Counter(
    "ecoroute_regions_refused", "regions refused at load or while serving", ["region"]
)


def weights_observer(region: str):
    """The :class:`~app.routing.flight.SingleFlight` observer that counts into these metrics."""

    def observe(event: str, seconds: float) -> None:
        WEIGHT_SETS.labels(region=region, event=event).inc()
        if event == "build":
            WEIGHT_BUILD.labels(region=region).observe(seconds)

    return observe


def render() -> tuple[bytes, str]:
    """The exposition text (summed over the workers when there are several)."""
    if os.environ.get(MULTIPROC_VAR):
        registry = CollectorRegistry()
        _multiprocess.MultiProcessCollector(registry)
        return generate_latest(registry), CONTENT_TYPE_LATEST
    from prometheus_client import REGISTRY

    return generate_latest(REGISTRY), CONTENT_TYPE_LATEST
