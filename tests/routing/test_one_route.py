"""k = 1 does only the work one route needs, and finds the same eco route as k = 3.

``RegionRouter.route`` with k = 1 searches the exact energy and time optima and the
shortest path (``ONE_ROUTE_PLAN``), with no via pool and no deviation rounds; on 200
seeded Andorra pairs its eco route was never more than 0.29 % above k = 3's
(docs/latency_breakdown.md, on the 2013 extract). Here: seeded Monaco and Andorra pairs,
2013 and 2021 (on the 2021 pairs here: 0 of 12 more than 0.5 % above, largest 0.057 %;
2 of 12 and 6.46 % before the fix of docs/cost_model.md, issue 19).
"""

from __future__ import annotations

import numpy as np
import pytest

from app.energy import load_vehicle
from app.routing.router import SAVING_FLOOR_J, RegionRouter, RouteNotFoundError, RouteOptions


def _pairs(rr: RegionRouter, seed: int, n: int):
    region = rr.region
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        a, b = rng.integers(region.n_nodes, size=2)
        o = rr.snap(float(region.node_lon[a]) + 1e-4, float(region.node_lat[a]))
        d = rr.snap(float(region.node_lon[b]) + 1e-4, float(region.node_lat[b]))
        out.append((o, d))
    return out


@pytest.mark.parametrize("name", ["monaco", "andorra_2013", "andorra"])
def test_k1_finds_k3s_eco_route_with_far_fewer_candidates(request, name):
    rr = RegionRouter(request.getfixturevalue(name))
    vehicle = load_vehicle("leaf-2013")
    counted: list[int] = []
    evaluate_paths = rr.evaluate_paths

    def counting(paths, *a, **kw):
        counted.append(len(paths))
        return evaluate_paths(paths, *a, **kw)

    rr.evaluate_paths = counting
    n_k1 = n_k3 = answered = 0
    for o, d in _pairs(rr, seed=18, n=12):
        got = {}
        for k in (1, 3):
            counted.clear()
            try:
                routes, summary = rr.route(o, d, vehicle, RouteOptions(k=k, signals="expected"))
            except RouteNotFoundError:
                break
            got[k] = (routes, summary, sum(counted))
        if len(got) < 2:
            continue
        answered += 1
        (one,), s1, c1 = got[1]
        routes3, s3, c3 = got[3]
        n_k1, n_k3 = n_k1 + c1, n_k3 + c3
        assert one.flags["eco"] and set(s1) == set(s3)
        # The eco route of k = 3 is the least energy of its pool: k = 1's may only be worse
        # where k = 3's deviations found better, and then by less than 0.5 %.
        e3 = routes3[0].energy_j
        assert one.energy_j <= e3 + 0.005 * max(abs(e3), SAVING_FLOOR_J), (one.energy_j, e3)
        # The summary compares it with the fastest route k = 1 evaluated (never slower than
        # the eco route by the definition of fastest).
        assert s1["time_penalty_pct"] >= 0.0
    assert answered >= 8
    # Candidates re-synthesized: k = 1 a third of k = 3's or fewer (3 against ~15-30).
    assert n_k1 <= n_k3 / 3, (n_k1, n_k3)
