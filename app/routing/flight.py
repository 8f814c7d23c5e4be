"""A small LRU cache whose misses are computed once while concurrent callers wait.

A region's weight set takes about a second to compute; sixteen requests for the same
new setting used to compute it sixteen times over. Here the first caller starts one
computation (a *flight*) on its own thread and every caller, the first included, waits
for its result, each no longer than its own time budget (:mod:`app.deadline`). A caller
that gives up does not stop the flight: its result is cached for the next request.
``max_builds`` bounds how many different keys are computed at once; the others queue.
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Hashable
from concurrent.futures import Future
from concurrent.futures import TimeoutError as FutureTimeout
from typing import Generic, TypeVar

from app import deadline

V = TypeVar("V")

Observer = Callable[[str, float], None]
"""Called with ``("hit" | "wait" | "build" | "error", seconds)`` (seconds: build time)."""


class SingleFlight(Generic[V]):
    """Keep up to ``size`` results by key; compute each missing key once.

    Parameters
    ----------
    size
        Results kept (least recently used dropped first).
    max_builds
        Computations running at once (others wait for a slot, on their own thread).
    name
        Thread name prefix (shows in tracebacks and py-spy).
    """

    def __init__(self, size: int, *, max_builds: int = 1, name: str = "flight") -> None:
        if size < 1 or max_builds < 1:
            msg = f"size and max_builds must be >= 1, got {size} and {max_builds}"
            raise ValueError(msg)
        self.size = size
        self.name = name
        self.observer: Observer | None = None
        self._done: OrderedDict[Hashable, V] = OrderedDict()
        self._flights: dict[Hashable, Future[V]] = {}
        self._lock = threading.Lock()
        self._builds = threading.Semaphore(max_builds)

    def __len__(self) -> int:
        return len(self._done)

    def __contains__(self, key: Hashable) -> bool:
        return key in self._done

    def peek(self, key: Hashable) -> V | None:
        """The cached result of ``key``, or None (no computation started)."""
        with self._lock:
            return self._done.get(key)

    def get(self, key: Hashable, compute: Callable[[], V]) -> V:
        """The result for ``key``: cached, or joined, or computed by a new flight.

        Raises whatever ``compute`` raised (to every waiter; nothing is cached), or
        :class:`~app.deadline.DeadlineExceeded` when the caller's budget runs out first.
        """
        with self._lock:
            if key in self._done:
                self._done.move_to_end(key)
                self._observe("hit", 0.0)
                return self._done[key]
            flight = self._flights.get(key)
            joined = flight is not None
            if flight is None:
                flight = Future()
                self._flights[key] = flight
                threading.Thread(
                    target=self._fly, args=(key, compute, flight), name=f"{self.name}-build",
                    daemon=True,
                ).start()  # fmt: skip
        if joined:
            self._observe("wait", 0.0)
        return self._wait(flight)

    def _wait(self, flight: Future[V]) -> V:
        # Waits in short slices so that the budget is re-read (it may be None: no limit).
        while True:
            left = deadline.remaining_s()
            try:
                return flight.result(timeout=None if left is None else max(left, 0.0) + 1e-3)
            except FutureTimeout:
                deadline.check("waiting for a weight set")

    def _fly(self, key: Hashable, compute: Callable[[], V], flight: Future[V]) -> None:
        with self._builds:
            t0 = time.perf_counter()
            try:
                value = compute()
            except BaseException as exc:
                with self._lock:
                    del self._flights[key]
                self._observe("error", time.perf_counter() - t0)
                flight.set_exception(exc)
                return
            with self._lock:
                self._done[key] = value
                while len(self._done) > self.size:
                    self._done.popitem(last=False)
                del self._flights[key]
            self._observe("build", time.perf_counter() - t0)
            flight.set_result(value)

    def _observe(self, event: str, seconds: float) -> None:
        if self.observer is not None:
            self.observer(event, seconds)
