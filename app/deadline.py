"""A time budget for the work of one request, checked cooperatively.

The HTTP layer opens a budget per request (:func:`budget`); the long loops of the
router and the synthesis call :func:`check` between their steps, which raises
:class:`DeadlineExceeded` once the budget is spent, so the computation really stops
instead of running on after the client was answered. The budget is a context variable:
it follows the request into the worker thread that runs a synchronous endpoint, and it
is absent (never raises) for library and command-line use.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

_deadline: ContextVar[float | None] = ContextVar("ecoroute_deadline", default=None)


class DeadlineExceeded(TimeoutError):
    """The request's time budget ran out; ``budget_s`` is how long it was."""

    def __init__(self, budget_s: float, where: str = "") -> None:
        at = f" while {where}" if where else ""
        super().__init__(f"the request's time budget of {budget_s:g} s ran out{at}")
        self.budget_s = budget_s
        self.where = where


_budget_s: ContextVar[float] = ContextVar("ecoroute_budget_s", default=0.0)


@contextmanager
def budget(seconds: float | None, *, of_s: float | None = None) -> Iterator[None]:
    """Run the block under a budget of ``seconds`` (None: unbounded); ``of_s`` is the
    whole budget the message names, when part of it was spent before (in a queue)."""
    if seconds is None:
        yield
        return
    t1 = _deadline.set(time.monotonic() + seconds)
    t2 = _budget_s.set(seconds if of_s is None else of_s)
    try:
        yield
    finally:
        _deadline.reset(t1)
        _budget_s.reset(t2)


def remaining_s() -> float | None:
    """Seconds left in the current budget (None when there is none; may be negative)."""
    d = _deadline.get()
    return None if d is None else d - time.monotonic()


def check(where: str = "") -> None:
    """Raise :class:`DeadlineExceeded` if the current budget is spent."""
    d = _deadline.get()
    if d is not None and time.monotonic() > d:
        raise DeadlineExceeded(_budget_s.get(), where)
