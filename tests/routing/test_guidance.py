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


def test_every_junction_passed_is_an_intersection(routes):
    """OSRM lists, after each step's maneuver, every junction passed before the next one.
    On the 40 routes: each route node with three or more neighbouring nodes (the graph's
    own edges, counted without the guidance code) is the node of a maneuver or of one
    crossing of the step it lies in; each crossing lists its roads once, sorted, with the
    road in and out at the route's own bearings and the way out enterable; a road the
    turn graph forbids (a turn restriction) is not."""
    rr, found = routes
    r = rr.region
    ways = guidance._Ways(rr)
    vehicle = load_vehicle("leaf-2013")
    u, v = np.asarray(r.edge_u), np.asarray(r.edge_v)
    restricted = 0
    for ev, _ in found:
        steps = guidance.route_steps(rr, ev, vehicle)
        road = r.edge_original[np.asarray(ev.edges, dtype=np.int64)].tolist()
        nodes = [int(u[e]) for e in road[1:]]
        listed = {m.node for m in (s.maneuver for s in steps) if m.node is not None}
        for s, nxt in itertools.pairwise(steps):
            for c in s.crossings:
                assert s.maneuver.x_m < c.x_m < nxt.maneuver.x_m
                listed.add(c.node)
                k = nodes.index(c.node) + 1
                prev, cur = road[k - 1], road[k]
                assert c.bearings == sorted(c.bearings) and len(c.bearings) >= 3
                assert c.bearings[c.out_index] == round(ways.out_bearing(cur)) % 360
                back = round((ways.in_bearing(prev) + 180.0) % 360.0) % 360
                assert abs(turn_deg(c.bearings[c.in_index], back)) <= 1.0
                assert c.entry[c.out_index]
                allowed = ways.turns_from(int(ev.edges[k - 1]))
                outs = list(ways.out_edges(c.node))
                restricted += sum(e not in allowed for e in outs)
                # Each way out is one enterable-or-not road: entry says whether the turn
                # graph has the turn.
                for e in outs:
                    b = round(ways.out_bearing(e)) % 360
                    assert (e in allowed) in [
                        ok for bb, ok in zip(c.bearings, c.entry, strict=True) if bb == b
                    ]
        for node in nodes:
            neighbours = set(v[u == node].tolist()) | set(u[v == node].tolist())
            if len(neighbours) >= 3:
                assert node in listed, f"junction {node} with {len(neighbours)} roads not listed"
    assert restricted > 0  # the routes pass turns the restrictions (or U-turn rule) forbid
