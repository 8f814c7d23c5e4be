"""A router routes at most ROUTES_AT_ONCE requests at a time; the others wait their turn
(each route holds its own working arrays: a worker's memory under load is bounded by the
slots, not by the server's thread pool)."""

from __future__ import annotations

import threading
import time

import numpy as np

from app.energy import load_vehicle
from app.routing.router import RegionRouter, RouteOptions


def test_routes_beyond_the_slots_wait(andorra):
    rr = RegionRouter(andorra)
    rr._route_slots = threading.BoundedSemaphore(2)
    veh, options = load_vehicle("leaf-2013"), RouteOptions(k=1)
    r = rr.region
    rng = np.random.default_rng(11)
    pairs = []
    while len(pairs) < 8:
        a, b = rng.integers(r.n_nodes, size=2)
        o = rr.snap(float(r.node_lon[a]), float(r.node_lat[a]))
        d = rr.snap(float(r.node_lon[b]), float(r.node_lat[b]))
        if a != b and o.start_edges and d.end_edges:
            pairs.append((o, d))
    rr.route(*pairs[0], veh, options)  # the weight set, outside the count

    inside, most, lock = [0], [0], threading.Lock()
    real = rr._route

    def counted(*args, **kw):
        with lock:
            inside[0] += 1
            most[0] = max(most[0], inside[0])
        try:
            time.sleep(0.02)  # long enough for the other threads to arrive
            return real(*args, **kw)
        finally:
            with lock:
                inside[0] -= 1

    rr._route = counted
    answers: list = [None] * len(pairs)

    def one(i):
        answers[i] = rr.route(*pairs[i], veh, options)[0][0].energy_j

    threads = [threading.Thread(target=one, args=(i,)) for i in range(len(pairs))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert most[0] == 2  # the two slots were both used, and never more
    assert all(a is not None for a in answers)
