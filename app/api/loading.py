"""Regions on ``app.state``: loaded at start, warmed in the background, refused when damaged.

``app.state.regions`` holds the regions being served, ``app.state.refused`` the ones
that could not be loaded or were found damaged while serving (name → why, also
logged), ``app.state.warm`` the regions whose default weight set is computed (what
``GET /ready`` waits for).
"""

from __future__ import annotations

import fcntl
import logging
import os
import signal
import threading

from fastapi import FastAPI

from app.api import metrics
from app.graph.region import RegionGraph
from app.routing.router import RegionRouter

log = logging.getLogger("ecoroute.regions")

DEFAULT_VEHICLE = "leaf-2013"
"""The weight set warmed at start: the request defaults of ``POST /route``."""


def load_configured_regions(app: FastAPI) -> dict[str, RegionGraph]:
    """Load every configured region; one that fails is refused (logged), not fatal."""
    from app.graph import load_region
    from app.graph.cache import CacheError

    settings = app.state.settings
    loaded = {}
    for name in getattr(settings, "regions", ()):
        try:
            loaded[name] = load_region(
                name,
                cache_dir=getattr(settings, "cache_dir", None),
                data_dir=getattr(settings, "data_dir", None),
                regions_file=getattr(settings, "regions_file", None),
            )
        except (CacheError, OSError, KeyError, ValueError) as exc:
            refuse(app, name, str(exc.args[0] if exc.args else exc))
    return loaded


def refuse(app: FastAPI, name: str, reason: str) -> None:
    """Stop serving region ``name`` and say why (state, log, metric)."""
    state = app.state
    with _lock(app):
        if name in state.refused:
            return
        state.refused[name] = reason
        getattr(state, "regions", {}).pop(name, None)
        state.routers.pop(name, None)
    metrics.REGIONS_REFUSED.labels(region=name).inc()
    log.error("region refused", extra={"region": name, "reason": reason})


def check_intact(app: FastAPI, region: RegionGraph) -> bool:
    """False (and the region refused) when its cache files changed under the server."""
    files = getattr(region, "cache_files", None)
    damage = files.damage() if files is not None else None
    if damage is None:
        return True
    refuse(app, region.name, f"{damage}: the cache was damaged while being served")
    return False


def watch_caches(app: FastAPI) -> bool:
    """Have the kernel signal (dnotify, SIGIO) any change in the served regions' cache
    folders, so that :func:`check_all` re-reads the files' sizes only after one.

    An ``fstat`` per array is cheap on a plain kernel but can cost tens of µs in a
    container or VM (docs/latency_breakdown.md); with the watch the check costs nothing
    until a file changes. Only the main thread may set a signal handler: elsewhere (a
    test client's thread) nothing is watched and every request checks.
    """
    state = app.state
    state.cache_dirty = True
    state.cache_watched = False
    if threading.current_thread() is not threading.main_thread():
        return False
    try:
        previous = signal.getsignal(signal.SIGIO)

        def on_change(signum, frame) -> None:
            state.cache_dirty = True
            if callable(previous):
                previous(signum, frame)

        signal.signal(signal.SIGIO, on_change)
        fds = []
        flags = fcntl.DN_MODIFY | fcntl.DN_ATTRIB | fcntl.DN_DELETE | fcntl.DN_RENAME
        for region in state.regions.values():
            files = getattr(region, "cache_files", None)
            if files is not None:
                fd = os.open(files.directory, os.O_RDONLY | os.O_CLOEXEC)
                fcntl.fcntl(fd, fcntl.F_NOTIFY, flags | fcntl.DN_MULTISHOT)
                fds.append(fd)
    except (OSError, ValueError, AttributeError) as exc:  # no dnotify here: check always
        log.info("cache folders not watched", extra={"reason": str(exc)})
        return False
    state.cache_watch_fds = fds
    state.cache_watched = True
    return True


def check_all(app: FastAPI) -> None:
    """:func:`check_intact` for every served region, unless the watch saw no change."""
    state = app.state
    if getattr(state, "cache_watched", False) and not state.cache_dirty:
        return
    state.cache_dirty = False  # before the checks: a change during them sets it again
    for region in list(getattr(state, "regions", {}).values()):
        check_intact(app, region)


def start_warming(app: FastAPI) -> threading.Thread | None:
    """Compute each loaded region's default weight set on a background thread."""
    if not getattr(app.state.settings, "warm", False):
        return None
    thread = threading.Thread(target=_warm, args=(app,), name="warm-weights", daemon=True)
    thread.start()
    return thread


def _warm(app: FastAPI) -> None:
    from app.energy import load_vehicle
    from app.routing.router import RouteOptions

    vehicle = load_vehicle(DEFAULT_VEHICLE)
    options = RouteOptions(signals="expected", p_red=0.5)  # the default driver (MaxAccel)
    for name, region in list(app.state.regions.items()):
        try:
            router_of(app, region).weights(vehicle, options)
            app.state.warm[name] = True
        except Exception as exc:  # logged and shown by /ready; the server goes on
            log.exception("warming region failed", extra={"region": name})
            app.state.warm_errors[name] = f"{type(exc).__name__}: {exc}"


def _lock(app: FastAPI) -> threading.Lock:
    return app.state.routers_lock


def router_of(app: FastAPI, region: RegionGraph) -> RegionRouter:
    """The routing state of ``region`` (turn graph, snapping index, weight cache),
    built on first use and kept on ``app.state.routers``."""
    state = app.state
    with state.routers_lock:
        rr = state.routers.get(region.name)
        if rr is None or rr.source is not region:
            rr = RegionRouter(region)
            rr.weight_sets.observer = metrics.weights_observer(region.name)
            state.routers[region.name] = rr
    return rr
