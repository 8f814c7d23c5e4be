"""The maneuvers of real routes keep the rules of app/routing/guidance.py (docs/guidance.md).

40 Andorra routes between seeded nodes: every type the issue names (depart, turn,
roundabout, merge, fork, arrive) occurs on the real extract's roads, and each occurrence
is what its rule says, checked on the graph itself: a fork has another way ahead within
45° of the approach, a merge is a slip road (``*_link``) joining a road within 60° of
straight, a roundabout step enters a ring, a new name changes the name or the road
number the driver is on.
"""

from __future__ import annotations

import collections
import itertools

import numpy as np
import pytest

from app.energy import load_vehicle
from app.routing import guidance
from app.routing.guidance import FORK_DEG, SLIGHT_DEG, turn_deg
from app.routing.router import RegionRouter, RouteOptions


@pytest.fixture(scope="module")
def routes(andorra, routes_between_random_nodes):
    rr = RegionRouter(andorra)
    found = routes_between_random_nodes(rr, load_vehicle("leaf-2013"), RouteOptions(k=1), 11)
    eco = [next(found)[0] for _ in range(40)]
    return rr, [(ev, guidance.maneuvers(rr, ev)) for ev in eco]


def test_the_named_maneuvers_occur_on_real_roads(routes):
    _, found = routes
    kinds = collections.Counter(m.type for _, ms in found for m in ms)
    for kind in ("depart", "turn", "roundabout", "merge", "fork", "arrive", "new name",
                 "end of road", "on ramp", "continue"):  # fmt: skip
        assert kinds[kind] > 0, f"no {kind!r} in 40 Andorra routes: {kinds}"
    for _, ms in found:
        assert ms[0].type == "depart" and ms[-1].type == "arrive"
        assert all(m.type not in ("depart", "arrive") for m in ms[1:-1])


def test_each_maneuver_is_what_its_rule_says(routes):
    rr, found = routes
    r = rr.region
    ways = guidance._Ways(rr)
    for ev, ms in found:
        road = r.edge_original[np.asarray(ev.edges, dtype=np.int64)]
        by_node = {int(r.edge_u[e]): k for k, e in enumerate(road.tolist()) if k > 0}
        for before, m in itertools.pairwise(ms[:-1]):
            k = by_node[m.node]
            prev, cur = int(road[k - 1]), int(road[k])
            turn = turn_deg(ways.in_bearing(prev), ways.out_bearing(cur))
            if m.type == "fork":
                ahead = [e for e in ways.out_edges(m.node) if e != cur
                         and abs(turn_deg(ways.in_bearing(prev), ways.out_bearing(e))) < FORK_DEG
                         and int(r.edge_v[e]) != int(r.edge_u[prev])]  # fmt: skip
                assert ahead and abs(turn) < FORK_DEG
            elif m.type == "merge":
                assert ways.highway(prev).endswith("_link")
                assert not ways.highway(cur).endswith("_link") and abs(turn) < SLIGHT_DEG
            elif m.type == "roundabout":
                assert r.edge_roundabout[cur] and not r.edge_roundabout[prev] and m.exit >= 1
            elif m.type == "new name":
                assert (m.name, m.ref) != (before.name, before.ref)
