"""Structured logs: one JSON object per line on stderr, for the ``ecoroute`` loggers.

The access log (logger ``ecoroute.access``) has one line per request with its
``request_id`` (the ``X-Request-ID`` the client sent, or a new one, echoed in the
response), method, path, route, status, duration and size; errors and the start-up
line (the effective settings) use the same format.
"""

from __future__ import annotations

import json
import logging
import sys
import time
from typing import Any

_STANDARD = set(vars(logging.LogRecord("", 0, "", 0, "", (), None))) | {"message", "asctime"}


class JsonFormatter(logging.Formatter):
    """A log record as one JSON line: time, level, logger, msg, then its ``extra`` fields."""

    def format(self, record: logging.LogRecord) -> str:
        out: dict[str, Any] = {
            "ts": time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(record.created))
            + f".{int(record.msecs):03d}Z",
            "level": record.levelname.lower(),
            "logger": record.name,
            "msg": record.getMessage(),
        }
        for key, value in vars(record).items():
            if key not in _STANDARD and not key.startswith("_"):
                out[key] = value
        if record.exc_info:
            out["exc"] = self.formatException(record.exc_info)
        return json.dumps(out, default=str, ensure_ascii=False)


def configure(level: str = "info") -> None:
    """Send the ``ecoroute`` loggers to stderr as JSON lines (once per process)."""
    root = logging.getLogger("ecoroute")
    root.setLevel(level.upper() if isinstance(level, str) else level)
    if not any(getattr(h, "_ecoroute", False) for h in root.handlers):
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(JsonFormatter())
        handler._ecoroute = True  # type: ignore[attr-defined]
        root.addHandler(handler)
        root.propagate = False
