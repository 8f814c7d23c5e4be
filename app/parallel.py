"""Independent parts of one computation run side by side on threads.

A new weight set's heavy parts are compiled kernels that release the GIL, and split into
parts that write nothing in common (:mod:`app.routing.weights`); on a machine with
several cores they run on a pool of one thread per core. Each use names its own pool, so
that one use's thousand parts never queue in front of another's. ``concurrent.futures``
is the engine: this module keeps the pools and carries the caller's context (its
deadline and timing spans) into the threads. (A route's re-synthesis, mostly numpy
passes over a few thousand samples, was slower split in two: docs/cost_model.md.)
"""

from __future__ import annotations

import contextvars
import os
import threading
from collections.abc import Callable, Iterable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import TypeVar

T = TypeVar("T")
R = TypeVar("R")

THREADS = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
"""Threads per pool: the cores this process may run on."""

_pools: dict[str, ThreadPoolExecutor] = {}
_lock = threading.Lock()


def _pool(name: str) -> ThreadPoolExecutor:
    with _lock:
        if name not in _pools:
            _pools[name] = ThreadPoolExecutor(THREADS, thread_name_prefix=name)
        return _pools[name]


def run_all(task: Callable[[T], R], items: Iterable[T], *, pool: str) -> list[R]:
    """``[task(item) for item in items]``, on the pool ``pool`` when there are several
    items and cores (in order; the first exception is raised once all have ended)."""
    items = list(items)
    if len(items) < 2 or THREADS < 2:
        return [task(it) for it in items]
    ex = _pool(pool)
    futures: list[Future] = []
    for it in items:
        try:
            futures.append(ex.submit(contextvars.copy_context().run, task, it))
        except RuntimeError:  # the interpreter is exiting (a daemon thread's late work)
            done: Future = Future()
            try:
                done.set_result(task(it))
            except Exception as exc:  # raised below, as the pool would raise it
                done.set_exception(exc)
            futures.append(done)
    for f in futures:  # every part ends before any error leaves (no part writes on after)
        f.exception()
    return [f.result() for f in futures]
