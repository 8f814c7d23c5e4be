"""Forced chains in the additive weights (app/routing/weights.py).

A turn is forced when it is the only way out of one edge and the only way into
the next, at one speed limit and without a stop: every path drives the two in a
row, and the synthesis merges them into one stretch. The weights therefore fit
launches and brakings into whole chains, and read the grade of a transition
that runs past its edge on the chain's next (or previous) edge. Checked on the
real Andorra graph.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.routing import router as P
from app.routing.path_plan import dwell_table
from app.routing.weights import (
    _GradeLookup,
    continuations,
    find_chains,
    sustainable_speeds,
)
from app.synthesis import DriverModel
from app.synthesis.hill import transition_distances_m


@pytest.fixture(scope="module")
def setup(andorra):
    rr = P.RegionRouter(andorra)
    r = rr.region
    stops = dwell_table(True)[0][r.edge_end_stop].copy()
    stops[r.turn_from_edge[rr.turn_ids][r.turn_uturn[rr.turn_ids]]] = True
    return rr, r, stops, find_chains(r, rr.turn_ids, stops)


def test_forced_turns_are_the_only_way_on(setup):
    rr, r, stops, ch = setup
    frm = r.turn_from_edge[rr.turn_ids]
    to = r.turn_to_edge[rr.turn_ids]
    f, t = frm[ch.forced_turn], to[ch.forced_turn]
    assert f.size > 100  # Andorra 2013: 683 forced turns, 477 chains of 2-10 edges
    assert np.all(np.bincount(frm, minlength=r.n_edges)[f] == 1)
    assert np.all(np.bincount(to, minlength=r.n_edges)[t] == 1)
    assert np.all(r.edge_speed_kph[f] == r.edge_speed_kph[t])
    assert not stops[f].any()
    # Consecutive in the chain order, and one chain each.
    pos = np.empty(r.n_edges, dtype=np.int64)
    pos[ch.order] = np.arange(r.n_edges)
    assert np.all(pos[t] == pos[f] + 1)
    assert np.all(ch.chain_of_edge[f] == ch.chain_of_edge[t])
    assert np.allclose(ch.start_m[t], ch.start_m[f] + r.edge_length_m[f])


def test_grades_past_an_edge_are_read_on_its_chain(setup):
    """5 m before a chain edge's start is 5 m before its predecessor's end, and so on: a
    forced chain's neighbour is always an edge's likely continuation (its only one)."""
    rr, r, _, ch = setup
    g = _GradeLookup(r)
    cont = continuations(r, rr.turn_ids)
    f = r.turn_from_edge[rr.turn_ids][ch.forced_turn]
    t = r.turn_to_edge[rr.turn_ids][ch.forced_turn]
    assert np.array_equal(cont.next_edge[f], t) and np.array_equal(cont.prev_edge[t], f)
    x = np.full(f.size, 5.0)
    ok = (r.edge_length_m[f] > 6.0) & (r.edge_length_m[t] > 6.0)
    f, t, x = f[ok], t[ok], x[ok]
    assert np.array_equal(g.at(t, -x, cont), g.at(f, r.edge_length_m[f] - x))
    assert np.array_equal(g.at(f, r.edge_length_m[f] + x, cont), g.at(t, x))
    # Without chains the position is clamped to the edge itself.
    assert np.array_equal(g.at(t, -x), g.at(t, np.zeros_like(x)))


def test_a_short_last_edge_brakes_on_its_chain(setup):
    """The stop at the end of a short chain edge no longer lowers that edge's speed:
    the braking from its limit fits in the chain (as the synthesis drives it), while
    edge by edge it would not."""
    rr, r, stops, ch = setup
    driver = DriverModel(2.5)
    limit = r.edge_speed_kph / 3.6
    v_chain = sustainable_speeds(r, rr.turn_ids, stops, driver, ch)
    v_edge = sustainable_speeds(r, rr.turn_ids, stops, driver)
    brake_m = transition_distances_m(0.0, limit, driver)
    sizes = np.bincount(ch.chain_of_edge)
    cases = np.flatnonzero(
        stops & (r.edge_length_m < brake_m) & (sizes[ch.chain_of_edge] > 1)
        & (v_chain >= limit - 1e-9)
    )  # fmt: skip
    assert cases.size > 0
    assert np.all(v_edge[cases] < limit[cases])
    # Chains only ever raise the sustainable speeds (they give transitions more room).
    assert np.all(v_chain >= v_edge - 1e-9)
