"""Where one request's time goes: named spans, summed per request.

The HTTP layer opens a record per request (:func:`record`); the handler and the router
time their phases with :func:`span` (snapping, weights, search, synthesis, ...). The
record is a context variable, like :mod:`app.deadline`'s budget: it follows the request
into the worker thread of a synchronous endpoint, and without one (library and
command-line use) :func:`span` only runs its block. The service sends a request's spans
back in its ``Server-Timing`` header (:func:`server_timing`) and writes them to its
access log::

    with timing.span("search"):
        ...
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar


class Spans(dict[str, float]):
    """Seconds per span name, and when the record started (``t0``, ``perf_counter``)."""

    def __init__(self) -> None:
        super().__init__()
        self.t0 = time.perf_counter()


_current: ContextVar[Spans | None] = ContextVar("ecoroute_timings", default=None)


@contextmanager
def record(spans: Spans | None = None) -> Iterator[Spans]:
    """Collect the spans of the block's work (into ``spans``, default a new record):
    seconds per span name, filled in as the spans end (a span run several times adds
    up)."""
    spans = Spans() if spans is None else spans
    token = _current.set(spans)
    try:
        yield spans
    finally:
        _current.reset(token)


def current() -> Spans | None:
    """The spans being collected for the current request (None outside :func:`record`)."""
    return _current.get()


def add(name: str, seconds: float) -> None:
    """Add ``seconds`` to span ``name`` of the current record (none: nothing)."""
    spans = _current.get()
    if spans is not None:
        spans[name] = spans.get(name, 0.0) + seconds


def lap(name: str) -> None:
    """Span ``name`` is the time since the record started that no span holds yet (the
    handler's first call: reading and validating the request)."""
    spans = _current.get()
    if spans is not None:
        spans[name] = spans.get(name, 0.0) + max(
            time.perf_counter() - spans.t0 - sum(spans.values()), 0.0
        )


@contextmanager
def span(name: str) -> Iterator[None]:
    """Time the block into span ``name`` of the current record (none: not timed)."""
    spans = _current.get()
    if spans is None:
        yield
        return
    t0 = time.perf_counter()
    try:
        yield
    finally:
        spans[name] = spans.get(name, 0.0) + time.perf_counter() - t0


def server_timing(spans: dict[str, float]) -> str:
    """The ``Server-Timing`` header value of ``spans`` (durations in ms, 0.01 ms)."""
    return ", ".join(f"{name};dur={1e3 * s:.2f}" for name, s in spans.items())
