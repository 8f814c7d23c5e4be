"""Additive weights against end-to-end re-synthesis of the routes they return (issue 5).

Issue 5's target: the median |additive − re-synthesized| / max(|re-synthesized|,
0.1 kWh) of the returned routes (k = 3, signals red) under 2 %. Expected numbers,
measured on the real graphs for the first 60 routes returned for the seeded
node-to-node pairs below: Monaco
1.89 % (3.26 % with the earlier sustainable speeds and transitions clamped to their
edge or forced chain), Andorra 0.91 % (1.80 %); the limits sit between the two. On
the benchmark's 100 snapped pairs (300 routes): Monaco 1.56 % (3.36 %), Andorra
0.98 % (1.55 %). The travel time is within ~0.3–0.7 % (4–7 % before). Andorra's figures
are the 2013 extract's; the test runs on the 2021 default, within the same limit.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.energy import load_vehicle
from app.routing.planner import RegionRouter, RouteOptions


@pytest.mark.parametrize(("name", "limit"), [("monaco", 0.0225), ("andorra", 0.013)])
def test_additive_energy_of_returned_routes_is_close_to_their_synthesis(
    request, routes_between_random_nodes, name, limit
):
    """Limits a little above the measured medians (module docstring): they fail with the
    earlier weights; the 2 % target itself is the benchmark's, over its 300 routes."""
    region = request.getfixturevalue(name)
    rr = RegionRouter(region)
    veh = load_vehicle("leaf-2013")
    opt = RouteOptions(k=3, signals="red")
    err, terr = [], []
    for routes in routes_between_random_nodes(rr, veh, opt, seed=7):
        if len(err) >= 60:
            break
        for ev in routes:
            if ev.additive_energy_j is not None and np.isfinite(ev.additive_energy_j):
                err.append((ev.additive_energy_j - ev.energy_j) / max(abs(ev.energy_j), 3.6e5))
                terr.append((ev.additive_time_s - ev.ttt_s) / ev.ttt_s)
    err, terr = np.abs(err), np.abs(terr)
    assert np.median(err) < limit, np.median(err)
    assert np.median(terr) < 0.02, np.median(terr)
