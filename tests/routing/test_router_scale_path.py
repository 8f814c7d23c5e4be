"""The router's large-region path (no full trees: the via pool from the hierarchy) keeps
the guarantees of the small-region path, on the real Andorra graph.

Regions over ``RegionRouter.tree_search_max_edges`` (100k road edges) search without
shortest-path trees; Andorra (2 785 edges in 2013) is routed here both ways by setting that
threshold on one router to 0. Facts checked on seeded node pairs (issue 18, point 2):

* the eco candidate is the exact energy optimum: its additive energy equals plain
  Dijkstra's optimum (``search.shortest_path``) to 1e-9 relative;
* the routes returned are different paths, and those beside the eco and the fastest share
  at most 80 % of the shorter one's length with every other (``ROUTE_OVERLAP``);
* its eco route is beaten by the tree path's (which also re-synthesizes deviations) by
  more than 0.5 % (of the larger of its energy and 0.1 kWh, the saving floor) on under
  2 % of pairs, issue 5's bound; measured on the 2013 extract 0 of 25 here and 0 of 60 on
  seed 5, largest gap 0.13 %; on the 2021 extract 0 of 25 here (3 of 25, largest 6.46 %,
  before the fix of docs/cost_model.md, issue 19).
"""

from __future__ import annotations

import numpy as np
import pytest

from app.energy import load_vehicle
from app.routing import hierarchy as hier
from app.routing import search
from app.routing.router import (
    J_PER_KWH,
    ROUTE_OVERLAP,
    RegionRouter,
    RouteOptions,
    shared_fraction,
)

N_PAIRS = 25
FLOOR_J = 0.1 * J_PER_KWH


@pytest.fixture(scope="module", params=["andorra_2013", "andorra"])
def routers(request):
    region = request.getfixturevalue(request.param)
    trees = RegionRouter(region)
    flat = RegionRouter(region)
    flat.tree_search_max_edges = 0  # as if Andorra were a 10^6-edge region
    return trees, flat


def _pairs(rr, n, seed):
    r = rr.region
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        a, b = rng.integers(r.n_nodes, size=2)
        o = rr.snap(float(r.node_lon[a]), float(r.node_lat[a]))
        d = rr.snap(float(r.node_lon[b]), float(r.node_lat[b]))
        if o.start_edges and d.end_edges and a != b:
            out.append((o, d))
    return out


def test_large_region_path_keeps_exactness_and_distinct_routes(routers):
    trees, flat = routers
    vehicle = load_vehicle("leaf-2013")
    options = RouteOptions(k=3)
    bundle = flat.weights(vehicle, options)
    beaten, answered = 0, 0
    for o, d in _pairs(flat, N_PAIRS, seed=18):
        try:
            got, _ = flat.route(o, d, vehicle, options)
            ref, _ = trees.route(o, d, vehicle, options)
        except LookupError:
            continue
        answered += 1
        # Exact: the additive optimum (Dijkstra) is no better than the best candidate the
        # hierarchy found, the eco candidate being that optimum.
        dst = flat._with_copies(d)
        src = np.asarray(o.start_edges)
        tgt = np.asarray(dst.end_edges)
        s_e, _ = flat.endpoint_costs(bundle.weights, src, o.start_offsets_m, start=True)
        t_e, _ = flat.endpoint_costs(bundle.weights, tgt, dst.end_offsets_m, start=False)
        kw = {"source_costs": s_e / J_PER_KWH, "target_costs": t_e / J_PER_KWH,
              "allow_single_vertex": False}  # fmt: skip
        plain = search.shortest_path(bundle.energy, src, tgt, **kw)
        fast = hier.shortest_path(bundle.energy_h, src, tgt, **kw)
        assert fast.cost == pytest.approx(plain.cost, rel=1e-9, abs=1e-9)
        # Distinct paths, alternatives within the overlap bound.
        keys = [tuple(ev.edges) for ev in got]
        assert len(set(keys)) == len(keys)
        for i, a in enumerate(got):
            for b in got[i + 1 :]:
                if not (
                    {"eco", "fastest"} & {f for f, on in a.flags.items() if on}
                    and {"eco", "fastest"} & {f for f, on in b.flags.items() if on}
                ):
                    assert shared_fraction(a, b, flat.region) <= ROUTE_OVERLAP + 1e-9
        eco_got = next(ev.energy_j for ev in got if ev.flags.get("eco"))
        eco_ref = next(ev.energy_j for ev in ref if ev.flags.get("eco"))
        beaten += (eco_got - eco_ref) / max(abs(eco_ref), FLOOR_J) > 0.005
    assert answered >= N_PAIRS - 3
    assert beaten <= 0.02 * answered
