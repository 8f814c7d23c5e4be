"""Turn restrictions in the turn graph: tag rules and the restricted copies, exactly.

Tag rules: the OSM wiki's Relation:restriction page (``restriction:motorcar`` and
``restriction:motor_vehicle`` override ``restriction``; ``except=*`` lists exempt
vehicles). The copies are checked by brute force on the real Moscow graph: for
sequences of edges forbidden at random (several overlapping, two to four junctions
long, and ``only`` continuations), every walk of the restricted turn graph, read back
as road edges, is a walk of the unrestricted one that drives no forbidden sequence,
and every such walk is in it exactly once.
"""

from __future__ import annotations

import numpy as np

from app.graph.restrictions import apply_restrictions, restriction_value

DEPTH = 5


def test_which_restrictions_bind_a_car():
    assert restriction_value({"restriction": "no_left_turn"}) == ("no_left_turn", None)
    assert restriction_value({"restriction": "no_left_turn", "except": "hgv"})[0] == "no_left_turn"
    assert restriction_value({"restriction": "no_left_turn", "except": "bus;motorcar"}) == (
        None, "exempt")  # fmt: skip
    assert restriction_value({"restriction": "only_straight_on", "except": "motor_vehicle"})[1] == (
        "exempt"
    )
    assert restriction_value({"restriction:hgv": "no_right_turn"}) == (None, "other_vehicles")
    assert (
        restriction_value({"restriction:motorcar": "no_u_turn", "restriction": "no_left_turn"})[0]
        == "no_u_turn"
    )
    assert restriction_value({"restriction:motor_vehicle": "only_left_turn"})[0] == "only_left_turn"
    assert restriction_value({"restriction:conditional": "no_u_turn @ (Mo-Fr 07:00-10:00)"}) == (
        None, "conditional")  # fmt: skip
    assert restriction_value({"restriction": "give_way"}) == (None, "unknown_value")


def _walks(frm, to, starts, depth):
    """Every walk of ``depth`` vertices from each start (turn arrays sorted by from)."""
    ptr = np.searchsorted(frm, np.arange(max(frm.max(), to.max()) + 2))
    out = []
    stack = [(s,) for s in starts]
    while stack:
        w = stack.pop()
        if len(w) == depth:
            out.append(w)
            continue
        nxt = to[ptr[w[-1]] : ptr[w[-1] + 1]]
        if nxt.size == 0:
            out.append(w)
        stack += [(*w, int(y)) for y in nxt]
    return out


def _violates(walk, forbidden, only):
    for i in range(len(walk)):
        for j in range(i + 2, len(walk) + 1):
            if walk[i:j] in forbidden:
                return True
            if walk[i : j - 1] in only and walk[j - 1] not in only[walk[i : j - 1]]:
                return True
    return False


def test_copies_forbid_exactly_the_restricted_sequences(moscow):
    base = {k: np.array(v) for k, v in moscow.arrays.items()}
    assert moscow.n_edges == moscow.n_road_edges  # Moscow's restrictions are all via-node
    frm, to = base["turn_from_edge"], base["turn_to_edge"]
    rng = np.random.default_rng(3)
    forbidden: set[tuple[int, ...]] = set()
    only: dict[tuple[int, ...], set[int]] = {}
    walks = _walks(frm, to, rng.choice(moscow.n_edges, 40, replace=False).tolist(), 5)
    walks = [w for w in walks if len(w) == 5 and len(set(w)) == 5]
    for k, i in enumerate(rng.choice(len(walks), 14, replace=False)):
        w = walks[i]
        if k < 10:
            forbidden.add(w[: 3 + k % 3])  # 3, 4 or 5 edges: copies of 1-3 via edges
            if k % 4 == 0:
                forbidden.add(w[1:4])  # inside the previous one
            # Starting inside it and leaving it: (w1, w2, x, y) with x another way on from
            # w2 (read after w0, the automaton must fall back to its suffix w1, w2).
            for x in to[frm == w[2]]:
                ys = to[frm == x]
                if x != w[3] and ys.size:
                    forbidden.add((w[1], w[2], int(x), int(ys[0])))
                    break
        else:
            nxt = to[frm == w[2]]
            if nxt.size > 1:
                only[w[:3]] = {w[3]}
    changes = apply_restrictions(base, forbidden, only)
    assert changes["copies"] > 0
    orig = base["edge_original"]
    E = moscow.n_edges
    assert np.all(orig[:E] == np.arange(E)) and np.all(orig[E:] < E)
    assert np.all(np.diff(base["turn_from_edge"]) >= 0)  # still sorted by from-edge
    # Copies are their road edge: same ends, length, geometry.
    for name in ("edge_u", "edge_v", "edge_length_m", "edge_speed_kph", "edge_end_stop"):
        assert np.array_equal(base[name][E:], base[name][orig[E:]])
    c = E + int(np.argmax(np.diff(base["geom_ptr"][E:])))
    g = base["geom_ptr"]
    o = orig[c]
    assert np.array_equal(base["geom_lon"][g[c] : g[c + 1]], base["geom_lon"][g[o] : g[o + 1]])

    starts = sorted({s[0] for s in (*forbidden, *only)} | set(rng.choice(E, 20).tolist()))
    before = {w for w in _walks(frm, to, starts, DEPTH)}
    lifted = _walks(base["turn_from_edge"], base["turn_to_edge"], starts, DEPTH)
    after = [tuple(int(orig[v]) for v in w) for w in lifted]
    assert len(after) == len(set(after))  # each way of driving is one path of the graph
    expected = {w for w in before if not _violates(w, forbidden, only)}
    # Walks that end early (a dead end after a removed turn) are prefixes of longer ones.
    assert {w for w in after if len(w) == DEPTH} == {w for w in expected if len(w) == DEPTH}
    assert all(not _violates(w, forbidden, only) for w in after)
    # The turn graph's vertices are well formed: every turn joins its edges at a node.
    assert np.all(base["edge_v"][base["turn_from_edge"]] == base["edge_u"][base["turn_to_edge"]])
